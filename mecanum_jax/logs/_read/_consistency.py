"""Checks of a log against itself, on every read: velocity vs positions, content digest,
options vs metadata.

* `rate_check`: the velocity field against the rate of the wheel angles. Over windows of
  ``RATE_WINDOW`` the integral of the velocity is compared with the change of the angle (which
  the quantisation of ticks barely affects); the per-wheel ratio is the median over the windows
  in which the wheel turns (by either field: positions read with a wrong ``counts_per_rev``
  barely turn, and that is what the check is for). The lag is the shift of the (rescaled) velocity that best matches
  the angles' rate (least mean square difference, refined between samples by a parabola). A
  ratio off 1 by more than ``RATIO_TOL`` is a warning naming the factor and what probably
  explains it (rpm, rad/min, degrees, a gear ratio).
* `digest`: a hash of the wheel data, equal for equal logs (duplicate detection).
* `metadata_conflicts`: read options that contradict the log's own metadata.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._nd import median, percentile
from ._options import POSITION_UNITS, VELOCITY_UNITS

RATE_WINDOW = 0.5  # [s] windows over which velocity and positions are compared
RATIO_TOL = 0.05  # a ratio within 5% of 1 is consistent (ticks, noise and slip stay inside)
MAX_LAG = 0.5  # [s] largest lag searched
LAG_SAMPLES = 1 << 15  # samples the lag is estimated on (the middle of a longer log)
MAX_GEAR, GEAR_TOL = 30, 0.02  # gear ratios named as an explanation: 2..30, within 2%
REST_TOL = 0.15  # a unit with a leftover factor within 15% is named, with the leftover
# units a driver may use, with their factor to rad/s or rad
_VELOCITY = {"rad/s": 1.0, "rpm": 2 * math.pi / 60, "rad/min": 1 / 60, "deg/s": math.pi / 180,
             "rev/s": 2 * math.pi}
_POSITION = {"rad": 1.0, "deg": math.pi / 180, "rev": 2 * math.pi}


@dataclasses.dataclass(frozen=True)
class RateCheck:
    """The velocity field checked against the rate of the positions.

    Attributes:
        ratio: (4,) median of velocity / d(phi)/dt per wheel (NaN for a wheel that hardly turns).
        lag_s: lag of the velocity field behind the positions' rate [s] (NaN if unknown).
        consistent: every finite ratio is within ``RATIO_TOL`` of 1.
        message: one line naming the probable cause and factor, or "" when consistent.
    """

    ratio: np.ndarray
    lag_s: float
    consistent: bool
    message: str


def _ratios(phi, dphi, dt) -> np.ndarray:
    k = max(2, int(round(RATE_WINDOW / dt)))
    out = np.full(4, np.nan)
    if len(phi) <= 2 * k:
        return out
    v = np.concatenate([np.zeros((1, 4)), np.cumsum(0.5 * (dphi[1:] + dphi[:-1]) * dt, axis=0)])
    step = max(1, k // 4)  # windows overlapping by three quarters are enough
    dp = (phi[k:] - phi[:-k])[::step]
    dv = (v[k:] - v[:-k])[::step]
    for i in range(4):
        big = percentile(np.abs(dp[:, i]), 95)
        big_v = percentile(np.abs(dv[:, i]), 95)
        if not max(big, big_v) > 0.05:  # the wheel turns less than 0.05 rad in most windows, by
            continue  # both fields (by one only: one of them is in the wrong unit, so compare)
        m = (np.abs(dp[:, i]) > 0.3 * big) & (dp[:, i] != 0)
        if not m.any():
            continue
        out[i] = median(dv[m, i] / dp[m, i])
    return out


def _lag(phi, dphi, dt, ratio) -> float:
    """Shift [s] of the rescaled velocity that best matches the positions' rate."""
    use = np.isfinite(ratio)
    if not np.any(use):
        return math.nan
    if len(phi) > LAG_SAMPLES:  # a constant of the driver: the middle of a long log suffices
        a = (len(phi) - LAG_SAMPLES) // 2
        phi, dphi = phi[a : a + LAG_SAMPLES], dphi[a : a + LAG_SAMPLES]
    r = np.nan_to_num(np.gradient(phi[:, use], dt, axis=0))
    v = np.nan_to_num(dphi[:, use] / ratio[use])
    n = len(r)
    m = min(int(MAX_LAG / dt), n // 4)
    if m < 2:
        return math.nan
    # msd(s) = mean over t in [m, n-m) of (v[t+s] - r[t])^2, for s in [-m, m]: the v^2 sums by
    # a cumulative sum, the cross term by one FFT correlation per wheel (O(n log n), not O(n m))
    r_mid = r[m : n - m]
    size = 1 << int(np.ceil(np.log2(n + len(r_mid))))
    cross = np.fft.irfft(np.fft.rfft(v, size, axis=0) * np.conj(np.fft.rfft(r_mid, size, axis=0)),
                         size, axis=0)[: 2 * m + 1].sum(1)
    c2 = np.concatenate([[0.0], np.cumsum((v**2).sum(1))])
    vv = c2[np.arange(2 * m + 1) + len(r_mid)] - c2[np.arange(2 * m + 1)]
    c = vv - 2 * cross + (r_mid**2).sum()
    j = int(np.argmin(c))
    frac = 0.0
    if 0 < j < 2 * m:
        a, b, d = c[j - 1], c[j], c[j + 1]
        den = a - 2 * b + d
        frac = 0.5 * (a - d) / den if den > 0 else 0.0
    return float((j - m + frac) * dt)


def _hint(field, unit, factor) -> str:
    """How to say that ``field`` is in ``unit`` (factor to rad or rad/s)."""
    choices = VELOCITY_UNITS if field == "velocity" else POSITION_UNITS
    if unit in choices:
        return f"{field}_unit='{unit}'; CLI --{field}-unit {unit}"
    return f"{field}_scale={factor:.6g} with the current unit; CLI --{field}-scale"


def _candidates(o):
    """(explanation, ratio it would cause): a field in another unit than the one assumed.

    A velocity field in unit u read as unit a gives a ratio a/u; a position field, u/a.
    """
    out = []
    for field, table, assumed_unit, power in (("velocity", _VELOCITY, o.velocity_unit, 1),
                                              ("position", _POSITION, o.position_unit, -1)):
        if assumed_unit not in table:
            continue
        assumed = table[assumed_unit]
        for u, f in table.items():
            if u != assumed_unit:
                out.append((f"the {field} field is probably in {u}, not {assumed_unit} "
                            f"({_hint(field, u, f / assumed)})", (assumed / f) ** power))
    return out


def _explain(ratio: float, o) -> str:
    """What probably makes the velocity field ``ratio`` times the positions' rate."""
    a = abs(ratio)
    sign = "" if ratio > 0 else ("; the two fields also have opposite signs (velocity_sign; "
                                 "CLI --velocity-sign)")
    cands = _candidates(o)
    for what, c in cands:
        if abs(a / c - 1) < RATIO_TOL:
            return what + sign
    what, c = min([("", 1.0)] + cands, key=lambda wc: abs(math.log(a / wc[1])))
    rest = a / c
    if not abs(math.log(rest)) < REST_TOL:
        what, rest = "", a
        for gear, side in ((a, "velocity"), (1 / a, "position")):
            if 1.5 < gear < MAX_GEAR + 0.5 and abs(gear / round(gear) - 1) < GEAR_TOL:
                return (f"the {side} field probably measures the other shaft of a gear of ratio "
                        f"about {round(gear)} (gear_ratio, encoder_side; CLI --gear-ratio, "
                        "--encoder-side)" + sign)
    head = what + "; the rest, " if what else ""
    return (f"{head}a factor of {rest:.4g} that matches no unit: counts_per_rev or gear_ratio may be off "
            "by it (a calibration finds which), or the driver scales the velocity" + sign)


def rate_check(phi, dphi, dt, o) -> RateCheck:
    """Check the velocity field ``dphi`` [rad/s] against the rate of ``phi`` [rad] (uniform
    grid of period ``dt``); ``o`` the read options (named in the message)."""
    ratio = _ratios(phi, dphi, dt)
    lag = _lag(phi, dphi, dt, ratio)
    fin = ratio[np.isfinite(ratio)]
    ok = bool(np.all(np.abs(fin - 1) <= RATIO_TOL))
    msg = ""
    if not ok:
        med = median(fin)
        per = ", ".join("-" if not np.isfinite(x) else f"{x:.4g}" for x in ratio)
        msg = (f"the velocity field is {med:.4g}x the rate of the positions (per wheel {per}): "
               + _explain(med, o))
    return RateCheck(ratio=ratio, lag_s=lag, consistent=ok, message=msg)


def digest(*arrays, dt: float) -> str:
    """SHA-256 (hex) of the arrays' float64 bytes and the period: equal for equal wheel data."""
    import hashlib  # here: log-info, which shows no digest, does not load OpenSSL for it

    h = hashlib.sha256(np.float64(dt).tobytes())
    for a in arrays:
        if a is not None:
            h.update(np.ascontiguousarray(a, np.float64).tobytes())
    return h.hexdigest()


def metadata_conflicts(o, metadata, joint_names) -> list[str]:
    """Warnings for explicit read options that contradict the log's ``robot`` metadata."""
    robot = metadata.get("robot", {})
    sim = metadata.get("simulation", {})
    out = []
    meta_effort = robot.get("effort")
    if o.effort in ("torque", "current") and meta_effort in ("torque", "current") \
            and o.effort != meta_effort:
        out.append(f"effort={o.effort!r} contradicts the log's metadata, which says the effort "
                   f"field holds {meta_effort} (CLI: --effort)")
    if o.kt is not None and "kt" in sim:
        try:
            kt = float(sim["kt"])
        except ValueError:
            kt = None
        if kt is not None and not math.isclose(kt, o.kt, rel_tol=1e-6):
            out.append(f"kt={o.kt:g} contradicts the log's metadata, which says kt = {kt:g}")
    listed = tuple(s for s in robot.get("joints", "").split(",") if s)
    if o.joints is not None and len(listed) == 4 and tuple(o.joints) != listed:
        out.append(f"joints={tuple(o.joints)} contradicts the log's metadata, which lists the "
                   f"wheels as {listed}")
    return out
