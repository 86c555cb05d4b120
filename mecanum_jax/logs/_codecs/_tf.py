"""tf2_msgs/msg/TFMessage (CDR): one (parent, child) transform taken as ground-truth poses.

A TFMessage carries a list of stamped transforms, so it is decoded message by message with
mcap-ros2-support's generic decoder; the transform named by ``pose_frames`` is kept.
"""

from __future__ import annotations

import numpy as np

from .._container._records import McapFile
from .._errors import LogError
from ._channels import channels_of, ros2_decoder

TYPES = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")
"""The message types this codec decodes (the ROS 2 and ROS 1 names)."""


def _rows(f, ch, path, frames, pairs_seen):
    """Stamps and (n, 7) transforms of one (parent, child) pair on a TFMessage channel."""
    dec = ros2_decoder(f, ch, path)
    msgs = f.messages.get(ch.id)
    if msgs is None:
        return [], [], []
    want = tuple(s.strip("/") for s in frames) if frames else None
    stamps, logs, rows = [], [], []
    for lt, data in zip(msgs.log_time.tolist(), msgs.payloads(), strict=True):
        for tr in dec(data).transforms:
            pair = (tr.header.frame_id.strip("/"), tr.child_frame_id.strip("/"))
            pairs_seen.add(pair)
            if pair == want:
                p, q = tr.transform.translation, tr.transform.rotation
                stamps.append(tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec)
                logs.append(lt)
                rows.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    return stamps, logs, rows


def poses(files: list[McapFile], topic: str, path, frames=None):
    """``(stamp_ns, log_ns, (n, 7) x y z qx qy qz qw, frame)`` of the ``frames`` = (parent,
    child) transform on ``topic`` (the ground-truth decoder of the registry); ``frame`` is the
    parent.

    Raises:
        LogError: no ``frames``, or no such transform on the topic: the message lists the
            transforms it carries.
    """
    stamps, logs, rows = [], [], []
    pairs: set = set()
    for f in files:
        for ch in channels_of(f, topic):
            s, lt, r = _rows(f, ch, path, frames, pairs)
            stamps += s
            logs += lt
            rows += r
    if frames is None or not rows:
        shown = ", ".join(f"{a}->{b}" for a, b in sorted(pairs)) or "none"
        need = ("pose_frames=(parent, child) (CLI: --pose-frames PARENT,CHILD) must name "
                "the transform to take" if frames is None else
                f"no transform {frames[0]}->{frames[1]} on it")
        raise LogError(path, f"TF topic {topic!r}: {need}; its transforms: {shown}")
    return (np.array(stamps, np.int64), np.array(logs, np.int64), np.array(rows, float),
            frames[0])
