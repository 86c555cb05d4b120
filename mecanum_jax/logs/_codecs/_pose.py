"""geometry_msgs/msg/PoseStamped and PoseWithCovarianceStamped (CDR): ground-truth poses.

Both are a stamp, one frame id, then float64 numbers: the pose (7) of a PoseStamped, the pose
and its covariance (7 + 36) of a PoseWithCovarianceStamped; they are decoded by the
fixed-layout template decoder (``_template``).
"""

from __future__ import annotations

import numpy as np

from .._container._records import McapFile
from .._errors import LogError
from ._channels import channels_of, ros2_decoder, topic_types
from ._template import decode_fixed

LAYOUTS = {  # type -> (strings after the stamp, float64 numbers); the pose is the first 7 numbers
    "geometry_msgs/msg/PoseStamped": (1, 7),
    "geometry_msgs/PoseStamped": (1, 7),
    "geometry_msgs/msg/PoseWithCovarianceStamped": (1, 43),
    "geometry_msgs/PoseWithCovarianceStamped": (1, 43),
}
TYPES = tuple(LAYOUTS)
"""The message types this codec decodes (the ROS 2 and ROS 1 names)."""


def poses(files: list[McapFile], topic: str, path, frames=None):
    """``(stamp_ns, log_ns, (n, 7) x y z qx qy qz qw, frame)`` of every message of ``topic``
    (the ground-truth decoder of the registry; ``frames`` is not used)."""
    stamps, logs, rows, frame = [], [], [], ""
    n_str, n_f = LAYOUTS[topic_types(files)[topic]]

    def values_of(m):
        pp = m.pose.pose if n_f == 43 else m.pose  # PoseWithCovarianceStamped, PoseStamped
        p, q = pp.position, pp.orientation
        return (m.header.frame_id,), [p.x, p.y, p.z, q.x, q.y, q.z, q.w] + [0.0] * (n_f - 7)

    for f in files:
        for ch in channels_of(f, topic):
            msgs = f.messages.get(ch.id)
            if msgs is None or msgs.count == 0:
                continue
            if ch.message_encoding != "cdr":
                raise LogError(path, f"pose_topic {topic!r} uses message encoding "
                                     f"{ch.message_encoding!r}; ground truth is read from CDR")
            sec, nsec, vals, names = decode_fixed(msgs, ros2_decoder(f, ch, path), n_str, n_f,
                                                  values_of)
            stamps.append(sec * 10**9 + nsec)
            logs.append(msgs.log_time.astype(np.int64))
            rows.append(vals[:, :7])
            frame = frame or (names[0] if names else "")
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 7)), frame
    return np.concatenate(stamps), np.concatenate(logs), np.concatenate(rows), frame
