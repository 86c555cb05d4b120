"""Ground truth against the wheels, before any fit: glitches, plausibility, the coarse time offset.

NumPy only, once per log (``_data.prepare`` calls these in this order):

1. `despike`: capture glitches (a marker swap, a reflection: single samples or short bursts
   far from their neighbours) are found against a running median (``SPIKE_HALF`` samples each
   side, so bursts of up to that many are caught) and dropped, so they can neither mislead the
   checks nor the first, unweighted pass of the fit;
2. `check_speeds`: the captured speed must be possible for the wheels' motion. Its 75th
   percentile over the log (robust to glitches and idle spans) against the one the nominal
   kinematics (2.16)-(2.17) of [HR2017] give says, in
   one line, what is wrong: a length unit (a robot faster than ``MAX_SPEED`` and ~1000 or ~100
   times the wheels: millimetres or centimetres, ``--gt-unit``), a body that stands still while
   the wheels turn (a robot on a stand), or a wheel unit or nominal geometry off;
3. `check_turn_rate`: the same for the turn rate (2.18), after the wheel check;
4. `coarse_lag`: the time offset between wheel data and ground truth by the
   cross-correlation of the wheel-derived and the captured speed and turn rate over the whole
   log (lags while a fifth of the shorter of the two spans still overlaps: as wide as the data
   allow), refined by the matching cost of both on a grid of half wheel periods. A best lag at
   the edge of the search, or one that leaves less than half the log overlapping, is refused
   (the clocks; after the wheel check, since a swapped wheel misleads the correlation too); one
   whose correlation is too weak to mean anything (a nearly still log) is said and not used.
   A signal the wheels hardly move (the turn rate of a log that never turns) is left out: its
   noise would correlate by chance somewhere and outvote the other's peak.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_jax import DataError

SPIKE_HALF = 7  # running median over 2 * 7 + 1 capture samples
SPIKE_REJECT = 8.0  # a sample further than 8 robust noise levels from the median: a glitch
SPIKE_FLOOR = (0.015, math.radians(6.0))  # ... and at least 15 mm / 6 deg (a marker swap, not
# the motion between samples or the noise of a real capture)
GRID = 0.1  # s: speeds are compared on this grid (capture noise would dominate finer steps)
MAX_SPEED = 10.0  # m/s: no ground robot of this kind is faster
SPEED_RATIO = 3.0  # captured / wheel speed outside [1/3, 3]: one of them is not what it says
STILL_RATIO = 0.05  # captured speed below 5% of the wheels': the body stands still
STILL_EXTENT = 0.05  # ... or below a third and all within 5% of the path the wheels give
TURN_MIN = 0.1  # rad/s: the wheels turn the robot at least this fast (75th percentile) to check
MIN_SEARCH = 0.2  # lags are searched while a fifth of the shorter span still overlaps ...
MIN_OVERLAP = 0.5  # ... and the best must keep half of it overlapping (else: the clocks)
MIN_CORR = 0.2  # a correlation peak below this says nothing about the time offset
REFINE = 0.2  # s: the matching cost is minimised within this of the correlation's peak
COARSE_LAG = 1.0  # s: the cost's samples stay this far inside the ground truth's span


def _running_median(a: np.ndarray, h: int) -> np.ndarray:
    pad = np.concatenate([np.full(h, a[0]), a, np.full(h, a[-1])])
    return np.median(np.lib.stride_tricks.sliding_window_view(pad, 2 * h + 1), axis=1)


def despike(g: np.ndarray, name: str, notes: list[str]) -> np.ndarray:
    """Ground truth (n, 4: t, x, y, unwrapped yaw) without its glitches (reported in ``notes``)."""
    if len(g) < 4 * SPIKE_HALF:
        return g
    d = g[:, 1:] - np.stack([_running_median(g[:, i], SPIKE_HALF) for i in (1, 2, 3)], 1)
    e_pos, e_yaw = np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2])
    bad = np.zeros(len(g), bool)
    for e, floor in ((e_pos, SPIKE_FLOOR[0]), (e_yaw, SPIKE_FLOOR[1])):
        sigma = 1.4826 * float(np.median(e)) / math.sqrt(2 * math.log(2))  # Rayleigh/half-normal
        bad |= e > max(SPIKE_REJECT * sigma, floor)
    if bad.any():
        notes.append(f"{int(bad.sum())} capture glitch(es) (up to {1e3 * e_pos[bad].max():.0f} mm "
                     f"or {math.degrees(e_yaw[bad].max()):.1f} deg from their neighbours' median): "
                     "dropped")
    return g[~bad]


def _wheel_rates(t, dph, dt, k, s):
    """Mid-step times, speed [m/s] and turn rate [rad/s] of nominal wheel odometry (0.1 s mean)."""
    u1 = dph.sum(1)
    u2 = -dph[:, 0] + dph[:, 1] + dph[:, 2] - dph[:, 3]
    u3 = -dph[:, 0] + dph[:, 1] - dph[:, 2] + dph[:, 3]
    n = max(1, int(round(GRID / dt)))
    kern = np.ones(n) / n
    sm = lambda a: np.convolve(a, kern, mode="same") / dt  # noqa: E731
    return 0.5 * (t[1:] + t[:-1]), np.hypot(sm(u1), sm(u2)) * k / 4, sm(u3) * k / (4 * s)


def _truth_rates(tq, g):
    """Speed and yaw rate of the ground truth at times ``tq`` (central differences over 0.1 s)."""
    h = GRID / 2
    x = [np.interp(tq + d, g[:, 0], g[:, i]) for d in (-h, h) for i in (1, 2, 3)]
    return np.hypot(x[3] - x[0], x[4] - x[1]) / (2 * h), (x[5] - x[2]) / (2 * h)


def _rms(a):
    """A typical magnitude: the 75th percentile of |a| (robust to glitches and to idle spans)."""
    return float(np.percentile(np.abs(a), 75)) if len(a) else 0.0


def _on_truth(tm, g):
    return (tm > g[0, 0] + GRID) & (tm < g[-1, 0] - GRID)


def check_speeds(name: str, t, dph, dt: float, g, k: float, s: float) -> None:
    """Refuse, in one line, ground truth whose speed is impossible for the wheels' motion."""
    tm, v_w, _ = _wheel_rates(t, dph, dt, k, s)
    ok = _on_truth(tm, g)
    if ok.sum() < 20:
        return
    v_c, _ = _truth_rates(tm[ok], g)
    cw, cc = _rms(v_w[ok]), _rms(v_c)
    if cw < 1e-3:
        return
    ratio = cc / cw
    what = (f"{name}: the ground truth moves at {cc:.3g} m/s (75th percentile) where the wheels (nominal k "
            f"{k:g} m) give {cw:.3g} m/s")
    if cc > MAX_SPEED:
        for unit, f in (("mm", 1000.0), ("cm", 100.0)):
            if abs(math.log10(ratio / f)) < 0.3:
                raise DataError(f"{what}: its positions look to be in {unit} (read with "
                                f"--gt-unit {unit}, pose_unit='{unit}')")
    extent = float(max(np.ptp(g[:, 1]), np.ptp(g[:, 2])))
    travel = cw * float(tm[ok][-1] - tm[ok][0])
    if ratio < STILL_RATIO or (ratio < 1 / SPEED_RATIO and extent < STILL_EXTENT * travel):
        raise DataError(f"{what}: the tracked body stands still (within {1e3 * extent:.0f} mm) "
                        f"while the wheels would take the robot {travel:.3g} m (a robot on a stand, "
                        "or the wrong capture body?): nothing to calibrate")
    if not 1 / SPEED_RATIO < ratio < SPEED_RATIO:
        raise DataError(f"{what} ({ratio:.3g}x): check the ground truth's length unit "
                        "(--gt-unit), the wheel unit (--position-unit, --counts-per-rev, "
                        "--gear-ratio) and the nominal geometry (--nominal)")


def check_turn_rate(name: str, t, dph, dt: float, g, k: float, s: float, lag: float) -> None:
    """Refuse, in one line, ground truth that does not turn as the wheels turn the robot."""
    tm, _, w_w = _wheel_rates(t, dph, dt, k, s)
    tq = tm + lag
    ok = _on_truth(tq, g)
    if ok.sum() < 20 or _rms(w_w[ok]) < TURN_MIN:
        return
    _, w_c = _truth_rates(tq[ok], g)
    ratio = _rms(w_c) / _rms(w_w[ok])
    if not 1 / SPEED_RATIO < ratio < SPEED_RATIO:
        raise DataError(f"{name}: the ground truth turns at {_rms(w_c):.3g} rad/s (75th "
                        f"percentile) where the "
                        f"wheels (nominal s {s:g} m) turn the robot at {_rms(w_w[ok]):.3g} rad/s: "
                        "its orientation is not the robot's heading (check --quat-order, "
                        "--gt-up, the tracked body) or the nominal s is off (--nominal)")


def _xcorr(a: np.ndarray, b: np.ndarray, ma: np.ndarray, mb: np.ndarray, max_lag: int):
    """c[l] = mean over the overlap of a[i] b[i + l], l in [-max_lag, max_lag], and the overlap."""
    n = len(a)
    m = 1 << (2 * n - 1).bit_length()
    fa, fb = np.fft.rfft(a * ma, m), np.fft.rfft(b * mb, m)
    num = np.fft.irfft(np.conj(fa) * fb, m)
    cnt = np.fft.irfft(np.conj(np.fft.rfft(ma, m)) * np.fft.rfft(mb, m), m)
    lags = np.arange(-max_lag, max_lag + 1)
    num, cnt = num[lags % m], np.round(cnt[lags % m])
    return lags, num / np.maximum(cnt, 1.0), cnt


def coarse_lag(name: str, t, dph, dt: float, g, k: float, s: float,
               notes: list[str]) -> tuple[float, str]:
    """The coarse time offset [s] (capture stamp minus wheel time; see the module docstring)
    and, where it cannot be trusted, the one-line refusal to give (after the wheel check: a
    swapped wheel misleads the correlation too), else "".
    """
    tm, v_w, w_w = _wheel_rates(t, dph, dt, k, s)
    t0, t1 = min(tm[0], g[0, 0]), max(tm[-1], g[-1, 0])
    grid = np.arange(t0, t1, dt)
    on_w = (grid >= tm[0]) & (grid <= tm[-1])
    on_g = (grid > g[0, 0] + GRID) & (grid < g[-1, 0] - GRID)
    span = min(on_w.sum(), on_g.sum())
    if span < 20:
        return 0.0, ""
    v_c, w_c = _truth_rates(grid, g)
    sig_w = [np.interp(grid, tm, v_w), np.interp(grid, tm, w_w)]
    sig_c = [v_c, w_c]
    # a signal the wheels hardly move (the turn rate of a log that never turns, the speed of one
    # that turns on the spot) is noise: its chance correlation at some lag would outvote the
    # other's real peak, so only signals above check_speeds' and check_turn_rate's floors count
    moves = [_rms(sig_w[0][on_w]) >= 1e-3, _rms(sig_w[1][on_w]) >= TURN_MIN]
    corr, cnt = 0.0, None
    max_lag = int((1 - MIN_SEARCH) * span)
    used = 0
    for a, b, m in zip(sig_w, sig_c, moves, strict=True):
        if not m:
            continue
        a = np.where(on_w, a - a[on_w].mean(), 0.0)
        b = np.where(on_g, b - b[on_g].mean(), 0.0)
        sa, sb = np.std(a[on_w]), np.std(b[on_g])
        if sa < 1e-6 or sb < 1e-6:
            continue
        lags, c, cnt = _xcorr(a / sa, b / sb, on_w.astype(float), on_g.astype(float), max_lag)
        corr = corr + c
        used += 1
    if not used:
        notes.append("the wheels and the ground truth hardly move: no time offset between them "
                     "could be found (started from 0)")
        return 0.0, ""
    corr = corr / used
    j = int(np.argmax(corr))
    if corr[j] < MIN_CORR:
        notes.append(f"no clear time offset between the wheels and the ground truth (best "
                     f"correlation {corr[j]:.2f}, a nearly still log?): started from 0")
        return 0.0, ""
    edge = max_lag * dt
    clock = "the clocks differ by more (check --clock and the capture system's clock)"
    if abs(lags[j]) >= max_lag - 1:
        return 0.0, (f"{name}: the best time offset between the wheels and the ground truth, "
                        f"{lags[j] * dt:+.2f} s, is at the edge of what the log allows to search "
                     f"(+-{edge:.1f} s, where they still overlap by {MIN_SEARCH:.0%} of its "
                     f"length): {clock}")
    if cnt[j] < MIN_OVERLAP * span:
        return 0.0, (f"{name}: at the best time offset between the wheels and the ground "
                     f"truth, {lags[j] * dt:+.2f} s, they overlap for only {cnt[j] * dt:.1f} s "
                     f"of {span * dt:.1f} s: {clock}")
    return _refine(t, dph, dt, g, k, s, lags[j] * dt), ""


def _refine(t, dph, dt, g, k, s, c: float) -> float:
    """Minimise the speed and turn-rate mismatch over lags within ``REFINE`` of ``c`` on the grid
    of half wheel periods from ``-COARSE_LAG``."""
    tm, speed_w, w_w = _wheel_rates(t, dph, dt, k, s)
    step = dt / 2
    n0, r = round((c + COARSE_LAG) / step), round(REFINE / step)
    lags = -COARSE_LAG + np.arange(n0 - r, n0 + r + 1) * step
    c = -COARSE_LAG + n0 * step
    m = max(COARSE_LAG, abs(c) + REFINE)
    inside = (tm + c > g[0, 0] + m + 0.1) & (tm + c < g[-1, 0] - m - 0.1) \
        if abs(c) > COARSE_LAG - REFINE else (tm > g[0, 0] + m + 0.1) & (tm < g[-1, 0] - m - 0.1)
    if inside.sum() < 10:
        return float(c)
    sw, ww, tq = speed_w[inside], w_w[inside], tm[inside]
    scale_v, scale_w = np.std(sw) + 1e-9, np.std(ww) + 1e-9
    cost = []
    for lag in lags:
        sp, yr = _truth_rates(tq + lag, g)
        cost.append(np.mean(((sp - sw) / scale_v) ** 2) + np.mean(((yr - ww) / scale_w) ** 2))
    return float(lags[int(np.argmin(cost))])
