"""``read_log``: an MCAP file, rosbag2 bag or ROS 1 bag -> [`Log`][mecanum_jax.logs.Log].

A pipeline whose stages are each visited once, in this order:

1. options: parsed and checked once (``_options.resolve``);
2. scan: every file scanned and validated (``_container/_bag.open_source``);
3. decode: the joint states decoded (``_codecs``) and merged into wheel order (``_wheels``);
4. check: the clock (``_time.choose_clock``), the effort (``_effort``), the options against
   the metadata (``_consistency``), units, wraps and rollovers (``_units``), plausibility and
   signs (``_checks``);
5. grid: uniform samples, gaps split segments (``_time.to_grid``);
6. attach, per segment: the velocity-vs-positions check and digest (``_consistency``),
   odometry (``_odometry``), ground truth (``_ground_truth``) and metadata (``_metadata``).
"""

from __future__ import annotations

import os

import numpy as np

from .._container._bag import open_source
from .._errors import LogError
from .._log import Log
from ._checks import check_motion, check_signs, implausible_to_nan
from ._consistency import digest, metadata_conflicts, rate_check
from ._effort import effort_kind, read_effort
from ._ground_truth import poses_for, read_poses
from ._metadata import float_of, geometry_of, hold_of, merged_metadata, truth_of
from ._odometry import odom_on_grid, read_odometry
from ._options import ReadOptions, resolve
from ._time import choose_clock, to_grid
from ._units import wheel_kinematics
from ._wheels import read_wheels


def read_log_segments(path: str | os.PathLike, options: ReadOptions | None = None,
                      **kwargs) -> list[Log]:
    """Like [`read_log`][mecanum_jax.logs.read_log], but a log with gaps gives one [`Log`][mecanum_jax.logs.Log] per
    segment.

    A gap longer than ``max_gap`` splits the log; each gap-free segment at least
    ``min_duration`` long becomes a [`Log`][mecanum_jax.logs.Log], shorter ones are dropped with a warning.

    Args:
        path: an ``.mcap`` file, a rosbag2 bag directory or a ROS 1 ``.bag``.
        options: a [`ReadOptions`][mecanum_jax.logs.ReadOptions] (default: all defaults).
        **kwargs: fields of [`ReadOptions`][mecanum_jax.logs.ReadOptions]; they override ``options``.

    Returns:
        The segments in time order, each with uniform time from its own start.

    Raises:
        LogError: as [`read_log`][mecanum_jax.logs.read_log], or no segment is at least ``min_duration`` long.
        OptionError: a bad option.
    """
    return read_segments(path, resolve(options, kwargs))


def read_log(path: str | os.PathLike, options: ReadOptions | None = None, **kwargs) -> Log:
    """Read the wheel data of one robot from an MCAP file or a rosbag2 bag directory.

    Args:
        path: an ``.mcap`` file, or a rosbag2 bag directory (``metadata.yaml`` and one or
            several split ``.mcap`` files), read as one log.
        options: a [`ReadOptions`][mecanum_jax.logs.ReadOptions] (default: all defaults).
        **kwargs: fields of [`ReadOptions`][mecanum_jax.logs.ReadOptions] (they override ``options``): the topic and
            joints, signs, units (``position_unit``, ``velocity_unit``, ``counts_per_rev``,
            ``gear_ratio``, ``encoder_side``, scales), effort, clock, grid (``resample``,
            ``max_gap``, ``min_duration``), ground truth (``pose_topic``, ``pose_frames``,
            ``imu_topic``), ``validate_crcs``, ``allow_truncated``. ``odom_topic`` is a
            deprecated alias of ``pose_topic``.

    Returns:
        A [`Log`][mecanum_jax.logs.Log] with uniform time from 0, wheel angles in wheel
        radians and rates in wheel rad/s.

    Raises:
        LogError: (a ValueError) the file or its content cannot give a usable log: the
            message names the file and the problem, e.g. ``effort missing: this log cannot
            identify dynamics``.
        OptionError: a bad option (one line naming it and the allowed values).

    Examples:
        >>> from mecanum_jax.logs import read_log, simulate_log
        >>> path, _ = simulate_log("run.mcap", duration=2.0, rate=200.0, seed=0)  # a log to read
        >>> log = read_log(path)
        >>> log.phi.shape, log.dt  # 401 samples of the 4 wheels, 5 ms apart
        ((401, 4), 0.005)
    """
    segs = read_segments(path, resolve(options, kwargs))
    if len(segs) > 1:
        spans = ", ".join(f"{s.duration:.3g} s" for s in segs)
        nan = next((w.replace(" treated as dropped", "") for w in segs[0].warnings if "NaN/inf" in w), None)
        cause = f", where {nan} count as missing" if nan else ""
        raise LogError(path, f"the log has {len(segs)} segments separated by gaps longer than "
                             f"max_gap ({spans}){cause}; raise max_gap (CLI: --max-gap), or read them "
                             "with read_log_segments (identify: --split)")
    return segs[0]


def read_segments(path, o: ReadOptions, files=None, *, digests: bool = True) -> list[Log]:
    """The segments of ``path`` read with the checked options ``o`` (stages 2-6).

    Args:
        path: the log (for messages, and to scan when ``files`` is None).
        o: checked options (``_options.resolve``).
        files: its scanned MCAP files, where the caller has them already (``inspect_log``:
            the file is scanned once).
        digests: False leaves ``Log.digest`` empty ("no digest", for ``inspect_log``, which
            shows none).
    """
    if files is None:  # scan
        files = open_source(path, validate_crcs=o.validate_crcs, allow_truncated=o.allow_truncated)
    warnings = [w for f in files for w in f.warnings]
    metadata = merged_metadata(files)
    raw = read_wheels(files, o, path)  # decode
    warnings += raw.notes
    t_ns, clock = choose_clock(raw.stamp_ns, raw.stamp_bad, raw.log_ns, o.clock, path, warnings)  # check
    kind = effort_kind(o, metadata)
    tau = read_effort(files, raw, kind, o, path, t_ns, clock, warnings)
    warnings += metadata_conflicts(o, metadata, raw.names)
    phi, dphi, both = wheel_kinematics(raw.phi, raw.dphi, t_ns, o, path, warnings)
    phi, dphi, tau = implausible_to_nan(phi, dphi, tau, warnings)
    check_motion(dphi, warnings)
    check_signs(phi, dphi, t_ns, warnings)
    hold = hold_of(metadata)
    values = {"phi": phi, "dphi": dphi}  # grid
    holds = {"phi": "linear", "dphi": "linear", "tau": "zoh" if hold == "zoh" else "linear"}
    if tau is not None:
        values["tau"] = tau
    segs = to_grid((t_ns - t_ns[0]) * 1e-9, values, holds, resample=o.resample, max_gap=o.max_gap,
                   path=path, warnings=warnings)
    odom = read_odometry(files, o.pose_topic, path, clock, warnings)  # attach
    poses = read_poses(files, o, path, clock, warnings)
    logs = []
    for seg in segs:
        n = len(seg.values["phi"])
        dur = (n - 1) * seg.dt
        if dur < o.min_duration:
            if len(segs) == 1:
                raise LogError(path, f"the log is {dur:.3g} s long; at least "
                                     f"{o.min_duration:g} s is needed (min_duration; CLI: "
                                     "--min-duration)")
            warnings.append(f"dropped a {dur:.3g} s segment (shorter than min_duration)")
            continue
        start_ns = int(t_ns[0] + round(seg.t0 * 1e9))
        tt = seg.dt * np.arange(n)
        rc = rate_check(seg.values["phi"], seg.values["dphi"], seg.dt, o) if both else None
        seg_warnings = [] if rc is None or rc.consistent else [rc.message]
        logs.append(Log(
            t=tt, phi=seg.values["phi"], dphi=seg.values["dphi"], tau=seg.values.get("tau"),
            dt=seg.dt, hold=hold, geometry=geometry_of(metadata), mass=float_of(metadata, "mass"),
            truth=truth_of(metadata), odom=odom_on_grid(odom, start_ns, tt),
            pose=poses_for(poses, start_ns, tt[-1]),
            joint_names=raw.names, effort_kind=kind, source=str(path), warnings=warnings,
            metadata=metadata, start_ns=start_ns, clock=clock, topic=raw.topic, rate_check=rc,
            digest=digest(seg.values["phi"], seg.values["dphi"], seg.values.get("tau"),
                          dt=seg.dt) if digests else "",
            meta_effort=metadata.get("robot", {}).get("effort")))
        logs[-1].warnings = seg_warnings
    if not logs:
        raise LogError(path, f"no segment is at least {o.min_duration:g} s long")
    for lg in logs:
        lg.warnings = list(warnings) + lg.warnings
    return logs
