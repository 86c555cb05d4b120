"""``calibrate(logs, ...)``: the kinematic calibration of a real robot from ground-truth poses.

Pipeline: check and window the logs (``_data``), check the wheels against the ground
truth (``_checks``), then three Levenberg-Marquardt passes (``_solve``):

1. least squares with a guessed noise level; the profiled information then says which
   directions of ``z`` the data determine, and those it leaves wider than ``LOCK_STD`` (in
   scaled coordinates: the identification threshold) are held at their nominal values from
   then on;
2. and 3. the noise level of position and heading re-estimated from the residuals (median
   absolute deviation) and Huber weights (``HUBER`` noise levels; zero beyond ``REJECT``), so a
   capture outlier or a slipping instant cannot pull the fit; after them the held directions
   are decided again on the robust weights (outliers inflate the first pass's noise level and
   can hide what the log determines) and, where that changes them, passes 2 and 3 run again.

The fit starts from the coarse time offset (``_truth.coarse_lag``) and, for a capture body
turned more than ``HEADING_START`` on the robot, from its heading offset by the direction of
travel (``_checks.heading_estimate``, kept where it lets the wheels match better); the weak
prior is centred on that start. Where the fine time offset ends more than ``EDGE / 2`` from the
coarse one the windows' capture samples are cut again around it (``REWINDOW`` times); one still
at that bound is reported, never identified.

Identifiability, one rule for every parameter: identified when its standard deviation in
scaled coordinates (the parameter over the uncertainty its owner starts with,
``_model.SCALE``) is below ``IDENTIFIED_STD``, i.e. the log narrows what was known by
a factor 5, and it is not held, not at a bound, and not one the log's motion cannot see
(``reasons``: too little rotation for s and the lever arm, too little sideways motion for the
lateral scale). The reasons offered for what is not identified come from the log's motion.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from mecanum_jax import DataError, OptionError

from .. import _lm
from .._inputs import as_logs
from . import _checks, _data, _solve, _truth
from ._model import LOG_PARAMS, SCALE, Window, names

IDENTIFIED_STD = 0.2  # std below 1/5 of the starting uncertainty (SCALE): identified
LOCK_STD = IDENTIFIED_STD  # directions not identified are held at nominal (a value the log
# does not determine would otherwise drift with the noise and the model error)
HUBER = 2.0  # Huber threshold, in noise levels
REJECT = 8.0  # residuals beyond this many noise levels get no weight (capture outliers)
SIGMA0 = (1e-3, math.radians(0.2))  # first-pass noise guess: position [m], heading [rad]
MIN_TURN = math.radians(30.0)  # a heading range below this: s and the lever arm are weak
MIN_SIDEWAYS = 0.1  # sideways RMS speed below 10% of the forward: the lateral scale is weak
HEADING_START = math.radians(10.0)  # a capture body turned further: the fit starts there
REWINDOW = 2  # times the windows are cut again around a fine time offset far from the coarse


def nominal_of(logs, nominal) -> tuple[float, float]:
    """(k_nom, s_nom) from ``nominal`` ({'k','s'} or {'R','r','sx','sy'}) or the first log's
    geometry."""
    g = nominal if nominal is not None else getattr(logs[0], "geometry", None)
    if not g:
        raise OptionError("nominal", None, "the log has no geometry metadata: give the nominal "
                          "rolling radius and half-sum, nominal={'k': 0.07, 's': 0.369} "
                          "(CLI --nominal k=..,s=.. or --geometry R=..,r=..,sx=..,sy=..)")
    if "k" in g and "s" in g:
        k, s = float(g["k"]), float(g["s"])
    elif all(n in g for n in ("R", "r", "sx", "sy")):
        k, s = float(g["R"]) + float(g["r"]), float(g["sx"]) + float(g["sy"])
    else:
        raise OptionError("nominal", g, "needs k and s, or R, r, sx and sy")
    for name, v in (("nominal k", k), ("nominal s", s)):
        if not (math.isfinite(v) and v > 0):
            raise OptionError(name, v, "must be finite and > 0")
    return k, s


def _robust_sigma(r3: np.ndarray, valid: np.ndarray) -> np.ndarray:
    mad = lambda a: 1.4826 * np.median(np.abs(a)) if a.size else 1.0  # noqa: E731
    pos = np.concatenate([r3[..., 0][valid], r3[..., 1][valid]])
    return np.array([mad(pos), mad(r3[..., 2][valid])])


def _huber(r3: np.ndarray, valid: np.ndarray) -> np.ndarray:
    e_pos = np.hypot(r3[..., 0], r3[..., 1]) / math.sqrt(2.0)
    e_yaw = np.abs(r3[..., 2])
    w = np.ones_like(r3)
    for ch, e in ((slice(0, 2), e_pos), (slice(2, 3), e_yaw)):
        h = np.where(e > HUBER, HUBER / np.maximum(e, 1e-300), 1.0)
        h = np.where(e > REJECT, 0.0, h)
        w[..., ch] = h[..., None]
    return w * valid[..., None]


def excitation(preps, heading: float = 0.0) -> dict[str, float]:
    """What the logs' motion offers: largest heading range [rad], path [m], RMS body speeds [m/s]
    (in the robot's frame: the capture body's turned by ``-heading`` [rad])."""
    turn = path = 0.0
    vx2 = vy2 = n = 0.0
    for pr in preps:  # on a 0.1 s grid (capture noise would dominate sample-to-sample steps)
        grid = np.arange(pr.tg[0], pr.tg[-1], 0.1)
        if len(grid) < 3:
            continue
        gx, gy, gyaw = (np.interp(grid, pr.tg, a) for a in (pr.gx, pr.gy, pr.gyaw))
        turn = max(turn, float(np.ptp(gyaw)))
        dx, dy = np.diff(gx), np.diff(gy)
        path += float(np.sum(np.hypot(dx, dy)))
        ym = 0.5 * (gyaw[1:] + gyaw[:-1]) - heading
        bx = (np.cos(ym) * dx + np.sin(ym) * dy) / 0.1
        by = (-np.sin(ym) * dx + np.cos(ym) * dy) / 0.1
        # no capture sample within a step: a gap, not motion
        ok = np.diff(np.searchsorted(pr.tg, grid)) > 0
        vx2 += float(np.sum(bx[ok] ** 2))
        vy2 += float(np.sum(by[ok] ** 2))
        n += float(np.sum(ok))
    n = max(n, 1e-9)
    return {"turn": turn, "path": path, "vx_rms": math.sqrt(vx2 / n), "vy_rms": math.sqrt(vy2 / n)}


def reasons(exc: dict[str, float]) -> dict[str, str]:
    """Why the motion cannot determine a parameter (by name)."""
    out = {}
    if exc["turn"] < MIN_TURN:
        why = (f"the heading spans only {math.degrees(exc['turn']):.0f} deg "
               f"(s and the lever arm are seen through rotation)")
        out.update(s=why, lever_x=why, lever_y=why, wheel_e2=why, wheel_e3=why, wheel_e4=why)
    big = max(exc["vx_rms"], exc["vy_rms"])
    if exc["vy_rms"] < MIN_SIDEWAYS * exc["vx_rms"]:
        out["lateral"] = (f"little sideways motion (RMS {exc['vy_rms']:.3f} m/s against "
                          f"{exc['vx_rms']:.3f} m/s forward)")
    if big < 1e-3:
        why = "the log hardly translates"
        out.update(k=why, heading_offset=why, lateral=why)
    return out


def calibrate(
    logs,
    *,
    nominal: dict | None = None,
    window: float = 2.0,
    per_wheel: bool = False,
    max_gap: float = 0.1,
    check_wheels: bool = True,
    counts_per_rev: float | None = None,
    gear_ratio: float | None = None,
    max_iter: int = 50,
):
    """Calibrate the kinematics of a robot from logs with ground-truth poses.

    Args:
        logs: a [`Log`][mecanum_jax.logs.Log] or a list of them (pooled into one calibration),
            each with ``pose`` (ground truth) and wheel angles ``phi`` in wheel radians as read;
            or paths to logs (str or os.PathLike), read with ``read_log``'s default options but
            no effort and ground truth required (as ``mecanum-jax calibrate`` reads them).
        nominal: the nominal rolling radius and half-sum, ``{'k', 's'}`` or ``{'R', 'r', 'sx',
            'sy'}`` [m]; default the first log's geometry metadata.
        window: length of the fit windows [s] (each starts from a free pose).
        per_wheel: fit a rolling radius per wheel (three relative scales besides ``k``).
        max_gap: ground truth with no sample for longer than this [s] has no residuals there.
        check_wheels: refuse logs whose wheels look swapped or reversed against the truth
            (False: calibrate anyway, for a check that misjudges; the flags are warnings).
        counts_per_rev: the nominal encoder counts per revolution N the positions were read
            with, if ticks: the result then says which combinations each field determines.
        gear_ratio: the nominal motor:wheel gear ratio T they were read with.
        max_iter: Levenberg-Marquardt iterations per pass.

    Returns:
        A [`CalibrationResult`][identification.CalibrationResult].

    Raises:
        TypeError: ``logs`` is neither logs nor paths.
        LogError: a path that cannot be read.
        OptionError: a bad argument.
        DataError: a log that cannot be calibrated, in one line
            naming the fault and what fixes it: no ground truth, ground truth that makes no
            sense (``Poses.findings``: up axis, quaternion order; a length unit or a body on a
            stand by its speed; an orientation that does not turn with the wheels), no motion,
            clocks further apart than the log allows to search, a wheel that never moves or
            wheels that look swapped or reversed (every one named).

    Examples:
        A simulated run with motion capture, and its kinematics back:

        >>> import identification as idf
        >>> log = idf.calibration_log(seed=0, duration=30.0)  # ground truth in log.pose
        >>> result = idf.calibrate(log, nominal={"k": 0.07, "s": 0.369})
        >>> sorted(result.params)[:3]
        ['heading_offset', 'k', 'lateral']
    """
    from ._result import build_result

    logs = as_logs(logs, effort="absent", require_pose=True)  # paths read as the CLI reads them
    if not logs:
        raise OptionError("logs", logs, "give at least one log")
    for name, v in (("window", window), ("max_gap", max_gap)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise OptionError(name, v, "must be finite and > 0")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise OptionError("max_iter", max_iter, "must be an integer >= 1")
    k_nom, s_nom = nominal_of(logs, nominal)
    preps = [_data.prepare(lg, (k_nom, s_nom), max_gap) for lg in logs]
    flags, headings = [], []
    for pr in preps:  # the heading estimate where it is far from 0 and matches the wheels better
        h = _checks.heading_estimate(pr, k_nom, pr.lag0)
        f, h = _checks.wheel_check(pr, k_nom, s_nom, (0.0,) if h is None or abs(h) < HEADING_START
                                   else (0.0, h))
        flags += f
        headings.append(h)
    heading0 = float(np.median(headings))
    if flags and check_wheels:
        raise DataError("; ".join(flags) + ": fix the joint order or signs when reading "
                        "(--joints, --position-sign and --velocity-sign; joints=..., "
                        "position_sign=...)")
    for pr in preps:
        if pr.lag_problem:
            raise DataError(pr.lag_problem)
        _truth.check_turn_rate(pr.name, pr.t, pr.dph, float(np.median(np.diff(pr.t))),
                               np.stack([pr.tg, pr.gx, pr.gy, pr.gyaw], 1), k_nom, s_nom, pr.lag0)
    notes = []
    if heading0:
        notes.append(f"the capture body's heading is {math.degrees(heading0):.0f} deg from the "
                     "robot's (by the direction of travel): the fit starts from there")
    pnames = names(per_wheel)
    P = len(pnames)
    nom = jnp.asarray([k_nom, s_nom])
    i_off = pnames.index("time_offset")
    for attempt in range(REWINDOW + 1):
        fit = _passes(preps, window, pnames, nom, heading0, max_iter, per_wheel)
        lag0 = float(np.median([preps[li].lag0 for li, _, _ in fit["items"]]))
        shift = float(fit["z"][i_off]) * SCALE["time_offset"] - lag0
        if abs(shift) < _data.EDGE / 2 or attempt == REWINDOW:
            break
        for pr in preps:  # the fine offset left the samples cut for the coarse one: cut again
            _data.shift_lag(pr, shift, max_gap)
    bounded = {}
    if abs(shift) >= _data.EDGE / 2:
        bounded["time_offset"] = (f"the fit stops {1e3 * shift:+.0f} ms from where the capture "
                                  "samples were cut (the edge of what it can reach)")
    z, X, win, sigma, prior, locked, items, pad = (fit[n] for n in (
        "z", "X", "win", "sigma", "prior", "locked", "items", "pad"))
    r, J, J_all = _linearized(z, X, win, nom, sigma, per_wheel)
    Jt = _solve.profiled(J, P)
    blocks = _solve.block_of(items, len(pad))
    cov, cov_naive, info, s2, B = _solve.jackknife(r, Jt, blocks, np.asarray(prior.prior_prec))
    weak = np.eye(P) / _lm.PRIOR_LOG_STD**2
    std_free = np.sqrt(np.maximum(np.diag(np.linalg.pinv(info + weak, hermitian=True)), 0))
    wheel_std = None
    if not per_wheel:  # would the log support a radius per wheel? (all parameters free)
        Ja = _solve.profiled(J_all, len(names(True)))
        info_all = np.einsum("wnp,wnq->pq", Ja[pad == 0], Ja[pad == 0]) / s2
        cov_all = np.linalg.pinv(info_all + np.eye(len(info_all)) / _lm.PRIOR_LOG_STD**2,
                                 hermitian=True)
        wheel_std = np.sqrt(np.maximum(np.diag(cov_all)[P:], 0))
    vel = _checks.velocity_field(preps)
    exc = excitation(preps, heading0)  # robot frame by the coarse heading offset
    return build_result(
        logs=logs, preps=preps, names=pnames, z=np.asarray(z), cov=cov, cov_naive=cov_naive,
        std_free=std_free, locked=locked, n_blocks=B, s2=s2, sigma=np.asarray(sigma),
        nominal=(k_nom, s_nom), velocity=vel, excitation=exc, reasons=reasons(exc),
        wheel_flags=flags, iterations=int(fit["iters"]), window=window, n_windows=len(items),
        encoder=(counts_per_rev, gear_ratio), identified_std=IDENTIFIED_STD,
        log_params=LOG_PARAMS, max_gap=max_gap, wheel_std=wheel_std, bounded=bounded,
        fit_notes=notes, z_start=fit["z0"],
    )


def _lock(z, X, win, nom, sigma, per_wheel, pad, P, s2):
    """Which directions of z the data leave wider than ``LOCK_STD`` at (z, X): the prior
    precision that holds them, and the parameters they involve."""
    _, J, _ = _linearized(z, X, win, nom, sigma, per_wheel)
    Jt = _solve.profiled(J, P)
    info = np.einsum("wnp,wnq->pq", Jt[pad == 0], Jt[pad == 0])
    prec, weak_dir, V = _solve.lock(info / s2, LOCK_STD, 1e-3)
    locked = np.any(np.abs(V[:, weak_dir]) > 0.3, axis=1) if weak_dir.any() else np.zeros(P, bool)
    return prec, locked, int(weak_dir.sum())


def _passes(preps, window, pnames, nom, heading0, max_iter, per_wheel):
    """Window the logs and run the passes of the module docstring. Returns a dict of the
    solution (z, X), the weighted windows, noise levels, prior, locked parameters, windows."""
    P = len(pnames)
    try:
        dph, t, valid, gt, pad, items = _data.windows(preps, window, lambda n, L, G: _padded(n, L, G, P))
    except DataError as e:  # name the logs (the windows' message is about all of them)
        raise DataError(f"{', '.join(pr.name for pr in preps)}: {e}") from None
    z0 = np.zeros(P)
    lag0 = np.array([preps[li].lag0 for li, _, _ in items])
    z0[pnames.index("time_offset")] = float(np.median(lag0)) / SCALE["time_offset"]
    z0[pnames.index("heading_offset")] = heading0 / SCALE["heading_offset"]
    size = _solve.choose_chunk(len(items), dph.shape[1], gt.shape[2], P)
    win = Window(dph, t, np.repeat(valid[..., None], 3, -1), gt)  # valid: (W, G) capture samples
    # inside each window
    weak = np.eye(P) / _lm.PRIOR_LOG_STD**2
    prior = _solve.Prior(jnp.asarray(weak), pad, jnp.asarray(z0))  # pad: NumPy (its shape varies)
    sigma = jnp.asarray(SIGMA0)
    z = jnp.asarray(z0)
    chunks = _solve.chunked(win, pad, size)
    X = _solve.start_states(z, chunks, nom)
    mask = valid > 0
    plain, ones = chunks, jnp.ones(2)  # unweighted residuals [m, rad], for noise level and weights
    decided = None
    passes = [0, 1, 2]
    while passes:
        it = passes.pop(0)
        z, X, _, _ = _solve.solve(z, X, chunks, nom, sigma, prior, max_iter=max_iter)
        r3 = np.asarray(_solve.residuals(z, X, plain, nom, ones)).reshape(len(pad), -1, 3)
        if it == 0:
            r = r3 / np.asarray(sigma)[[0, 0, 1]]
            s2 = float(np.sum(r**2) / max(np.count_nonzero(r) - P, 1))
            prec, locked, n_weak = _lock(z, X, chunks, nom, sigma, per_wheel, pad, P, s2)
            prior = prior._replace(prior_prec=jnp.asarray(prec))
            decided = (tuple(locked), n_weak)
        sig = _robust_sigma(r3, mask)
        sigma = jnp.asarray(np.maximum(sig, [1e-6, 1e-6]))
        win = win._replace(weight=_huber(r3 / np.asarray(sigma)[[0, 0, 1]], mask))
        chunks = _solve.chunked(win, pad, size)
        if it == 2 and decided is not None:
            # identifiability decided again on the robust weights: a few capture outliers can
            # hide in the first, unweighted pass what the log determines
            r = np.asarray(_solve.residuals(z, X, chunks, nom, sigma))
            s2 = float(np.sum(r**2) / max(np.count_nonzero(r) - P, 1))
            prec2, locked2, n_weak2 = _lock(z, X, chunks, nom, sigma, per_wheel, pad, P, s2)
            if (tuple(locked2), n_weak2) != decided:
                prior = prior._replace(prior_prec=jnp.asarray(prec2))
                locked = locked2
                passes = [1, 2]
            decided = None
    z, X, cost, iters = _solve.solve(z, X, chunks, nom, sigma, prior, max_iter=max_iter)
    return {"z": np.asarray(z), "X": X, "win": chunks, "sigma": sigma, "prior": prior,
            "locked": locked, "items": items, "pad": pad, "iters": iters, "z0": z0}


def _padded(n: int, L: int, G: int, P: int) -> int:
    """Windows after padding: ``n`` rounded up to a whole number of chunks (shape buckets)."""
    size = _solve.choose_chunk(n, L, G, P)
    return max(size, -(-n // size) * size)


def _linearized(z, X, win, nom, sigma, per_wheel: bool):
    """Residuals (W, n), the Jacobian of the fitted parameters and start poses (W, n, P + 3),
    and the one with the per-wheel radii too (W, n, P_all + 3), at the solution; one compiled
    linearisation serves both fits (the per-wheel directions at zero when not fitted)."""
    P = z.shape[0]
    P_all = len(names(True))
    zf = z if per_wheel else jnp.concatenate([z, jnp.zeros(P_all - P, z.dtype)])
    r, J = _solve.linearize(zf, X, win, nom, sigma)
    r, J = np.asarray(r), np.asarray(J)
    cols = list(range(P)) + list(range(P_all, P_all + _solve.NX))
    return r, J[..., cols], J
