"""The effort stage of the reader: what the effort field holds, where it comes from, and tau.

``effort`` 'auto' takes what the ``robot`` metadata says ('torque' or 'current'; torque when it
says nothing), 'absent' reads no effort. The effort comes from the joint states, or from
``effort_topic`` (a JointState or a Float64MultiArray, held onto the joint-state times). A log
without usable effort raises [`EFFORT_MISSING`][mecanum_jax.logs.EFFORT_MISSING].
"""

from __future__ import annotations

import numpy as np

from .._codecs import _joint_state, _multi_array
from .._codecs._channels import channels_of, find_channel
from .._errors import LogError
from ._options import ReadOptions, per_wheel
from ._wheels import RawJoints, read_joints

EFFORT_MISSING = "effort missing: this log cannot identify dynamics"
"""The problem [`LogError`][mecanum_jax.logs.LogError] names when a log has no usable effort (it cannot identify
dynamics)."""


def effort_kind(o: ReadOptions, metadata: dict) -> str:
    """'torque', 'current' or 'absent': ``o.effort``, 'auto' resolved from the metadata."""
    kind = o.effort
    if kind == "auto":
        kind = metadata.get("robot", {}).get("effort", "torque")
        kind = kind if kind in ("torque", "current") else "torque"
    return kind


def read_effort(files, raw: RawJoints, kind: str, o: ReadOptions, path, t_ns, clock, warnings):
    """tau (n, 4) on the joint-state times, signed and (``kt``) converted; None for 'absent'.

    Raises:
        LogError: [`EFFORT_MISSING`][mecanum_jax.logs.EFFORT_MISSING], with why (no values, all zero, an empty topic).
    """
    if kind == "absent":
        return None
    topic = raw.topic
    effort = raw.effort
    if o.effort_topic is not None:
        effort = _effort_from_topic(files, o.effort_topic, path, o.joints, t_ns, clock)
    if np.all(np.isnan(effort)):
        raise LogError(path, EFFORT_MISSING + (f" (topic {topic!r} has no effort values; pass "
                                               "effort_topic= if the torques are on another topic, "
                                               "or effort='absent' to read it without them, e.g. to "
                                               "calibrate (CLI: --effort-topic, --effort absent))"))
    if np.all(effort[np.isfinite(effort)] == 0.0):
        raise LogError(path, EFFORT_MISSING + (f" (the effort on {topic!r} is 0 in every "
                                               "message: the driver does not report it)"))
    esign = per_wheel("effort_sign", o.effort_sign, signs=True)
    tau = effort * esign * (o.kt if (kind == "current" and o.kt is not None) else 1.0)
    if kind == "current" and o.kt is None:
        warnings.append("effort holds motor current: tau is in A (pass kt to convert; "
                        "CLI: --kt)")
    return tau


def _effort_from_topic(files, topic, path, joints, t_ns, clock):
    """Effort [n, 4] from a command topic, held (zoh) onto the joint-state times."""
    find_channel(files, topic, path, (), "effort")
    times, vals = [], []
    for f in files:
        for ch in channels_of(f, topic):
            s = f.schema_of(ch)
            name = s.name if s else ""
            if name in _joint_state.ROS_TYPES:
                raw = read_joints([f], topic, path, joints)
                use_header = clock == "header" and not raw.stamp_bad
                times.append(raw.stamp_ns if use_header else raw.log_ns)
                vals.append(raw.effort)
            elif _multi_array.is_multi_array(name, ch):
                got = _multi_array.wheel_values(f, ch, path, topic)
                if got is None:
                    continue
                times.append(got[0])
                vals.append(got[1])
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
