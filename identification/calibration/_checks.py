"""Checks of the wheel data against the ground truth, and the velocity field against positions.

* Wheel order and signs: the ground truth's body velocity (capture body taken as the centre,
  nominal geometry) gives each wheel's expected rate by the inverse kinematics (2.5)-(2.9) of
  [HR2017]; each measured wheel is compared with every expected wheel, both signs. A wheel
  whose best match is another wheel, or its own with the sign flipped, is reported, every one,
  with all the explanations the motion cannot tell apart (with little sideways motion a front
  wheel's expected rate is its rear neighbour's). The capture body's heading offset is taken
  out first (``heading_estimate``: from the direction of travel), and the ground truth's
  glitches are already gone (``_truth.despike``), so neither passes for a wheel fault.
* The velocity field (``Log.dphi``) against the rate of the positions: the common scale
  ``velocity_scale`` (velocity / position rate: 1 when both fields are in the units read) and the
  lag ``velocity_lag`` (the velocity field is late by this much) by least squares over a grid of
  lags (the positions' rate, noisy from quantisation, regressed on the velocity field; both
  averaged over ``SMOOTH``), with a delete-one-block jackknife for their standard deviations. With ticks for the
  positions and a motor speed for the velocity, ``velocity_scale`` is N_nominal / N.
"""

from __future__ import annotations

import numpy as np

from ._data import WHEELS, Prepared

MATCH_BETTER = 0.5  # another (wheel, sign) explains a wheel this much better: flagged
MATCH_BAD = 0.5  # ... and its own explains it worse than this (relative RMS error)
TIE = 0.25  # two explanations whose expected rates differ by less (relative RMS): indistinct
LAG_SPAN = 0.3  # s: the velocity-field lag is searched in +-0.3 s
JK_BLOCKS = 20
DERIVED = 1e-3  # velocity within 0.1% RMS of the positions' gradient: derived from them
SMOOTH = 0.25  # s: both fields are averaged over this before comparing (tick quantisation)


def _smooth_rate(pr: Prepared, width: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    dt = float(np.median(np.diff(pr.t)))
    n = max(1, int(round(width / dt)))
    kern = np.ones(n) / n
    rate = np.stack([np.convolve(pr.dph[:, i], kern, mode="same") for i in range(4)], 1) / dt
    return 0.5 * (pr.t[1:] + pr.t[:-1]), rate


def _truth_velocity(pr: Prepared, tq: np.ndarray, heading: float = 0.0):
    """Body velocity (vx, vy) [m/s] and yaw rate [rad/s] of the ground truth at ``tq``, in the
    frame turned by ``-heading`` from the capture body's (the robot's, for its heading offset)."""
    h = 0.1
    a = [np.interp(tq + d, pr.tg, v) for d in (-h, h) for v in (pr.gx, pr.gy, pr.gyaw)]
    vxw, vyw, w = (a[3] - a[0]) / (2 * h), (a[4] - a[1]) / (2 * h), (a[5] - a[2]) / (2 * h)
    yaw = np.interp(tq, pr.tg, pr.gyaw) - heading
    return np.cos(yaw) * vxw + np.sin(yaw) * vyw, -np.sin(yaw) * vxw + np.cos(yaw) * vyw, w


def heading_estimate(pr: Prepared, k: float, lag: float) -> float | None:
    """The capture body's heading minus the robot's [rad], from the direction of travel: the
    angle between the body velocity the wheels give (nominal (2.16)-(2.17)) and the captured
    one (a reversed wheel misleads it: `wheel_check` keeps it only where it lets the
    wheels match better)."""
    tm, meas = _smooth_rate(pr)
    tq = tm + lag
    ok = (tq > pr.tg[0] + 0.2) & (tq < pr.tg[-1] - 0.2)
    if ok.sum() < 20:
        return None
    vx, vy, _ = _truth_velocity(pr, tq[ok])
    m = meas[ok]
    wx = k / 4 * m.sum(1)
    wy = k / 4 * (-m[:, 0] + m[:, 1] + m[:, 2] - m[:, 3])
    c = np.sum((wx + 1j * wy) * np.conj(vx + 1j * vy))
    if abs(c) < 1e-12:
        return None
    return float(np.angle(c))


def _match_errors(pr: Prepared, k: float, s: float, lag: float, heading: float):
    tm, meas = _smooth_rate(pr)
    tq = tm + lag
    ok = (tq > pr.tg[0] + 0.2) & (tq < pr.tg[-1] - 0.2)
    if ok.sum() < 20:
        return None
    tq, meas = tq[ok], meas[ok]
    vx, vy, w = _truth_velocity(pr, tq, heading)
    exp = np.stack([vx - vy - s * w, vx + vy + s * w, vx + vy - s * w, vx - vy + s * w], 1) / k
    errs = []
    for i in range(4):
        norm = np.sqrt(np.mean(meas[:, i] ** 2)) + 1e-12
        errs.append({(j, sg): np.sqrt(np.mean((meas[:, i] - sg * exp[:, j]) ** 2)) / norm
                     for j in range(4) for sg in (1, -1)})
    # how far apart the candidates' expected rates are (relative to each wheel's own rate):
    # with little sideways motion a front wheel's is its rear neighbour's
    apart = [{(j, sg): {(jj, ss): np.sqrt(np.mean((sg * exp[:, j] - ss * exp[:, jj]) ** 2))
                        / (np.sqrt(np.mean(meas[:, i] ** 2)) + 1e-12)
                        for jj in range(4) for ss in (1, -1)} for j in range(4) for sg in (1, -1)}
             for i in range(4)]
    return errs, apart


def wheel_check(pr: Prepared, k: float, s: float,
                headings: tuple[float, ...] = (0.0,)) -> tuple[list[str], float]:
    """One line per wheel that looks swapped or reversed (empty when all match), and the
    heading offset [rad] of the capture body the comparison took out.

    Compared at the coarse time offset and at none, and with each of ``headings`` taken out
    of the capture body's heading, whichever lets the wheels be matched best (a swapped wheel
    also misleads the coarse offset, which matches yaw rates; a reversed one the heading
    estimate). Where the motion cannot tell two explanations apart (front from rear with
    little sideways motion), both are named.
    """
    cands = [(e, h) for h in headings for e in (_match_errors(pr, k, s, lag, h)
                                                 for lag in {pr.lag0, 0.0}) if e is not None]
    if not cands:
        return [], 0.0
    # best: where the wheels match their own expected rates best (a body turned 90 deg matches
    # other wheels well too, but not its own)
    (errs, apart), heading = min(cands, key=lambda c: sum(d[(i, 1)] for i, d in enumerate(c[0][0])))
    out = []
    for i, err in enumerate(errs):
        best = min(err, key=err.get)
        if best == (i, 1) or not (err[best] < MATCH_BETTER * err[(i, 1)] and err[(i, 1)] > MATCH_BAD):
            continue
        same = sorted((c for c, d in apart[i][best].items() if d < TIE), key=err.get)
        if (i, 1) in same:
            continue  # the motion cannot tell its own from the better match: not flagged
        names = [WHEELS[j] + (", reversed" if sg < 0 else "") for j, sg in same if j != i]
        why = (" (front and rear wheels cannot be told apart with this little sideways motion)"
               if len({j for j, _ in same}) > 1 else "")
        if (i, -1) in same:
            what = "reversed" + (f" (or to be {' or '.join(names)}: front and rear wheels cannot "
                                 "be told apart with this little sideways motion)" if names else "")
            why = ""
        else:
            what = "to be " + " or ".join(names)
        j, sg = best
        out.append(f"{pr.name}: wheel {WHEELS[i]} looks {what}{why} (relative error "
                   f"{err[(i, 1)]:.2f} as {WHEELS[i]}, {err[best]:.2f} as {'-' if sg < 0 else ''}"
                   f"{WHEELS[j]})")
    return out, heading


def _blocks(n: int) -> np.ndarray:
    return (np.arange(n) * min(JK_BLOCKS, n)) // max(n, 1)


def velocity_field(preps: list[Prepared]) -> dict | None:
    """Scale and lag of the velocity field against the positions' rate, pooled over the logs.

    Returns None when no log has a velocity field that differs from the positions' rate, else
    ``{"velocity_scale": (value, std), "velocity_lag": (value, std), "per_wheel": (4,)}``.
    """
    parts = []
    for pr in preps:
        if pr.dphi is None:
            continue
        dt = float(np.median(np.diff(pr.t)))
        tm = 0.5 * (pr.t[1:] + pr.t[:-1])
        n = max(1, int(round(SMOOTH / dt)))
        kern = np.ones(n) / n
        d = np.stack([np.convolve(pr.dph[:, i], kern, mode="same") for i in range(4)], 1) / dt
        phi = np.concatenate([np.zeros((1, 4)), np.cumsum(pr.dph, axis=0)])
        g = np.gradient(phi, pr.t, axis=0)
        if np.sqrt(np.mean((g - pr.dphi) ** 2)) <= DERIVED * np.sqrt(np.mean(g**2)):
            continue  # one field is the other's derivative or integral: nothing to compare
        parts.append((pr, tm, d, dt))
    if not parts:
        return None
    lags = np.arange(-LAG_SPAN, LAG_SPAN + 1e-12, min(p[3] for p in parts) / 10)
    # per lag and block: sums of v d, d d, v v (pooled over wheels and logs)
    sums, per_wheel = [], []
    for pr, tm, d, _ in parts:
        inside = (tm > tm[0] + LAG_SPAN) & (tm < tm[-1] - LAG_SPAN)
        t0, dd = tm[inside], d[inside]
        blk = _blocks(len(t0))
        s = np.zeros((len(lags), JK_BLOCKS, 3))
        for li, lag in enumerate(lags):
            v = np.stack([np.convolve(np.interp(t0 + lag, pr.t, pr.dphi[:, i]), kern, mode="same")
                          for i in range(4)], 1)
            for q, val in enumerate((np.sum(v * dd, 1), np.sum(dd * dd, 1), np.sum(v * v, 1))):
                np.add.at(s[li, :, q], blk, val)
        sums.append(s)
        v0 = np.stack([np.convolve(np.interp(t0, pr.t, pr.dphi[:, i]), kern, mode="same")
                       for i in range(4)], 1)
        per_wheel.append((np.sum(v0 * v0, 0), np.sum(v0 * dd, 0)))
    tot = sum(sums)

    def estimate(s):  # s: (lags, 3) -> (scale, lag)
        a = s[:, 2] / np.where(s[:, 0] != 0, s[:, 0], 1e-300)  # d = v / a, noise in d
        cost = s[:, 1] - s[:, 0] ** 2 / np.maximum(s[:, 2], 1e-300)
        j = int(np.clip(np.argmin(cost), 1, len(lags) - 2))
        c0, c1, c2 = cost[j - 1], cost[j], cost[j + 1]
        den = c0 - 2 * c1 + c2
        off = 0.5 * (c0 - c2) / den if den > 0 else 0.0
        lag = lags[j] + np.clip(off, -1, 1) * (lags[1] - lags[0])
        return float(np.interp(lag, lags, a)), float(lag)

    a, lag = estimate(tot.sum(1))
    used = [b for b in range(JK_BLOCKS) if np.any(tot[:, b, 1] > 0)]
    jk = np.array([estimate(tot.sum(1) - tot[:, b]) for b in used])
    B = len(used)
    std = np.sqrt((B - 1) / B * np.sum((jk - jk.mean(0)) ** 2, 0)) if B > 2 else np.full(2, np.inf)
    vd = sum(p[0] for p in per_wheel)
    d2 = sum(p[1] for p in per_wheel)
    return {"velocity_scale": (a, float(std[0])), "velocity_lag": (lag, float(std[1])),
            "per_wheel": vd / np.maximum(d2, 1e-300), "dof": B - 1}
