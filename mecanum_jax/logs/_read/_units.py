"""Wheel angles and rates from the fields as the driver wrote them (units, wraps, rollovers).

The order matters and is the same on every read:

1. Positions in the reported unit are made continuous: an encoder counter that rolls over
   (integer overflow: a jump by about 2^bits) is unrolled, with a warning; angles reported in
   (-pi, pi] (or [0, 2 pi), or the same in degrees) are unwrapped, within each gap-free stretch
   only (across a gap longer than ``max_gap`` the number of turns is unknown). Cumulative
   positions (ticks, or angles that leave that range) are never unwrapped.
2. Both fields are converted to the wheel: the unit, ``counts_per_rev`` N, the gear ratio T
   (motor side), the per-wheel scale and the sign.
3. Rates missing from the log (or ``velocity_unit='derive'``) are differentiated from the
   continuous wheel angles, within gap-free stretches; angles missing from the log are
   integrated from the rates.
"""

from __future__ import annotations

import math

import numpy as np

from .._errors import LogError
from ._options import ReadOptions, per_wheel

_TO_RAD = {"rad": 1.0, "deg": math.pi / 180.0, "rad/s": 1.0, "rpm": 2 * math.pi / 60.0,
           "rad/min": 1.0 / 60.0}
_PERIOD = {"rad": 2 * math.pi, "deg": 360.0}


def unit_factor(unit: str, o: ReadOptions) -> float:
    """Factor from the field's ``unit`` (on the encoder's shaft) to wheel radians (per s)."""
    f = 2 * math.pi / o.counts_per_rev if unit.startswith("ticks") else _TO_RAD[unit]
    return f / o.gear_ratio if o.encoder_side == "motor" else f


def stretches(t: np.ndarray, ok: np.ndarray, max_gap: float) -> list[np.ndarray]:
    """Indices of the rows with ``ok`` set, split where consecutive ones are further apart
    than ``max_gap`` [s]."""
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:
        return []
    cut = np.nonzero(np.diff(t[idx]) > max_gap)[0]
    return np.split(idx, cut + 1)


def _unroll_counter(p: np.ndarray, warnings: list[str]) -> np.ndarray:
    """Undo the integer overflow of tick counters (per wheel, over its finite samples)."""
    p = p.copy()
    for i in range(p.shape[1]):
        ok = np.isfinite(p[:, i])
        v = p[ok, i]
        if len(v) < 2:
            continue
        span = float(v.max() - v.min())
        if span < 255:
            continue
        bits = int(math.ceil(math.log2(span + 1)))
        m = 2.0**bits
        d = np.diff(v)
        jumps = np.abs(d) > m / 2
        if not np.any(jumps):
            continue
        d = d - m * np.round(d / m)
        p[ok, i] = v[0] + np.concatenate([[0.0], np.cumsum(d)])
        warnings.append(f"wheel {i + 1}: the encoder counter rolled over {int(jumps.sum())} "
                        f"time(s) (a {bits}-bit counter): unrolled")
    return p


def _unwrap_angles(p, t, unit, max_gap, warnings) -> np.ndarray:
    """Unwrap angles reported in one turn's range, within gap-free stretches only."""
    period = _PERIOD[unit]
    ok = np.all(np.isfinite(p), axis=1)
    if ok.sum() < 2:
        return p
    v = p[ok]
    tol = 1e-6 * period
    in_turn = (v.min() >= -period / 2 - tol and v.max() <= period / 2 + tol) or (
        v.min() >= -tol and v.max() <= period + tol)
    parts = stretches(t, ok, max_gap)
    big = np.zeros(p.shape[1], bool)  # per wheel: a jump of over half a turn within a stretch
    for idx in parts:
        big |= np.any(np.abs(np.diff(p[idx], axis=0)) > period / 2, axis=0)
    if not np.any(big):
        return p
    if not in_turn:
        wheels = [int(i) + 1 for i in np.nonzero(big)[0]]
        warnings.append(f"wheel(s) {wheels}: the position jumps by more than half a turn between "
                        "samples; the angles are cumulative, so they are not unwrapped")
        return p
    p = p.copy()
    for idx in parts:
        p[idx] = np.unwrap(p[idx], axis=0, period=period)
    warnings.append(f"wheel angles are reported within one turn: unwrapped ({unit}, "
                    "never across a gap)")
    return p


def derive(phi: np.ndarray, t: np.ndarray, max_gap: float) -> np.ndarray:
    """d(phi)/dt [rad/s] at the samples, within gap-free stretches (NaN where undefined)."""
    out = np.full_like(phi, np.nan)
    for idx in stretches(t, np.all(np.isfinite(phi), axis=1), max_gap):
        if len(idx) >= 2:
            out[idx] = np.gradient(phi[idx], t[idx], axis=0)
    return out


def _converted(x: np.ndarray, factor, field: str, unit: str, path) -> np.ndarray:
    """``x * factor``, refused in one line where a finite value overflows (a scale, gear ratio
    or count per revolution far out of range), instead of NumPy's overflow warning and infs."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = x * factor
    bad = np.isfinite(x) & ~np.isfinite(out)
    if np.any(bad):
        raise LogError(path, f"the {field} field overflows when converted from {unit} to "
                       f"radians (largest value {float(np.max(np.abs(x[bad]))):g} times factor "
                       f"{np.max(np.abs(np.broadcast_to(factor, (4,)))):g}): check the "
                       f"{field} scale, gear_ratio and counts_per_rev")
    return out


def wheel_kinematics(pos, vel, t_ns, o: ReadOptions, path, warnings):
    """Wheel angles [rad] and rates [rad/s] (n, 4) from the raw fields (NaN where absent).

    Args:
        pos, vel: (n, 4) the position and velocity fields as logged, wheel order.
        t_ns: (n,) the sample times [ns] on the chosen clock.
        o: the read options (units, signs, scales, ``max_gap``).
        path, warnings: for messages.

    Returns:
        ``(phi, dphi, both)``: ``both`` is True when the rates come from the velocity field
        and the angles from the position field (so that one can be checked against the other).

    Raises:
        LogError: the joint states carry neither position nor velocity.
    """
    t = (t_ns - t_ns[0]) * 1e-9
    has_p = not np.all(np.isnan(pos))
    has_v = not np.all(np.isnan(vel)) and o.velocity_unit != "derive"
    if not has_p and not has_v:
        raise LogError(path, "the joint states carry neither position nor velocity"
                       + (" (velocity_unit='derive' needs positions)"
                          if o.velocity_unit == "derive" else ""))
    sign_p = per_wheel("position_sign", o.position_sign, signs=True)
    sign_v = per_wheel("velocity_sign", o.velocity_sign, signs=True)
    phi = dphi = None
    if has_p:
        if o.position_unit == "ticks":
            pos = _unroll_counter(pos, warnings)
        else:
            pos = _unwrap_angles(pos, t, o.position_unit, o.max_gap, warnings)
        phi = _converted(pos, unit_factor(o.position_unit, o)
                         * per_wheel("position_scale", o.position_scale) * sign_p,
                         "position", o.position_unit, path)
    if has_v:
        dphi = _converted(vel, unit_factor(o.velocity_unit, o)
                          * per_wheel("velocity_scale", o.velocity_scale) * sign_v,
                          "velocity", o.velocity_unit, path)
    else:
        if o.velocity_unit != "derive":
            warnings.append("velocity missing: wheel rates differentiated from positions")
        dphi = derive(phi, t, o.max_gap)
    if phi is None:
        warnings.append("position missing: wheel angles integrated from rates")
        steps = 0.5 * (dphi[1:] + dphi[:-1]) * np.diff(t)[:, None]
        phi = np.concatenate([np.zeros((1, 4)), np.cumsum(steps, axis=0)])
    return phi, dphi, has_p and has_v
