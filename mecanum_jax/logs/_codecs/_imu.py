"""sensor_msgs/msg/Imu (CDR): the yaw rate that completes the ground truth.

An Imu is a stamp, one frame id, then 37 float64: the orientation (4) and its covariance (9),
the angular velocity (3) and its covariance (9), the linear acceleration (3) and its covariance
(9); it is decoded by the fixed-layout template decoder (``_template``).
"""

from __future__ import annotations

import numpy as np

from .._container._records import McapFile
from ._channels import channels_of, ros2_decoder
from ._template import decode_fixed

TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
"""The message types this codec decodes (the ROS 2 and ROS 1 names)."""
_YAW_RATE = 15  # angular_velocity.z after orientation (4) and its covariance (9)


def _values_of(m):
    q, w = m.orientation, m.angular_velocity
    return (m.header.frame_id,), [q.x, q.y, q.z, q.w, *m.orientation_covariance,
                                  w.x, w.y, w.z, *m.angular_velocity_covariance,
                                  0.0, 0.0, 0.0, *([0.0] * 9)]


def yaw_rates(files: list[McapFile], topic: str, path):
    """``(stamp_ns, log_ns, yaw rate [rad/s])`` of every message of ``topic``, or None if none."""
    parts = []
    for f in files:
        for ch in channels_of(f, topic):
            msgs = f.messages.get(ch.id)
            if msgs is None or msgs.count == 0:
                continue
            sec, nsec, vals, _ = decode_fixed(msgs, ros2_decoder(f, ch, path), 1, 37, _values_of)
            parts.append((sec * 10**9 + nsec, msgs.log_time.astype(np.int64), vals[:, _YAW_RATE]))
    if not parts:
        return None
    return tuple(np.concatenate(c) for c in zip(*parts, strict=True))
