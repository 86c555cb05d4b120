"""``inspect_log``: what a log holds and whether it can feed identification (``log-info``)."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ._bag import bag_files, open_source
from ._errors import LogError
from ._joints import WHEELS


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
    """Summary of a log (see :func:`inspect_log`).

    Attributes:
        source: the file or bag directory; files: its MCAP files.
        profile, library: of the first file's Header.
        duration: span of all log times [s]; message_count: all messages.
        topics: per topic.
        metadata: metadata record names.
        joints: the wheel joint names found, in wheel order (empty if none).
        effort: 'torque', 'current' or 'absent'; clock: 'header' or 'log'.
        usable: whether ``read_log`` gives a log identification can use; reason: why not.
        segments: durations of the usable segments [s]; dt: sample period [s].
        warnings: from reading.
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
        if self.usable:
            lines.append(f"effort:    {self.effort}; between samples: {self.hold or 'unknown'}")
            lines.append(f"time base: {self.clock} clock, dt = {self.dt * 1e3:.6g} ms, "
                         f"segments: {', '.join(f'{d:.3f} s' for d in self.segments)}")
        for msg in self.warnings:
            lines.append(f"warning:   {msg}")
        verdict = "yes" if self.usable else f"no: {self.reason}"
        lines.append(f"identification: {verdict}")
        return "\n".join(lines)


def inspect_log(path: str | os.PathLike, **read_options) -> LogInfo:
    """Describe a log and try ``read_log_segments`` on it.

    Args:
        path: an MCAP file or rosbag2 bag directory.
        **read_options: as :func:`read_log`.

    Returns:
        A :class:`LogInfo`; ``usable`` is False (with ``reason``) when the log cannot feed
        identification.

    Raises:
        LogError: the file itself cannot be read (corrupt, truncated, not MCAP, a .db3 bag).
    """
    from ._read import read_log_segments

    files = open_source(path, validate_crcs=read_options.get("validate_crcs", True),
                        allow_truncated=read_options.get("allow_truncated", False))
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
        logs = read_log_segments(path, **read_options)
    except LogError as e:
        info.reason = e.problem
        if read_options.get("effort") != "absent":  # still report joints and time base
            try:
                lg = read_log_segments(path, **{**read_options, "effort": "absent"})[0]
                info.joints, info.clock, info.dt = lg.joint_names, lg.clock, lg.dt
            except LogError:
                pass
        return info
    lg = logs[0]
    info.usable = True
    info.joints, info.effort, info.clock = lg.joint_names, lg.effort_kind, lg.clock
    info.segments, info.dt, info.hold = [x.duration for x in logs], lg.dt, lg.hold
    info.warnings = list(lg.warnings)
    return info
