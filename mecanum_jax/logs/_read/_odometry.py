"""Odometry on a log's grid: ``Log.odom`` from an Odometry topic (decoded by ``_codecs/_odometry``).

The pose gives x, y and the yaw (unwrapped; key ``yaw``, as in ``Poses``); the twist is the body-frame velocity
(vx, vy, w), as our writer and ROS 2's odometry convention put it.
"""

from __future__ import annotations

import numpy as np

from .._codecs._channels import channels_of, find_channel, topic_types
from .._codecs._odometry import odometry_rows
from .._codecs._registry import types_of
from .._container._cdr import yaw_of
from .._container._records import McapFile
from .._errors import LogError
from .._log import Odometry


def read_odometry(files: list[McapFile], topic, path, clock, warnings):
    """``(t_ns, {x, y, yaw, vx, vy, w})`` from an Odometry topic, or None.

    ``topic`` 'auto' takes ``/odom`` or the only odometry topic (None if there is none);
    None, or a topic of another type, gives None.
    """
    if topic is None:
        return None
    if topic != "auto" and topic_types(files).get(topic, "") not in types_of("odometry"):
        return None  # another kind of ground truth (read by ._ground_truth), or a missing topic
    try:
        topic = find_channel(files, None if topic == "auto" else topic, path, types_of("odometry"),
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
