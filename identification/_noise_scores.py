"""What the logged effort's noise does to the fit's scores: the model-based part of the covariance.

The logged effort is the effort that drove the robot plus white noise (a current sensor's
noise; each wheel's std estimated by ``_data.noise_std`` on its column). Through the dynamics
that noise becomes a smooth, strongly correlated wheel-rate error inside each shooting window:
the residuals are ``r = e + G n`` (``e`` the white sensor noise, ``n`` the effort noise, ``G``
the window's residual Jacobian with respect to its logged effort). The fit's error in the
global parameters is ``dz = -S^-1 J~^T r`` (``J~`` the profiled Jacobian), whose covariance is
the sandwich ``S^-1 (S + M) S^-1`` with

    M = sum_w E[(J~_w^T G_w n_w) (J~_w^T G_w n_w)^T]

(whitened units: the sensor part of the meat is ``S`` itself). ``M`` is estimated from
``DRAWS`` draws of the effort noise, each simulated through the fit's own compiled residual
program (``Solver.linearize`` with the effort perturbed: no program to compile, so a log of
another duration compiles nothing new), ``J~_w^T (r(tau + n) - r(tau))`` per window and draw;
windows are independent (each is simulated from its own estimated start), so the ``DRAWS x W``
window scores average into ``M``. The draws are seeded: the same log gives the same intervals.
"""

from __future__ import annotations

import numpy as np

from ._data import LogData, noise_std

DRAWS = 32  # effort-noise draws (each one residual evaluation of the whole log)


def wheel_effort_noise(d: LogData) -> np.ndarray:
    """(4,) each wheel's effort noise std [effort units] (``noise_std`` on its column: a sensor
    whose noise scales with each wheel's effort, as ``Sensor.effort_rel`` does)."""
    return np.array([noise_std(d.tau[:, [k]], d.dt) for k in range(d.tau.shape[1])])


def meat_for(solver, pr, gi: int, W: int, sigma: np.ndarray, draws: int = DRAWS):
    """The effort noise's part ``M`` of the scores' covariance of group ``gi`` (whitened units),
    as a function of the (W, n, P) profiled Jacobian (what ``_uncertainty.covariance`` takes).

    Args:
        solver: the ``Solver`` at the solution. pr: its stacked ``_lm.Problem`` (NumPy).
        gi: the group. W: its real windows.
        sigma: (W, 4) effort noise std of each window's log, per wheel [effort units].
        draws: noise draws.
    """
    sigma = np.broadcast_to(np.asarray(sigma, float).reshape(W, -1), (W, 4))

    def meat(Jt: np.ndarray) -> np.ndarray:
        P = Jt.shape[-1]
        if not np.any(sigma > 0):
            return np.zeros((P, P))
        rng = np.random.default_rng(0)
        tau = np.asarray(pr.tau)
        r0 = np.nan_to_num(np.asarray(solver.linearize(pr)[0])[gi, :W])
        M = np.zeros((P, P))
        for _ in range(draws):
            e = np.zeros_like(tau)
            e[gi, :W] = rng.standard_normal((W,) + tau.shape[2:]) * sigma[:, None, :]
            d = np.nan_to_num(np.asarray(solver.linearize(pr._replace(tau=tau + e))[0])[gi, :W]) - r0
            g = np.einsum("wnp,wn->wp", Jt, d)
            M += g.T @ g
        return M / draws

    return meat


def excess(r: np.ndarray, noisy: np.ndarray | None, weight: np.ndarray, sigma: float) -> float:
    """RMS residual over the RMS the noise model expects: ``hypot(sigma, response)``, the
    response being that of the effort noise through the fitted model (``noisy``: the residuals
    with a draw of it, None for none).

    Args:
        r: (W, 4 L) whitened residuals. noisy: the same with the effort noise added.
        weight: (W, L) residual weights [s/rad]. sigma: the sensor noise std [rad/s] (floored:
            a noise-free log's rounding-level residuals are not an excess).
    """
    W = r.shape[0]
    rms = float(np.sqrt(np.mean((r.reshape(W, -1, 4) / weight[:, :, None]) ** 2)))
    proc = 0.0
    if noisy is not None:
        proc = float(np.sqrt(np.mean(((noisy - r).reshape(W, -1, 4) / weight[:, :, None]) ** 2)))
    expected = float(np.hypot(sigma, proc))
    return rms / expected if expected > 0 else 1.0


def effort_noise_residuals(solver, pr, groups, windows) -> np.ndarray | None:
    """Residuals of every group with white noise of the estimated effort-noise level
    (``LogData.tau_sigma``) added to the effort, drawn with a fixed seed (None when no log has
    effort noise).

    Args:
        solver: the fit's solver (its ``linearize`` gives the residuals of a problem).
        pr: the fit's problem (``_lm.Problem``), whose ``tau`` gets the noise.
        groups: the fit's log groups (``LogData`` per log).
        windows: each group's windows (their ``log_index``).
    """
    sig = [np.array([gr[i].tau_sigma for i in win.log_index], float)
           for gr, win in zip(groups, windows, strict=True)]
    if not any(np.any(s > 0) for s in sig):
        return None
    rng = np.random.default_rng(0)
    tau = np.array(pr.tau)
    e = np.zeros_like(tau)
    for gi, s in enumerate(sig):
        e[gi, : len(s)] = rng.normal(size=(len(s),) + tau.shape[2:]) * s[:, None, None]
    return np.asarray(solver.linearize(pr._replace(tau=tau + e))[0])
