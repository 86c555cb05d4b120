"""Ground truth: the robot's pose from motion capture (or a simulator), at its own times.

Read from ``geometry_msgs/msg/PoseStamped``, ``geometry_msgs/msg/PoseWithCovarianceStamped``,
``nav_msgs/msg/Odometry`` (or Foxglove's JSON ``foxglove.Odometry``) or one (parent, child)
transform of a ``tf2_msgs/msg/TFMessage`` topic, plus the yaw rate of an optional
``sensor_msgs/msg/Imu``. The poses are not resampled: a capture system's samples are kept at
their own (irregular) times. Samples a capture system held (the same pose again with a new
stamp) are dropped and counted, NaN poses are dropped with a warning, gaps longer than
``max_gap`` are counted in a warning; quaternion order, length unit, up axis, quaternion length
and lost tracking are handled and checked by :mod:`._pose_checks`. Header stamps are used when
the joint states use them and they pass the same checks (else the log time, with a warning).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._cdr import yaw_of
from ._errors import LogError
from ._fast import decode_fixed
from ._joints import channels_of, find_channel, ros2_decoder
from ._mcap import McapFile
from ._odom import ODOMETRY_TYPES, odometry_rows
from ._pose_checks import sense
from ._time import _monotonic_problem

# type -> (strings after the stamp, float64 numbers); the pose is the first 7 numbers
POSE_TYPES = {
    "geometry_msgs/msg/PoseStamped": (1, 7),
    "geometry_msgs/PoseStamped": (1, 7),
    "geometry_msgs/msg/PoseWithCovarianceStamped": (1, 43),
    "geometry_msgs/PoseWithCovarianceStamped": (1, 43),
}
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")
GROUND_TRUTH_TYPES = (*POSE_TYPES, *ODOMETRY_TYPES)  # found automatically
IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
_IMU_YAW_RATE = 15  # angular_velocity.z after orientation (4) and its covariance (9)
_POSE_WORDS = ("pose", "odom", "tf", "transform", "imu")


@dataclasses.dataclass
class Poses:
    """Ground-truth poses of the robot's tracked body, at their own times (not resampled).

    Attributes:
        t: (n,) seconds, same origin as the :class:`~mecanum_jax.logs.Log`'s ``t``.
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


def _types(files: list[McapFile]) -> dict[str, str]:
    out = {}
    for f in files:
        for c in f.channels.values():
            s = f.schema_of(c)
            out.setdefault(c.topic, s.name if s else "")
    return out


def pose_like(files: list[McapFile]) -> str:
    """``topic [type], ...`` of the topics that look like ground truth (else every topic)."""
    types = _types(files)
    like = {t: ty for t, ty in types.items()
            if any(w in (t + " " + ty).lower() for w in _POSE_WORDS)}
    shown = like or types
    return ", ".join(f"{t} [{ty or 'no schema'}]" for t, ty in shown.items()) or "none"


def _choose(files, o, path, warnings) -> tuple[str, str] | None:
    """(topic, type) of the ground truth, or None."""
    types = _types(files)
    if o.pose_topic is None:
        return None
    if o.pose_topic != "auto":
        find_channel(files, o.pose_topic, path, (), "ground-truth")  # must exist
        ty = types[o.pose_topic]
        if ty not in GROUND_TRUTH_TYPES and ty not in TF_TYPES:
            raise LogError(path, f"pose_topic {o.pose_topic!r} has type {ty or 'no schema'!r}; "
                                 "ground truth must be a geometry_msgs/msg/PoseStamped, "
                                 "PoseWithCovarianceStamped, nav_msgs/msg/Odometry or "
                                 "tf2_msgs/msg/TFMessage (with pose_frames)")
        return o.pose_topic, ty
    if o.pose_frames is not None:
        tf = [t for t, ty in types.items() if ty in TF_TYPES]
        if "/tf" in tf:
            return "/tf", types["/tf"]
        if len(tf) == 1:
            return tf[0], types[tf[0]]
        raise LogError(path, f"pose_frames={tuple(o.pose_frames)} needs a TFMessage topic; "
                             + (f"several: {tf}; choose one with pose_topic= (CLI: --pose-topic)"
                                if tf else f"pose-like topics: {pose_like(files)}"))
    found = [t for t, ty in types.items() if ty in GROUND_TRUTH_TYPES]
    if len(found) == 1:
        return found[0], types[found[0]]
    if len(found) > 1:
        warnings.append(f"several ground-truth topics {found}: none taken; choose one with "
                        "pose_topic= (CLI: --pose-topic)")
    return None


def _tf_rows(f, ch, path, frames, pairs_seen):
    """Stamps and (n, 7) transforms of one (parent, child) pair on a TFMessage channel."""
    dec = ros2_decoder(f, ch, path)
    msgs = f.messages.get(ch.id)
    if msgs is None:
        return [], [], [], []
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
    return stamps, logs, rows, want


def _decode(files, topic, msgtype, o, path):
    """(stamp_ns, log_ns, (n, 7) x y z qx qy qz qw, frame) of every message of the topic."""
    stamps, logs, rows, frame = [], [], [], ""
    if msgtype in TF_TYPES:
        pairs: set = set()
        for f in files:
            for ch in channels_of(f, topic):
                s, lt, r, want = _tf_rows(f, ch, path, o.pose_frames, pairs)
                stamps += s
                logs += lt
                rows += r
        if o.pose_frames is None or not rows:
            shown = ", ".join(f"{a}->{b}" for a, b in sorted(pairs)) or "none"
            need = ("pose_frames=(parent, child) (CLI: --pose-frames PARENT,CHILD) must name "
                    "the transform to take" if o.pose_frames is None else
                    f"no transform {o.pose_frames[0]}->{o.pose_frames[1]} on it")
            raise LogError(path, f"TF topic {topic!r}: {need}; its transforms: {shown}")
        return (np.array(stamps, np.int64), np.array(logs, np.int64), np.array(rows, float),
                o.pose_frames[0])
    if msgtype in ODOMETRY_TYPES:
        parts = [odometry_rows(f, ch, path) for f in files for ch in channels_of(f, topic)]
        parts = [p for p in parts if len(p[0])]
        if not parts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 7)), ""
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2][:, :7] for p in parts]), parts[0][3])
    n_str, n_f = POSE_TYPES[msgtype]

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


def _times(stamp, log, clock, what, warnings):
    """The clock to use for a ground-truth or IMU topic, as for the joints."""
    if clock == "header" and not _monotonic_problem(stamp, "header.stamp") and np.any(stamp):
        return stamp, "header"
    if clock == "header":
        why = _monotonic_problem(stamp, "header.stamp") or "zero in every message"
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
    stamp, log, a, frame = _decode(files, topic, msgtype, o, path)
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
    types = _types(files)
    if o.imu_topic is None:
        return None
    if o.imu_topic == "auto":
        found = [t for t, ty in types.items() if ty in IMU_TYPES]
        if len(found) != 1:
            return None
        topic = found[0]
    else:
        find_channel(files, o.imu_topic, path, (), "IMU")
        topic = o.imu_topic
        if types[topic] not in IMU_TYPES:
            raise LogError(path, f"imu_topic {topic!r} has type {types[topic] or 'no schema'!r}, "
                                 "not sensor_msgs/msg/Imu")
    parts = []
    for f in files:
        for ch in channels_of(f, topic):
            msgs = f.messages.get(ch.id)
            if msgs is None or msgs.count == 0:
                continue

            def values_of(m):
                q, w = m.orientation, m.angular_velocity
                return (m.header.frame_id,), [q.x, q.y, q.z, q.w, *m.orientation_covariance,
                                              w.x, w.y, w.z, *m.angular_velocity_covariance,
                                              0.0, 0.0, 0.0, *([0.0] * 9)]

            sec, nsec, vals, _ = decode_fixed(msgs, ros2_decoder(f, ch, path), 1, 37, values_of)
            parts.append((sec * 10**9 + nsec, msgs.log_time.astype(np.int64),
                          vals[:, _IMU_YAW_RATE]))
    if not parts:
        return None
    stamp, log, w = (np.concatenate(c) for c in zip(*parts, strict=True))
    t_ns, _ = _times(stamp, log, clock, f"IMU on {topic!r}", warnings)
    ok = np.isfinite(w)
    order = np.argsort(t_ns[ok], kind="stable")
    return t_ns[ok][order], w[ok][order]


def poses_for(raw: _Raw | None, start_ns: int, duration: float, margin: float = 1.0):
    """The :class:`Poses` of one segment: those within ``margin`` [s] of its span."""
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
