"""Calibration data: a log's wheel angles and ground-truth poses, checked and cut into windows.

NumPy only (runs once per calibration, before anything is traced). Per log:

1. ground truth (``Log.pose``): refused with the reader's findings (``Poses.findings``: an up
   axis or quaternion order that does not fit the motion), non-finite poses dropped, held
   samples (the same pose again with a new stamp) dropped, stamps sorted, capture glitches
   dropped (``_truth.despike``); spans with no sample for longer than ``max_gap`` carry no
   residual;
2. wheel angles: increments of ``Log.phi`` (so quantisation does not accumulate); a jump no
   wheel could make in one sample (a counter that rolled over) is replaced by its neighbours'
   mean and reported;
3. refusals, each one line: no ground truth, a robot that never moves, a wheel that never moves
   while the others do, a captured speed impossible for the wheels' (``_truth.check_speeds``);
4. a coarse time offset between wheel data and ground truth (``_truth.coarse_lag``: the
   cross-correlation over the whole log of the yaw rate and speed the nominal kinematics give
   with the capture system's), so the fine estimate starts in the right place whatever the
   clocks;
5. windows of ``window`` seconds, each with its own capture samples (those inside the window
   on the wheel clock, by the coarse offset, are its observations).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mecanum_jax import DataError

from . import _truth

WHEELS = ("FL", "FR", "RL", "RR")
MAX_WHEEL_RATE = 300.0  # rad/s: no wheel turns faster (a larger one-sample step is a rollover)
STILL_PATH = 0.01  # m: ground truth moving less than this ...
STILL_TURN = np.radians(2.0)  # ... and turning less than this: the robot never moved
STUCK_FRACTION = 0.02  # a wheel turning < 2% of the others' median travel never moved
MARGIN = 0.3  # s: capture samples kept beyond each window's ends (room for the time offset)
MIN_VALID = 0.5  # a window needs ground truth at half its instants
EDGE = 0.05  # s: capture samples this close to a window's ends are left out (room for the
# fine time offset to move them without leaving the window)


@dataclasses.dataclass
class Prepared:
    """One log, ready for the fit.

    Attributes:
        name: the log's source. t: (T,) wheel times. dph: (T - 1, 4) angle increments [rad].
        dphi: (T, 4) the velocity field [rad/s] or None. tg, gx, gy, gyaw: ground truth.
        valid: (T,) ground truth available at each wheel instant. lag0: coarse time offset [s].
        notes: one-line remarks (held samples dropped, rollovers repaired, ...).
        n_held, n_nan: samples dropped.
        lag_problem: why the coarse time offset cannot be trusted (one line), or "".
    """

    name: str
    t: np.ndarray
    dph: np.ndarray
    dphi: np.ndarray | None
    tg: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gyaw: np.ndarray
    valid: np.ndarray
    lag0: float
    notes: list[str]
    n_held: int
    n_nan: int
    lag_problem: str = ""


def _poses(log):
    pose = getattr(log, "pose", None)
    if pose is None:
        raise DataError(f"{log.source or 'log'}: no ground-truth poses (Log.pose is None): "
                        "name the pose topic when reading (pose_topic=..., CLI --pose-topic)")
    a = [np.asarray(getattr(pose, f), float).ravel() for f in ("t", "x", "y", "yaw")]
    if len({len(v) for v in a}) != 1:
        raise DataError(f"{log.source}: ground-truth arrays t, x, y, yaw differ in length")
    return np.stack(a, axis=1), int(getattr(pose, "n_held", 0) or 0)


def clean_poses(log) -> tuple[np.ndarray, int, int]:
    """Finite, unheld, time-sorted ground truth (n, 4: t, x, y, yaw) with counts dropped."""
    g, n_held = _poses(log)
    ok = np.all(np.isfinite(g), axis=1)
    n_nan = int(np.sum(~ok))
    g = g[ok]
    g = g[np.argsort(g[:, 0], kind="stable")]
    held = np.zeros(len(g), bool)
    held[1:] = np.all(g[1:, 1:] == g[:-1, 1:], axis=1) | (np.diff(g[:, 0]) <= 0)
    n_held += int(np.sum(held))
    g = g[~held]
    if len(g) < 10:
        raise DataError(f"{log.source}: only {len(g)} usable ground-truth poses "
                        f"({n_nan} not finite, {n_held} held): nothing to calibrate against")
    g[:, 3] = np.unwrap(g[:, 3])
    return g, n_held, n_nan


def _repair_rollovers(dph: np.ndarray, dt: float, name: str, notes: list[str]) -> np.ndarray:
    dph = dph.copy()
    for i in range(4):
        bad = np.abs(dph[:, i]) > MAX_WHEEL_RATE * dt
        if np.any(bad):
            sizes = np.unique(np.round(dph[bad, i], 1))
            good = np.flatnonzero(~bad)
            if len(good) == 0:
                raise DataError(f"{name}: wheel {WHEELS[i]} jumps at every sample: its positions "
                                "are not angles (wrong position unit?)")
            dph[bad, i] = np.interp(np.flatnonzero(bad), good, dph[good, i])
            notes.append(f"wheel {WHEELS[i]}: {int(bad.sum())} jump(s) of "
                         f"{', '.join(f'{s:g}' for s in sizes[:3])} rad in one sample (a counter "
                         "that rolled over): replaced by the neighbouring rate")
    return dph


def _check_motion(name, dph, g):
    path = float(np.sum(np.hypot(np.diff(g[:, 1]), np.diff(g[:, 2]))))
    turn = float(np.ptp(g[:, 3]))
    travel = np.sum(np.abs(dph), axis=0)
    if (path < STILL_PATH and turn < STILL_TURN) or not np.any(travel > 0):
        raise DataError(f"{name}: the robot never moves (ground truth travels {path * 1e3:.1f} mm "
                        f"and turns {np.degrees(turn):.2f} deg; wheels turn at most "
                        f"{travel.max():.3g} rad): nothing to calibrate")
    med = float(np.median(travel))
    stuck = [WHEELS[i] for i in range(4) if travel[i] < STUCK_FRACTION * med]
    if stuck:
        raise DataError(f"{name}: wheel {', '.join(stuck)} never moves while the others turn "
                        f"{med:.3g} rad (a disconnected encoder or the wrong joint?): "
                        "calibration needs all four wheels")


def _valid(t, tg, lag0: float, max_gap: float) -> np.ndarray:
    """Wheel instants with ground truth (by the time offset ``lag0``) and no gap near them."""
    gaps = np.flatnonzero(np.diff(tg) > max_gap)
    tq = t + lag0
    valid = (tq >= tg[0]) & (tq <= tg[-1])
    for j in gaps:
        valid &= ~((tq > tg[j]) & (tq < tg[j + 1]))
    return valid


def shift_lag(pr: Prepared, shift: float, max_gap: float) -> None:
    """Move a log's coarse time offset by ``shift`` [s] (the fine fit found it elsewhere), so
    the windows' capture samples are cut around the new one."""
    pr.lag0 += shift
    pr.valid = _valid(pr.t, pr.tg, pr.lag0, max_gap)


def prepare(log, nominal, max_gap: float) -> Prepared:
    """Check one log and put its data in the form the fit needs (see the module docstring)."""
    name = log.source or "log"
    t = np.asarray(log.t, float)
    phi = np.asarray(log.phi, float)
    if phi.ndim != 2 or phi.shape[1] != 4 or len(t) != len(phi) or len(t) < 10:
        raise DataError(f"{name}: wheel angles must be (T, 4) with T >= 10 matching t, got {phi.shape}")
    notes: list[str] = []
    finite = np.all(np.isfinite(phi), axis=1)
    if not np.all(finite):
        raise DataError(f"{name}: {int(np.sum(~finite))} wheel-angle samples are not finite")
    findings = tuple(getattr(log.pose, "findings", None) or ())
    if findings:
        raise DataError("; ".join(findings))
    g, n_held, n_nan = clean_poses(log)
    g = _truth.despike(g, name, notes)
    if n_nan:
        notes.append(f"{n_nan} ground-truth poses not finite: dropped")
    if n_held:
        notes.append(f"{n_held} held ground-truth samples (repeated pose, new stamp): dropped")
    dph = _repair_rollovers(np.diff(phi, axis=0), float(log.dt), name, notes)
    _check_motion(name, dph, g)
    _truth.check_speeds(name, t, dph, float(log.dt), g, nominal[0], nominal[1])
    lag0, lag_problem = _truth.coarse_lag(name, t, dph, float(log.dt), g, nominal[0], nominal[1],
                                          notes)
    gaps = np.flatnonzero(np.diff(g[:, 0]) > max_gap)
    valid = _valid(t, g[:, 0], lag0, max_gap)
    if len(gaps):
        longest = float(np.max(np.diff(g[:, 0])))
        notes.append(f"ground truth has {len(gaps)} gap(s) longer than {max_gap:g} s (longest "
                     f"{longest:.2f} s): no residuals there")
    dphi = None if log.dphi is None else np.asarray(log.dphi, float)
    return Prepared(name, t, dph, dphi, g[:, 0], g[:, 1], g[:, 2], g[:, 3], valid, lag0, notes,
                    n_held, n_nan, lag_problem)


def _bucket(n: int, step: int) -> int:
    return max(step, -(-n // step) * step)


def windows(preps: list[Prepared], window: float, padded=None):
    """Cut the logs into windows of ``window`` s: arrays (W, ...) padded to ``padded(n, L, G)``
    windows (n windows of L samples and G capture samples; default n: the fit pads them to a
    whole number of chunks, ``_solve.choose_chunk``) and the log of each window."""
    items = []
    for li, pr in enumerate(preps):
        dt = float(np.median(np.diff(pr.t)))
        L = max(4, int(round(window / dt)))
        for a in range(0, len(pr.t) - 1 - L // 2, L):
            b = min(a + L, len(pr.t) - 1)
            if pr.valid[a:b + 1].mean() < MIN_VALID or not pr.valid[a]:
                continue
            items.append((li, a, b))
    if not items:
        raise DataError("no window of the logs has ground truth at enough instants "
                        f"(windows of {window:g} s need it at {MIN_VALID:.0%} of their instants)")
    L = max(b - a for _, a, b in items)
    gsel = []
    for li, a, b in items:
        pr = preps[li]
        lo, hi = pr.t[a] + pr.lag0 - MARGIN, pr.t[b] + pr.lag0 + MARGIN
        gsel.append(np.flatnonzero((pr.tg >= lo) & (pr.tg <= hi)))
    # capture samples per window: at least what the capture rate gives for a window and its
    # margins (so logs of one robot at one rate share G whatever their held or dropped samples)
    span = max(L * float(np.median(np.diff(pr.t))) for pr in preps) + 2 * MARGIN
    nominal = max(span / float(np.median(np.diff(pr.tg))) for pr in preps)
    G = _bucket(max(max(len(s) for s in gsel) + 2, math.ceil(1.02 * nominal) + 4), 64)
    W = len(items) if padded is None else padded(len(items), L, G)
    dph = np.zeros((W, L, 4))
    t = np.zeros((W, L + 1))
    t[:] = np.arange(L + 1)  # padding windows: increasing times
    weight = np.zeros((W, G))
    gt = np.zeros((W, 4, G))
    gt[:, 0] = np.arange(G)[None] * 1e3 + 1e6  # padding windows: far, increasing times
    for w, ((li, a, b), sel) in enumerate(zip(items, gsel, strict=True)):
        pr = preps[li]
        n = b - a
        dph[w, :n] = pr.dph[a:b]
        t[w, : n + 1] = pr.t[a:b + 1]
        t[w, n + 1:] = pr.t[b]
        m = len(sel)
        gt[w, :, :m] = np.stack([pr.tg[sel], pr.gx[sel], pr.gy[sel], pr.gyaw[sel]])
        tw = pr.tg[sel] - pr.lag0  # on the wheel clock
        weight[w, :m] = (tw >= pr.t[a] + EDGE) & (tw <= pr.t[b] - EDGE)
        gt[w, 0, m:] = pr.tg[sel[-1]] + 1e3 * (1 + np.arange(G - m))
        gt[w, 1:, m:] = gt[w, 1:, m - 1:m]
    pad = np.zeros(W)
    pad[len(items):] = 1.0
    return dph, t, weight, gt, pad, items
