"""The message types the reader knows: one entry per type, naming what it is read as and its decoder.

Adding a message type is one codec module (its ``TYPES`` and decoder) and its lines here. The
reader asks this table which types to look for (``types_of``) and which ground-truth decoder
reads a topic (``CODECS[type].poses``); it holds no list of type names of its own. The wheel
topic is decoded by ``_joint_state`` whatever its type (a topic named with ``topic=`` may be
schemaless JSON), so its entries carry no decoder.

Kinds:

* ``joint_state``: the wheel joints (decoded by ``_joint_state``).
* ``odometry``: ``Log.odom``, and ground truth found automatically.
* ``pose``: ground truth found automatically.
* ``transform``: ground truth when ``pose_frames`` names the transform.
* ``imu``: the yaw rate of the ground truth.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from . import _imu, _joint_state, _odometry, _pose, _tf


class Codec(NamedTuple):
    """One message type's entry.

    Attributes:
        kind: what the reader reads it as (see the module docstring).
        poses: ``(files, topic, path, frames) -> (stamp_ns, log_ns, (n, 7) poses, frame)`` for
            the ground-truth kinds, else None.
    """

    kind: str
    poses: Callable | None = None


CODECS: dict[str, Codec] = {
    **{t: Codec("joint_state") for t in _joint_state.TYPES},
    **{t: Codec("pose", _pose.poses) for t in _pose.TYPES},
    **{t: Codec("odometry", _odometry.poses) for t in _odometry.TYPES},
    **{t: Codec("transform", _tf.poses) for t in _tf.TYPES},
    **{t: Codec("imu") for t in _imu.TYPES},
}
GROUND_TRUTH = ("pose", "odometry")  # the kinds taken as ground truth without being named


def types_of(*kinds: str) -> tuple[str, ...]:
    """The message types of ``kinds``, in the table's order."""
    return tuple(t for t, c in CODECS.items() if c.kind in kinds)
