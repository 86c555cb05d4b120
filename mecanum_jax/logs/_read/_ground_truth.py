"""Ground truth: the robot's pose from motion capture (or a simulator), at its own times.

Read from ``geometry_msgs/msg/PoseStamped``, ``geometry_msgs/msg/PoseWithCovarianceStamped``,
``nav_msgs/msg/Odometry`` (or Foxglove's JSON ``foxglove.Odometry``) or one (parent, child)
transform of a ``tf2_msgs/msg/TFMessage`` topic, plus the yaw rate of an optional
``sensor_msgs/msg/Imu``. The poses are not resampled: a capture system's samples are kept at
their own (irregular) times. Samples a capture system held (the same pose again with a new
stamp) are dropped and counted, NaN poses are dropped with a warning, gaps longer than
``max_gap`` are counted in a warning; quaternion order, length unit, up axis, quaternion length
and lost tracking are handled and checked by `_pose_checks`. Header stamps are used when
the joint states use them and they pass the same checks (else the log time, with a warning).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._codecs import _imu
from .._codecs._channels import find_channel, topic_types
from .._codecs._registry import CODECS, GROUND_TRUTH, types_of
from .._container._cdr import yaw_of
from .._container._records import McapFile
from .._errors import LogError
from ._pose_checks import sense
from ._time import monotonic_problem

_POSE_WORDS = ("pose", "odom", "tf", "transform", "imu")


@dataclasses.dataclass
class Poses:
    """Ground-truth poses of the robot's tracked body, at their own times (not resampled).

    Attributes:
        t: (n,) seconds, same origin as the [`Log`][mecanum_jax.logs.Log]'s ``t``.
        x: (n,) x position [m] in ``frame``.
        y: (n,) y position [m] in ``frame``.
        yaw: (n,) heading [rad], unwrapped.
        topic: the topic they were read from.
        msgtype: its message type (``geometry_msgs/msg/PoseStamped``, ...).
        frame: the frame of reference (header.frame_id, or the TF parent).
        n_held: samples dropped because they repeated the previous pose with a new stamp.
        yaw_rate: (m,) IMU yaw rate [rad/s], or None.
        t_yaw_rate: (m,) times of ``yaw_rate`` [s], or None.
        clock: 'header' or 'log': the timestamps used.
        findings: what makes these poses unusable as ground truth (one line each, naming the
            read flag that fixes it: ``--gt-up``, ``--quat-order``); empty when they make sense.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    topic: str
    msgtype: str
    frame: str
    n_held: int = 0
    yaw_rate: np.ndarray | None = None
    t_yaw_rate: np.ndarray | None = None
    clock: str = ""
    findings: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.t)


@dataclasses.dataclass
class _Raw:
    """Poses in absolute time [ns] before they are cut to a segment."""

    t_ns: np.ndarray
    xyq: np.ndarray  # (n, 7): x y z qx qy qz qw
    topic: str
    msgtype: str
    frame: str
    held_ns: np.ndarray  # times [ns] of the held samples dropped
    clock: str
    imu: tuple[np.ndarray, np.ndarray] | None = None
    findings: tuple[str, ...] = ()


def pose_like(files: list[McapFile]) -> str:
    """``topic [type], ...`` of the topics that look like ground truth (else every topic)."""
    types = topic_types(files)
    like = {t: ty for t, ty in types.items()
            if any(w in (t + " " + ty).lower() for w in _POSE_WORDS)}
    shown = like or types
    return ", ".join(f"{t} [{ty or 'no schema'}]" for t, ty in shown.items()) or "none"


def _choose(files, o, path, warnings) -> tuple[str, str] | None:
    """(topic, type) of the ground truth, or None."""
    types = topic_types(files)
    if o.pose_topic is None:
        return None
    if o.pose_topic != "auto":
        find_channel(files, o.pose_topic, path, (), "ground-truth")  # must exist
        ty = types[o.pose_topic]
        if ty not in types_of(*GROUND_TRUTH, "transform"):
            raise LogError(path, f"pose_topic {o.pose_topic!r} has type {ty or 'no schema'!r}; "
                                 "ground truth must be a geometry_msgs/msg/PoseStamped, "
                                 "PoseWithCovarianceStamped, nav_msgs/msg/Odometry or "
                                 "tf2_msgs/msg/TFMessage (with pose_frames)")
        return o.pose_topic, ty
    if o.pose_frames is not None:
        tf = [t for t, ty in types.items() if ty in types_of("transform")]
        if "/tf" in tf:
            return "/tf", types["/tf"]
        if len(tf) == 1:
            return tf[0], types[tf[0]]
        raise LogError(path, f"pose_frames={tuple(o.pose_frames)} needs a TFMessage topic; "
                             + (f"several: {tf}; choose one with pose_topic= (CLI: --pose-topic)"
                                if tf else f"pose-like topics: {pose_like(files)}"))
    found = [t for t, ty in types.items() if ty in types_of(*GROUND_TRUTH)]
    if len(found) == 1:
        return found[0], types[found[0]]
    if len(found) > 1:
        warnings.append(f"several ground-truth topics {found}: none taken; choose one with "
                        "pose_topic= (CLI: --pose-topic)")
    return None


def _times(stamp, log, clock, what, warnings):
    """The clock to use for a ground-truth or IMU topic, as for the joints."""
    if clock == "header" and not monotonic_problem(stamp, "header.stamp") and np.any(stamp):
        return stamp, "header"
    if clock == "header":
        why = monotonic_problem(stamp, "header.stamp") or "zero in every message"
        warnings.append(f"{what}: header.stamp unusable ({why}): using log time")
    return log, "log"


def read_poses(files, o, path, clock, warnings) -> _Raw | None:
    """The ground truth of a log (see the module docstring), or None when there is none.

    Raises:
        LogError: a named topic that is missing or of the wrong type, TF without the frames,
            or (``o.require_pose``) no ground truth at all: the message lists the pose-like
            topics with their types.
    """
    chosen = _choose(files, o, path, warnings)
    if chosen is None:
        if o.require_pose:
            raise LogError(path, "no ground-truth pose topic found; name one with pose_topic= "
                                 f"(CLI: --pose-topic); pose-like topics: {pose_like(files)}")
        return None
    topic, msgtype = chosen
    stamp, log, a, frame = CODECS[msgtype].poses(files, topic, path, o.pose_frames)
    what = f"ground truth on {topic!r}"
    if len(a) == 0:
        if o.require_pose:
            raise LogError(path, f"{what} has no messages")
        return None
    t_ns, used = _times(stamp, log, clock, what, warnings)
    order = np.argsort(t_ns, kind="stable")
    t_ns, a = t_ns[order], a[order]
    qn = np.linalg.norm(a[:, 3:], axis=1)
    bad = ~np.all(np.isfinite(a), axis=1) | ~(qn > 1e-9)
    if np.any(bad):
        warnings.append(f"{what}: {int(bad.sum())} NaN or invalid pose(s) dropped")
        t_ns, a = t_ns[~bad], a[~bad]
    a, keep, findings = sense(a, o, what, warnings)
    t_ns = t_ns[keep]
    warnings.extend(findings)
    same_t = np.concatenate([[False], np.diff(t_ns) == 0])
    if np.any(same_t):
        warnings.append(f"{what}: {int(same_t.sum())} pose(s) with a repeated timestamp dropped")
        t_ns, a = t_ns[~same_t], a[~same_t]
    held = np.concatenate([[False], np.all(a[1:] == a[:-1], axis=1)])
    held_t = t_ns[held]
    t_ns, a = t_ns[~held], a[~held]
    if len(t_ns) < 2:
        if o.require_pose:
            raise LogError(path, f"{what} has fewer than 2 usable poses")
        return None
    gaps = np.diff(t_ns) * 1e-9
    long = gaps > o.max_gap
    if np.any(long):
        warnings.append(f"{what}: {int(long.sum())} gap(s) longer than max_gap={o.max_gap:g} s "
                        f"(longest {gaps.max():.3g} s)")
    raw = _Raw(t_ns, a, topic, msgtype, frame, held_t, used, findings=tuple(findings))
    raw.imu = _read_imu(files, o, path, clock, warnings)
    return raw


def _read_imu(files, o, path, clock, warnings):
    types = topic_types(files)
    if o.imu_topic is None:
        return None
    if o.imu_topic == "auto":
        found = [t for t, ty in types.items() if ty in types_of("imu")]
        if len(found) != 1:
            return None
        topic = found[0]
    else:
        find_channel(files, o.imu_topic, path, (), "IMU")
        topic = o.imu_topic
        if types[topic] not in types_of("imu"):
            raise LogError(path, f"imu_topic {topic!r} has type {types[topic] or 'no schema'!r}, "
                                 "not sensor_msgs/msg/Imu")
    rates = _imu.yaw_rates(files, topic, path)
    if rates is None:
        return None
    stamp, log, w = rates
    t_ns, _ = _times(stamp, log, clock, f"IMU on {topic!r}", warnings)
    ok = np.isfinite(w)
    order = np.argsort(t_ns[ok], kind="stable")
    return t_ns[ok][order], w[ok][order]


def poses_for(raw: _Raw | None, start_ns: int, duration: float, margin: float = 1.0):
    """The [`Poses`][mecanum_jax.logs.Poses] of one segment: those within ``margin`` [s] of its span."""
    if raw is None:
        return None
    t = (raw.t_ns - start_ns) * 1e-9
    keep = (t >= -margin) & (t <= duration + margin)
    if keep.sum() < 2:
        return None
    th = (raw.held_ns - start_ns) * 1e-9
    n_held = int(np.sum((th >= -margin) & (th <= duration + margin)))
    a = raw.xyq[keep]
    out = Poses(t=t[keep], x=a[:, 0].copy(), y=a[:, 1].copy(), yaw=np.unwrap(yaw_of(a[:, 3:])),
                topic=raw.topic, msgtype=raw.msgtype, frame=raw.frame, n_held=n_held,
                clock=raw.clock, findings=raw.findings)
    if raw.imu is not None:
        ti = (raw.imu[0] - start_ns) * 1e-9
        k = (ti >= -margin) & (ti <= duration + margin)
        if np.any(k):
            out.t_yaw_rate, out.yaw_rate = ti[k], raw.imu[1][k]
    return out
