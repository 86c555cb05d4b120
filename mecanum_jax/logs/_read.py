"""``read_log``: an MCAP file, rosbag2 bag or ROS 1 bag -> :class:`~mecanum_jax.logs.Log`.

The stages, each visited once: parse the options (``logs/_options.py``), load (scan and
validate every file, decode and merge the joint states), check (clock, effort, units, wraps and
rollovers in ``logs/_units.py``, plausibility, signs, options against the metadata), grid
(uniform samples, gaps), then attach per segment the velocity-vs-positions check and digest
(``logs/_consistency.py``), the ground truth (``logs/_pose.py``), odometry and metadata.
"""

from __future__ import annotations

import os

import numpy as np

from ._bag import open_source
from ._consistency import digest, metadata_conflicts, rate_check
from ._errors import LogError
from ._joints import (
    FOXGLOVE_JOINT_STATES,
    JOINT_STATE_TYPES,
    channels_of,
    find_channel,
    read_joints,
    ros2_decoder,
)
from ._log import Log
from ._odom import odom_on_grid, read_odometry
from ._options import ReadOptions, per_wheel, resolve
from ._pose import poses_for, read_poses
from ._time import choose_clock, to_grid
from ._units import wheel_kinematics

EFFORT_MISSING = "effort missing: this log cannot identify dynamics"
"""The problem :class:`LogError` names when a log has no usable effort (it cannot identify dynamics)."""


def read_log_segments(path: str | os.PathLike, options: ReadOptions | None = None,
                      **kwargs) -> list[Log]:
    """Like :func:`read_log`, but a log with gaps gives one :class:`Log` per segment.

    A gap longer than ``max_gap`` splits the log; each gap-free segment at least
    ``min_duration`` long becomes a :class:`Log`, shorter ones are dropped with a warning.

    Args:
        path: an ``.mcap`` file, a rosbag2 bag directory or a ROS 1 ``.bag``.
        options: a :class:`ReadOptions` (default: all defaults).
        **kwargs: fields of :class:`ReadOptions`; they override ``options``.

    Returns:
        The segments in time order, each with uniform time from its own start.

    Raises:
        LogError: as :func:`read_log`, or no segment is at least ``min_duration`` long.
        OptionError: a bad option.
    """
    return _read(path, resolve(options, kwargs))


def read_log(path: str | os.PathLike, options: ReadOptions | None = None, **kwargs) -> Log:
    """Read the wheel data of one robot from an MCAP file or a rosbag2 bag directory.

    Args:
        path: an ``.mcap`` file, or a rosbag2 bag directory (``metadata.yaml`` and one or
            several split ``.mcap`` files), read as one log.
        options: a :class:`ReadOptions` (default: all defaults).
        **kwargs: fields of :class:`ReadOptions` (they override ``options``): the topic and
            joints, signs, units (``position_unit``, ``velocity_unit``, ``counts_per_rev``,
            ``gear_ratio``, ``encoder_side``, scales), effort, clock, grid (``resample``,
            ``max_gap``, ``min_duration``), ground truth (``pose_topic``, ``pose_frames``,
            ``imu_topic``), ``validate_crcs``, ``allow_truncated``. ``odom_topic`` is a
            deprecated alias of ``pose_topic``.

    Returns:
        A :class:`~mecanum_jax.logs.Log` with uniform time from 0, wheel angles in wheel
        radians and rates in wheel rad/s.

    Raises:
        LogError: (a ValueError) the file or its content cannot give a usable log: the
            message names the file and the problem, e.g. ``effort missing: this log cannot
            identify dynamics``.
        OptionError: a bad option (one line naming it and the allowed values).
    """
    segs = read_log_segments(path, resolve(options, kwargs))
    if len(segs) > 1:
        spans = ", ".join(f"{s.duration:.3g} s" for s in segs)
        raise LogError(path, f"the log has {len(segs)} segments separated by gaps longer than "
                             f"max_gap ({spans}); raise max_gap (CLI: --max-gap), or read them "
                             "with read_log_segments (identify: --split)")
    return segs[0]


def _read(path, o: ReadOptions, files=None, *, digests: bool = True) -> list[Log]:
    """The segments of ``path`` read with ``o``; ``files``: its scanned MCAP files, where the
    caller has them already (``inspect_log``: the file is scanned once); ``digests=False``
    leaves ``Log.digest`` empty ("no digest", for ``inspect_log``, which shows none)."""
    if files is None:
        files = open_source(path, validate_crcs=o.validate_crcs, allow_truncated=o.allow_truncated)
    warnings = [w for f in files for w in f.warnings]
    metadata = {}
    for f in files:
        for name, rec in f.metadata:
            metadata.setdefault(name, {}).update(rec)
    topic = find_channel(files, o.topic, path, JOINT_STATE_TYPES + (FOXGLOVE_JOINT_STATES,),
                         "joint-state")
    raw = read_joints(files, topic, path, o.joints)
    warnings += raw.notes
    if len(raw.log_ns) < 2:
        raise LogError(path, f"topic {topic!r} has only {len(raw.log_ns)} message")
    t_ns, clock = choose_clock(raw.stamp_ns, raw.stamp_bad, raw.log_ns, o.clock, path, warnings)
    kind = o.effort
    if kind == "auto":
        kind = metadata.get("robot", {}).get("effort", "torque")
        kind = kind if kind in ("torque", "current") else "torque"
    hold = _hold(metadata)
    effort = raw.effort
    if o.effort_topic is not None and kind != "absent":
        effort = _effort_from_topic(files, o.effort_topic, path, o.joints, t_ns, clock)
    if kind == "absent":
        tau = None
    elif np.all(np.isnan(effort)):
        raise LogError(path, EFFORT_MISSING + (f" (topic {topic!r} has no effort values; pass "
                                               "effort_topic= if the torques are on another topic, "
                                               "or effort='absent' to read it without them, e.g. to "
                                               "calibrate (CLI: --effort-topic, --effort absent))"))
    elif np.all(effort[np.isfinite(effort)] == 0.0):
        raise LogError(path, EFFORT_MISSING + (f" (the effort on {topic!r} is 0 in every "
                                               "message: the driver does not report it)"))
    else:
        esign = per_wheel("effort_sign", o.effort_sign, signs=True)
        tau = effort * esign * (o.kt if (kind == "current" and o.kt is not None) else 1.0)
        if kind == "current" and o.kt is None:
            warnings.append("effort holds motor current: tau is in A (pass kt to convert; "
                            "CLI: --kt)")
    warnings += metadata_conflicts(o, metadata, raw.names)
    phi, dphi, both = wheel_kinematics(raw.phi, raw.dphi, t_ns, o, path, warnings)
    phi, dphi, tau = _implausible_to_nan(phi, dphi, tau, warnings)
    moves = np.nanmax(np.abs(np.nan_to_num(dphi)), axis=0, initial=0.0) > 0
    if not np.any(moves):
        warnings.append("the wheels never move (every rate is 0)")
    elif not np.all(moves):
        warnings.append(f"wheel(s) {[int(i) + 1 for i in np.nonzero(~moves)[0]]} never turn "
                        "(their rate is 0 throughout): a dead encoder or a wrong joint?")
    _check_signs(phi, dphi, t_ns, warnings)
    t = (t_ns - t_ns[0]) * 1e-9
    values = {"phi": phi, "dphi": dphi}
    holds = {"phi": "linear", "dphi": "linear", "tau": "zoh" if hold == "zoh" else "linear"}
    if tau is not None:
        values["tau"] = tau
    segs = to_grid(t, values, holds, resample=o.resample, max_gap=o.max_gap, path=path,
                   warnings=warnings)
    odom = read_odometry(files, o.pose_topic, path, clock, warnings)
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
            dt=seg.dt, hold=hold, geometry=_geometry(metadata), mass=_float(metadata, "mass"),
            truth=_truth(metadata), odom=odom_on_grid(odom, start_ns, tt),
            pose=poses_for(poses, start_ns, tt[-1]),
            joint_names=raw.names, effort_kind=kind, source=str(path), warnings=warnings,
            metadata=metadata, start_ns=start_ns, clock=clock, topic=topic, rate_check=rc,
            digest=digest(seg.values["phi"], seg.values["dphi"], seg.values.get("tau"),
                          dt=seg.dt) if digests else "",
            meta_effort=metadata.get("robot", {}).get("effort")))
        logs[-1].warnings = seg_warnings
    if not logs:
        raise LogError(path, f"no segment is at least {o.min_duration:g} s long")
    for lg in logs:
        lg.warnings = list(warnings) + lg.warnings
    return logs


def _hold(md) -> str | None:
    h = md.get("simulation", {}).get("hold")
    return h if h in ("zoh", "linear") else None


def _float(md, key, rec="robot") -> float | None:
    try:
        return float(md[rec][key])
    except (KeyError, ValueError):
        return None


def _geometry(md) -> dict[str, float] | None:
    g = {k: _float(md, k) for k in ("R", "r", "sx", "sy")}
    return None if any(v is None for v in g.values()) else g


def _truth(md) -> dict | None:
    """The ``simulation`` record: numbers as floats (comma lists as arrays, e.g. a per-wheel
    f), 'None' as None, other text as is."""
    sim = md.get("simulation")
    if not sim:
        return None
    out = {}
    for k, v in sim.items():
        if v == "None":
            out[k] = None
            continue
        try:
            vals = [float(x) for x in v.split(",")]
            out[k] = vals[0] if len(vals) == 1 else np.array(vals)
        except ValueError:
            out[k] = v
    return out


_LIMITS = {"wheel angle": 1e9, "wheel rate": 1e4, "effort": 1e6}  # [rad], [rad/s], [N m or A]


def _implausible_to_nan(phi, dphi, tau, warnings):
    """Samples beyond any physical robot's range (corrupt data) become NaN, i.e. dropped."""
    out = []
    for (name, lim), a in zip(_LIMITS.items(), (phi, dphi, tau), strict=True):
        if a is None:
            out.append(a)
            continue
        with np.errstate(invalid="ignore"):
            bad = np.abs(a) > lim
        if np.any(bad):
            warnings.append(f"{int(bad.any(axis=1).sum())} sample(s) with a {name} beyond "
                            f"{lim:g} treated as dropped")
            a = np.where(bad, np.nan, a)
        out.append(a)
    return out


def _check_signs(phi, dphi, t_ns, warnings):
    step = max(1, len(phi) // 20000)  # a sign flip shows on a subsample
    phi, dphi, t_ns = phi[::step], dphi[::step], t_ns[::step]
    ok = np.all(np.isfinite(phi) & np.isfinite(dphi), axis=1)
    if ok.sum() < 10:
        return
    t = (t_ns[ok] - t_ns[ok][0]) * 1e-9
    rate = np.gradient(phi[ok], t, axis=0)
    for i in range(4):
        a, b = rate[:, i], dphi[ok][:, i]
        if np.std(a) > 0 and np.std(b) > 0 and np.corrcoef(a, b)[0, 1] < -0.5:
            warnings.append(f"wheel {i + 1}: velocity has the opposite sign of the position's "
                            "rate; check position_sign/velocity_sign (CLI: --position-sign, --velocity-sign)")


def _effort_from_topic(files, topic, path, joints, t_ns, clock):
    """Effort [n, 4] from a command topic, held (zoh) onto the joint-state times."""
    find_channel(files, topic, path, (), "effort")
    times, vals = [], []
    for f in files:
        for ch in channels_of(f, topic):
            s = f.schema_of(ch)
            name = s.name if s else ""
            if name in JOINT_STATE_TYPES:
                raw = read_joints([f], topic, path, joints)
                use_header = clock == "header" and not raw.stamp_bad
                times.append(raw.stamp_ns if use_header else raw.log_ns)
                vals.append(raw.effort)
            elif name.endswith("MultiArray") and ch.message_encoding == "cdr":
                dec = ros2_decoder(f, ch, path)
                msgs = f.messages.get(ch.id)
                if msgs is None:
                    continue
                rows = [np.asarray(list(dec(d).data), float) for d in msgs.payloads()]
                if any(len(r) != 4 for r in rows):
                    raise LogError(path, f"{topic!r} must carry 4 values (wheel order) per message")
                times.append(msgs.log_time.astype(np.int64))
                vals.append(np.array(rows).reshape(-1, 4))
            else:
                raise LogError(path, f"effort topic {topic!r} has type {name!r}; expected a "
                                     "JointState or a Float64MultiArray")
    if not times or sum(len(v) for v in vals) == 0:
        raise LogError(path, f"effort topic {topic!r} has no messages; " + EFFORT_MISSING)
    tc, vc = np.concatenate(times), np.concatenate(vals)
    order = np.argsort(tc, kind="stable")
    tc, vc = tc[order], vc[order]
    j = np.searchsorted(tc, t_ns, side="right") - 1
    out = np.where((j >= 0)[:, None], vc[np.clip(j, 0, None)], np.nan)
    return out
