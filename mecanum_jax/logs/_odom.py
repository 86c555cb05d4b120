"""Odometry topics (nav_msgs/msg/Odometry in CDR, foxglove.Odometry in JSON) on a log's grid.

The pose gives x, y and the yaw (unwrapped; key ``yaw``, as in ``Poses``); the twist is the body-frame velocity
(vx, vy, w), as our writer and ROS 2's odometry convention put it.
"""

from __future__ import annotations

import numpy as np

from ._cdr import yaw_of
from ._errors import LogError
from ._joints import channels_of, find_channel, ros2_decoder
from ._log import Odometry
from ._mcap import McapFile

ODOMETRY_TYPES = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry", "foxglove.Odometry")


def read_odometry(files: list[McapFile], topic, path, clock, warnings):
    """``(t_ns, {x, y, yaw, vx, vy, w})`` from an Odometry topic, or None.

    ``topic`` 'auto' takes ``/odom`` or the only odometry topic (None if there is none);
    None, or a topic of another type, gives None.
    """
    if topic is None:
        return None
    if topic != "auto" and _type_of(files, topic) not in ODOMETRY_TYPES:
        return None  # another kind of ground truth (read by ._pose), or a missing topic
    try:
        topic = find_channel(files, None if topic == "auto" else topic, path, ODOMETRY_TYPES,
                             "odometry")
    except LogError:
        if topic == "auto":
            return None
        raise
    parts = [odometry_rows(f, ch, path) for f in files for ch in channels_of(f, topic)]
    parts = [p[:3] for p in parts if len(p[0])]
    if not parts or sum(len(p[0]) for p in parts) < 2:
        return None
    stamp, log, a = (np.concatenate(c) for c in zip(*parts, strict=True))
    t = stamp if clock == "header" and np.all(np.diff(stamp) > 0) else log
    if not np.all(np.diff(t) > 0):
        warnings.append(f"odometry on {topic!r} has non-increasing timestamps: ignored")
        return None
    yaw = np.unwrap(yaw_of(a[:, 3:7]))
    return t, {"x": a[:, 0], "y": a[:, 1], "yaw": yaw, "vx": a[:, 7], "vy": a[:, 8],
               "w": a[:, 9]}


def odometry_rows(f: McapFile, ch, path):
    """``(stamp_ns, log_ns, (n, 10) x y z qx qy qz qw vx vy w, frame_id)`` of one Odometry
    channel (CDR nav_msgs/msg/Odometry, or JSON foxglove.Odometry), read-only arrays.

    Decoded once per scanned file: ``Log.odom`` and the ground truth ``Log.pose`` both read
    an odometry topic, and ``log-info`` reads the log once.
    """
    cache = f.__dict__.setdefault("_odometry_rows", {})
    if ch.id not in cache:
        rows = _odometry_rows(f, ch, path)
        for a in rows[:3]:
            a.flags.writeable = False
        cache[ch.id] = rows
    return cache[ch.id]


def _odometry_rows(f: McapFile, ch, path):
    msgs = f.messages.get(ch.id)
    if msgs is None or msgs.count == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 10)), ""
    log_ns = msgs.log_time.astype(np.int64)
    if ch.message_encoding == "json":
        import json  # here: a CDR log (the usual one) does not load it

        rows, stamps, frame = [], [], ""
        for i, d in enumerate(msgs.payloads()):
            try:
                m = json.loads(d)
                ts = m["timestamp"]
                p, q = m["pose"]["position"], m["pose"]["orientation"]
                lv, av = m["linear_velocity"], m["angular_velocity"]
                stamps.append(ts["sec"] * 10**9 + ts.get("nsec", ts.get("nanosec", 0)))
                rows.append((p["x"], p["y"], p.get("z", 0.0), q["x"], q["y"], q["z"], q["w"],
                             lv["x"], lv["y"], av["z"]))
                frame = frame or m.get("frame_id", "")
            except (ValueError, KeyError, TypeError) as e:
                raise LogError(path, f"message {i} on {ch.topic!r} is not a JSON "
                                     f"foxglove.Odometry: {e}") from e
        return np.array(stamps, np.int64), log_ns, np.array(rows, float), frame
    from ._fast import _odometry_values, decode_fixed

    sec, nsec, v, names = decode_fixed(msgs, ros2_decoder(f, ch, path), 2, 85, _odometry_values)
    return (sec * 10**9 + nsec, log_ns, v[:, [0, 1, 2, 3, 4, 5, 6, 43, 44, 48]],
            names[0] if names else "")


def _type_of(files, topic) -> str:
    for f in files:
        for c in channels_of(f, topic):
            s = f.schema_of(c)
            return s.name if s else ""
    return ""


def odom_on_grid(odom, start_ns, tt):
    """Odometry interpolated onto the log's grid (NaN more than one period outside it)."""
    if odom is None:
        return None
    t_ns, vals = odom
    tq = (t_ns - start_ns) * 1e-9
    dt = tt[1] - tt[0] if len(tt) > 1 else 0.0
    outside = (tt < tq[0] - dt) | (tt > tq[-1] + dt)
    if np.all(outside):
        return None
    return Odometry({k: np.where(outside, np.nan, np.interp(tt, tq, v)) for k, v in vals.items()})
