"""nav_msgs/msg/Odometry (CDR) and foxglove.Odometry (JSON): decoded per channel, once per file.

A CDR Odometry is a stamp, two frame ids (``header.frame_id``, ``child_frame_id``), then 85
float64: the pose (7), its covariance (36), the twist (6) and its covariance (36); it is
decoded by the fixed-layout template decoder (``_template``). Both ``Log.odom`` and the
ground truth ``Log.pose`` read an odometry topic: the rows are decoded once per scanned file.
"""

from __future__ import annotations

import numpy as np

from .._container._records import McapFile
from .._errors import LogError
from ._channels import channels_of, ros2_decoder
from ._template import decode_fixed

TYPES = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry", "foxglove.Odometry")
"""The message types this codec decodes (the ROS 2 and ROS 1 names, and Foxglove's JSON one)."""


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
    sec, nsec, v, names = decode_fixed(msgs, ros2_decoder(f, ch, path), 2, 85, _values)
    return (sec * 10**9 + nsec, log_ns, v[:, [0, 1, 2, 3, 4, 5, 6, 43, 44, 48]],
            names[0] if names else "")


def _values(m):
    """(frame ids, the 85 numbers) of a generically decoded Odometry."""
    pp, tw = m.pose, m.twist
    p, q = pp.pose.position, pp.pose.orientation
    return (m.header.frame_id, m.child_frame_id), [
        p.x, p.y, p.z, q.x, q.y, q.z, q.w, *pp.covariance, tw.twist.linear.x, tw.twist.linear.y,
        tw.twist.linear.z, tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z,
        *tw.covariance]


def poses(files: list[McapFile], topic: str, path, frames=None):
    """``(stamp_ns, log_ns, (n, 7) x y z qx qy qz qw, frame)`` of every message of ``topic``
    (the ground-truth decoder of the registry; ``frames`` is not used)."""
    parts = [odometry_rows(f, ch, path) for f in files for ch in channels_of(f, topic)]
    parts = [p for p in parts if len(p[0])]
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 7)), ""
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2][:, :7] for p in parts]), parts[0][3])
