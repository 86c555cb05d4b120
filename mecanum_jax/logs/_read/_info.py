"""``inspect_log``: what a log holds and, per command, whether it can feed it (``log-info``).

``identify`` needs wheel rates and an effort; ``calibrate`` needs wheel angles and ground-truth
poses; ``simulate`` takes the robot's geometry from a log's ``robot`` metadata.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import numpy as np

from .._container._bag import bag_files, open_source
from .._errors import LogError
from ._ground_truth import pose_like
from ._options import resolve
from ._pipeline import read_segments
from ._wheels import WHEELS

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from ._options import ReadOptions


@dataclasses.dataclass
class TopicInfo:
    """One topic: name, schema name, message encoding, count and mean rate [Hz]."""

    topic: str
    type: str
    encoding: str
    count: int
    rate: float


@dataclasses.dataclass
class LogInfo:
    """Summary of a log (see [`inspect_log`][mecanum_jax.logs.inspect_log]).

    Attributes:
        source: the file or bag directory.
        files: its MCAP files.
        profile: the profile of the first file's Header (``ros2``, ...).
        library: the library of the first file's Header (the recorder).
        duration: span of all log times [s].
        message_count: number of messages, all topics.
        topics: per topic.
        metadata: metadata record names.
        joints: the wheel joint names found, in wheel order (empty if none).
        effort: 'torque', 'current' or 'absent'.
        clock: the timestamps used, 'header' or 'log'.
        usable: whether ``read_log`` gives a log identification can use.
        reason: why not, when not.
        segments: durations of the usable segments [s].
        dt: sample period [s].
        hold: how the effort acts between samples ('zoh', 'linear'), or None when unknown.
        warnings: from reading.
        commands: per command ('identify', 'calibrate', 'simulate'), ``(can, why)``.
        readable: whether ``read_log`` with the options given reads the log (it may still
            lack what a command needs: see ``commands``).
        pose: the ground truth found ([`Poses`][mecanum_jax.logs.Poses]), or None.
        rate_check: the velocity-vs-positions check of the first segment, or None.
        units: the units the fields were read in, one line.
    """

    source: str
    files: list[str]
    profile: str
    library: str
    duration: float
    message_count: int
    topics: list[TopicInfo]
    metadata: list[str]
    joints: tuple[str, ...] = ()
    effort: str = ""
    clock: str = ""
    usable: bool = False
    reason: str = ""
    segments: list[float] = dataclasses.field(default_factory=list)
    dt: float = 0.0
    hold: str | None = None
    warnings: list[str] = dataclasses.field(default_factory=list)
    commands: dict[str, tuple[bool, str]] = dataclasses.field(default_factory=dict)
    readable: bool = False
    pose: Any = None
    rate_check: Any = None
    units: str = ""

    def summary(self) -> str:
        """Human-readable multi-line report."""
        lines = [f"log:       {self.source}"]
        if len(self.files) > 1:
            lines.append(f"files:     {len(self.files)} split files")
        lines.append(f"profile:   {self.profile or '(none)'}   library: {self.library or '?'}")
        lines.append(f"duration:  {self.duration:.3f} s, {self.message_count} messages")
        lines.append("topics:")
        w = max([len(t.topic) for t in self.topics] + [5])
        for t in self.topics:
            lines.append(f"  {t.topic:<{w}}  {t.count:>8} msgs  {t.rate:9.2f} Hz  "
                         f"{t.type or '(no schema)'} [{t.encoding}]")
        if self.metadata:
            lines.append(f"metadata:  {', '.join(self.metadata)}")
        if self.joints:
            lines.append("joints:    " + ", ".join(
                f"{i + 1} {WHEELS[i]} = {n}" for i, n in enumerate(self.joints)))
        if self.segments:
            lines.append(f"units:     {self.units}")
            lines.append(f"effort:    {self.effort}; between samples: {self.hold or 'unknown'}")
            lines.append(f"time base: {self.clock} clock, dt = {self.dt * 1e3:.6g} ms, "
                         f"segments: {', '.join(f'{d:.3f} s' for d in self.segments)}")
        rc = self.rate_check
        if rc is not None:
            ratio = ", ".join("-" if not np.isfinite(x) else f"{x:.4g}" for x in rc.ratio)
            lag = "?" if not np.isfinite(rc.lag_s) else f"{rc.lag_s * 1e3:+.3g} ms"
            lines.append(f"rates:     velocity / d(position)/dt = {ratio}; velocity lag {lag}"
                         + ("" if rc.consistent else " (inconsistent: see warning)"))
        p = self.pose
        if p is not None:
            lines.append(f"ground truth: {p.topic} [{p.msgtype}], frame {p.frame or '?'}, "
                         f"{len(p)} poses ({p.n_held} held samples dropped)"
                         + ("; IMU yaw rate" if p.yaw_rate is not None else ""))
        for msg in self.warnings:
            lines.append(f"warning:   {msg}")
        for cmd, (ok, why) in self.commands.items():  # one verdict per command
            lines.append(f"{cmd + ':':<10} {'yes' if ok else 'no'} ({why})")
        return "\n".join(lines)


def inspect_log(path: str | os.PathLike, options: ReadOptions | None = None, **kwargs) -> LogInfo:
    """Describe a log and try ``read_log_segments`` on it.

    Args:
        path: an MCAP file or rosbag2 bag directory.
        options: a [`ReadOptions`][mecanum_jax.logs.ReadOptions] (default: all defaults), as for
            [`read_log`][mecanum_jax.logs.read_log].
        **kwargs: fields of [`ReadOptions`][mecanum_jax.logs.ReadOptions]; they override ``options``.

    Returns:
        A [`LogInfo`][mecanum_jax.logs.LogInfo]; ``usable`` is False (with ``reason``) when the log cannot feed
        identification.

    Raises:
        LogError: the file itself cannot be read (corrupt, truncated, not MCAP, a .db3 bag).

    Examples:
        >>> from mecanum_jax.logs import inspect_log, simulate_log
        >>> path, _ = simulate_log("run.mcap", duration=2.0, seed=0)
        >>> info = inspect_log(path)  # what `mecanum-jax log-info` prints
        >>> info.usable
        True
    """
    o = resolve(options, kwargs)
    files = open_source(path, validate_crcs=o.validate_crcs, allow_truncated=o.allow_truncated)
    per_topic: dict[str, list] = {}
    t_min, t_max, total = None, None, 0
    for f in files:
        for c in f.channels.values():
            msgs = f.messages.get(c.id)
            lt = msgs.log_time if msgs is not None else np.zeros(0, np.uint64)
            s = f.schema_of(c)
            entry = per_topic.setdefault(c.topic, [s.name if s else "", c.message_encoding, []])
            entry[2].append(lt)
            total += len(lt)
            if len(lt):
                lo, hi = int(lt.min()), int(lt.max())
                t_min = lo if t_min is None else min(t_min, lo)
                t_max = hi if t_max is None else max(t_max, hi)
    topics = []
    for name, (ty, enc, parts) in per_topic.items():
        lt = np.concatenate(parts) if parts else np.zeros(0)
        span = (float(lt.max()) - float(lt.min())) * 1e-9 if len(lt) > 1 else 0.0
        topics.append(TopicInfo(name, ty, enc, len(lt), (len(lt) - 1) / span if span else 0.0))
    md = []
    for f in files:
        for n, _ in f.metadata:
            if n not in md:
                md.append(n)
    info = LogInfo(
        source=str(path), files=[str(p) for p in bag_files(path)], profile=files[0].profile,
        library=files[0].library,
        duration=(t_max - t_min) * 1e-9 if t_min is not None else 0.0, message_count=total,
        topics=topics, metadata=md, warnings=[w for f in files for w in f.warnings])
    try:
        logs = read_segments(path, o, files, digests=False)  # the files scanned above, not again
        info.readable = True
    except LogError as e:
        info.reason = e.problem
        logs = None
        if o.effort != "absent":  # still report joints, time base, ground truth
            try:
                logs = read_segments(path, dataclasses.replace(o, effort="absent"), files,
                                     digests=False)
            except LogError:
                logs = None
    if logs:
        lg = logs[0]
        info.joints, info.effort, info.clock = lg.joint_names, lg.effort_kind, lg.clock
        info.segments, info.dt, info.hold = [x.duration for x in logs], lg.dt, lg.hold
        info.warnings = list(lg.warnings)
        info.pose, info.rate_check = lg.pose, lg.rate_check
        info.units = _units(o)
        if lg.tau is not None:
            info.usable = True
        elif not info.reason:
            info.reason = "no effort (effort='absent'; CLI: --effort absent)"
    info.commands = _commands(info, files, logs)
    return info


def _units(r) -> str:
    extra = [f"{r.encoder_side} side, gear ratio {r.gear_ratio:g}"] if r.gear_ratio != 1 else []
    extra += [f"{r.counts_per_rev} counts/rev"] if r.counts_per_rev else []
    return (f"position {r.position_unit}, velocity {r.velocity_unit}"
            + (f" ({', '.join(extra)})" if extra else ""))


def _commands(info, files, logs) -> dict[str, tuple[bool, str]]:
    out = {}
    if info.usable:
        out["identify"] = (True, f"{info.effort} effort")
    elif logs:
        out["identify"] = (False, "no effort")
    else:
        out["identify"] = (False, info.reason)
    if not logs:
        out["calibrate"] = (False, info.reason)
    elif info.pose is None:
        out["calibrate"] = (False, f"no ground truth; pose-like topics: {pose_like(files)}")
    else:
        out["calibrate"] = (True, f"wheel angles; ground truth {info.pose.topic}")
    if logs and logs[0].geometry is not None:
        out["simulate"] = (True, "robot geometry R, r, sx, sy from the metadata")
    else:
        out["simulate"] = (False, "no robot geometry in the metadata: give simulate --params")
    return out
