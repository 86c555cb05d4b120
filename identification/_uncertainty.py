"""Uncertainty of the fitted parameters: Gauss-Newton covariance, corrected for correlated residuals.

At the solution, with whitened residuals ``r`` (divided by the estimated sensor noise) and the
exact Jacobian ``J = [J_g, J_l]`` (global parameters, window start states):

* The window states are profiled out: per window ``J~_g = J_g - J_l (J_l^T J_l)^-1 J_l^T J_g``,
  and the information about the global parameters is ``S = sum_w J~_g^T J~_g`` (the Schur
  complement, eq. of the Gauss-Newton arrow system). A window's start state estimated with the
  parameters costs its degrees of freedom, so the noise in the start states is accounted for.
* Residual variance ``s^2 = sum r^2 / (n - P - W nx)``; the naive covariance is
  ``s^2 (S + prior)^-1``.
* Residuals are correlated in time (effort noise is integrated by the dynamics; model error is
  smooth), which makes the naive intervals too narrow. The reported covariance is the
  cluster-robust sandwich ``S^-1 (sum_w g_w g_w^T) S^-1 W/(W-1)`` with ``g_w = J~_g^T r_w``
  (the windows are the clusters: correlation within a window is allowed, of any shape), never
  below the naive variance on the diagonal.
* With fewer than ``MIN_CLUSTERS_PER_PARAM`` windows per parameter (a log of a few seconds) the
  sandwich is too noisy, and the residuals' own autocorrelation (the earlier fallback) gave
  intervals 2.5-4x too narrow. The covariance is then the sandwich under the noise model,
  ``(S + prior)^-1 (S + M) (S + prior)^-1`` (unit sensor noise, whitened), where ``M`` is what
  the logged effort's white noise does to the scores through the dynamics
  (``_noise_scores.meat_for``: seeded draws of that noise through the fit's own compiled
  residual program); the autocorrelation-inflated covariance is a floor.
  Where the residuals exceed what that noise model expects (``excess``: RMS residual over
  ``hypot(sensor noise, effort-noise response)``), the covariance is multiplied by
  ``excess^2``, and `model_error_note` gives the verdict's line. With many windows the
  cluster-robust sandwich already widens with whatever structure the residuals keep.

The cluster scores are the CR3 (jackknife) ones, each window's score with its own leverage
removed, which undoes most of the sandwich's known downward bias with few clusters.

Intervals: positive parameters are fitted in log coordinates, so their 95% intervals are
``value * exp(+-q std_log)``; signed ones ``value +- q std``; ``q`` is Student's t quantile
with W - 1 degrees of freedom for the cluster-robust covariance (W windows), else 1.96 (the
noise model's covariance is not estimated from the residuals).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from ._lm import PRIOR_LOG_STD

Z95 = 1.959963984540054  # two-sided 95% quantile of the standard normal
MIN_CLUSTERS_PER_PARAM = 3  # below this many windows per parameter the sandwich is too noisy


@dataclasses.dataclass
class Covariance:
    """Covariance of z (the fit coordinates) and its diagnostics.

    Attributes:
        cov: reported covariance of z (P, P). cov_naive: the white-noise Gauss-Newton one.
        information: profiled Gauss-Newton information S / s^2 (no prior).
        s2: residual variance in units of the estimated sensor-noise variance.
        dof: residual degrees of freedom. rho1: lag-1 autocorrelation of the residuals.
        method: what the covariance is made of (the noise model, cluster-robust, or
            autocorrelation-inflated; a floor from another where it binds), comma-separated.
        inflation: diag(cov) / diag(cov_naive).
        t_dof: degrees of freedom of the interval's t quantile.
        excess: RMS residual over what the noise model expects, at least 1.
        widened: whether the stds were multiplied by ``excess`` (the noise model's covariance).
        profiled: (W, n, P) the Jacobian with the window states projected out.
        gauss_newton: (P, P) the profiled Gauss-Newton matrix with the prior (unit noise).
    """

    cov: np.ndarray
    cov_naive: np.ndarray
    information: np.ndarray
    s2: float
    dof: int
    rho1: float
    method: str
    inflation: np.ndarray
    t_dof: int = 10**9
    excess: float = 1.0
    profiled: np.ndarray | None = None
    gauss_newton: np.ndarray | None = None
    widened: bool = False


def covariance(r: np.ndarray, J: np.ndarray, pad: np.ndarray, P: int,
               effort_meat: Callable[[np.ndarray], np.ndarray] | None = None,
               excess: float = 1.0) -> Covariance:
    """Covariance of the global parameters from the residuals and Jacobian at the solution.

    Args:
        r: (W, n) whitened residuals. J: (W, n, P + nx) Jacobian. pad: (W,) 1 for padding.
        P: number of global parameters.
        effort_meat: given the (W, n, P) profiled Jacobian, the logged effort's noise part of
            the scores' covariance (``_noise_scores.meat_for``); None: no effort noise
            model (the covariance is then the empirical one of the module docstring alone).
        excess: RMS residual over the RMS the noise model expects (sensor noise and the
            effort noise's response); above 1 the model-based covariance widens by its square.
    """
    Jg, Jl = J[..., :P], J[..., P:]
    nx = Jl.shape[-1]
    Hll = np.einsum("wnp,wnq->wpq", Jl, Jl) + pad[:, None, None] * np.eye(nx)
    rhs = np.einsum("wnp,wnq->wpq", Jl, Jg)
    proj = np.einsum("wxy,wyp->wxp", np.linalg.pinv(Hll, hermitian=True), rhs)  # (W, nx, P)
    Jt = Jg - np.einsum("wnx,wxp->wnp", Jl, proj)
    S = np.einsum("wnp,wnq->pq", Jt, Jt)
    W = int(round(np.sum(1 - pad)))
    dof = max(r.size - P - W * nx, 1)
    s2 = float(np.sum(r**2) / dof)
    prior = np.eye(P) / PRIOR_LOG_STD**2
    S = np.where(np.isfinite(S), S, 0.0)
    Sinv = np.linalg.pinv(S + prior * s2, hermitian=True)
    cov_naive = s2 * Sinv
    # lag-1 autocorrelation within windows (per wheel channel, residuals stored (L, 4) per window)
    r3 = r.reshape(r.shape[0], -1, 4)
    den = np.sum(r3**2)
    rho1 = float(np.sum(r3[:, 1:] * r3[:, :-1]) / den) if den > 0 else 0.0
    floors = [cov_naive]  # every candidate's variances bound the reported ones from below
    methods = []
    t_dof = max(dof, 1)
    kappa2 = max(1.0, float(excess) ** 2) if np.isfinite(excess) else 1.0
    base = None
    few = W < MIN_CLUSTERS_PER_PARAM * P or W <= 1
    if effort_meat is not None and few:  # with enough windows the empirical sandwich holds it all
        M = np.asarray(effort_meat(Jt))
        if np.all(np.isfinite(M)) and np.any(M != 0):
            Sp = np.linalg.pinv(S + prior, hermitian=True)  # unit sensor noise: the noise model's
            base = Sp @ (S + M) @ Sp * kappa2
            methods.append("noise model" + (f" x{math.sqrt(kappa2):.2g}" if kappa2 > 1 else ""))
    if not few:
        # CR3 (jackknife) scores: each window's score with its own leverage removed,
        # J~_w^T (I - J~_w S^-1 J~_w^T)^-1 r_w = S (S - A_w)^-1 g_w by Woodbury (A_w = J~_w^T J~_w)
        g = np.einsum("wnp,wn->wp", Jt, r)
        A = np.einsum("wnp,wnq->wpq", Jt, Jt)
        Sp = S + prior * s2
        with np.errstate(all="ignore"):
            try:
                g3 = np.einsum("pq,wq->wp", Sp, np.linalg.solve(Sp[None] - A, g[..., None])[..., 0])
            except np.linalg.LinAlgError:
                g3 = np.full_like(g, np.nan)
        if np.all(np.isfinite(g3)):
            meat = g3.T @ g3 * (W - 1) / W
            method = "cluster-robust (CR3 jackknife)"
        else:  # a window carrying all the information about a direction: plain clusters
            meat = g.T @ g * W / (W - 1)
            method = "cluster-robust"
        cr = Sinv @ meat @ Sinv
        if base is None:
            base, t_dof = cr, W - 1
            methods.append(method)
        else:  # the t quantile of W - 1 windows folded into the variances: one quantile for all
            floors.append(cr * (t_quantile(0.975, W - 1) / Z95) ** 2)
            methods.append(method + f" floor (t, {W - 1} dof)")
    if few:
        L = r3.shape[1]
        rhos = [np.sum(r3[:, k:] * r3[:, :-k]) / den if den > 0 else 0.0 for k in range(1, L)]
        factor = 1.0 + 2.0 * sum((1 - k / L) * rho for k, rho in enumerate(rhos, 1))
        infl = cov_naive * max(1.0, factor)
        if base is None:
            base = infl
            methods.append("autocorrelation-inflated")
        else:
            floors.append(infl)
    cov = base
    d_c = np.diag(cov)
    d_f = np.max([np.diag(f) for f in floors], axis=0)
    D = np.sqrt(np.maximum(1.0, d_f / np.maximum(d_c, 1e-300)))
    cov = cov * np.outer(D, D)
    return Covariance(cov, cov_naive, S / s2 if s2 > 0 else S, s2, dof, rho1, ", ".join(methods),
                      np.diag(cov) / np.maximum(np.diag(cov_naive), 1e-300), t_dof, math.sqrt(kappa2),
                      Jt, S + prior, bool(methods and methods[0].startswith("noise model") and kappa2 > 1))


def t_quantile(p: float, dof: float) -> float:
    """Quantile of Student's t (Cornish-Fisher expansion about the normal; < 1e-3 off for
    dof >= 5, exact as dof -> infinity)."""
    from statistics import NormalDist

    z = NormalDist().inv_cdf(p)
    v = float(dof)
    return (z + (z**3 + z) / (4 * v) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * v**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * v**3))


def interval(value: float, std_log: float | None, std: float | None, log: bool,
             q: float = Z95) -> list[float] | None:
    """95% interval (``q`` the two-sided quantile): log-normal for positive parameters,
    normal for signed ones."""
    if log and std_log is not None and np.isfinite(std_log):
        return [value * float(np.exp(-q * std_log)), value * float(np.exp(q * std_log))]
    if not log and std is not None and np.isfinite(std):
        return [value - q * std, value + q * std]
    return None


EXCESS_NOTE = 1.1  # residuals this far above the noise model's expectation earn the verdict's note


def model_error_note(cv: Covariance) -> list[str]:
    """The verdict's line where the residuals exceed what the noise explains: the numbers carry
    model error (and a short log's intervals were widened by that factor); empty otherwise."""
    if not cv.excess > EXCESS_NOTE:
        return []
    what = (f"intervals widened x{cv.excess:.2g}: the residuals exceed" if cv.widened
            else f"the residuals are {cv.excess:.2g} x")
    return [f"{what} what the sensor and effort noise explain, so the estimates carry model error "
            "that no interval bounds (see the residual tests)"]
