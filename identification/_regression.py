"""Closed-form initial estimate: weighted least squares on the inverse-dynamics equations.

The inverse dynamics is linear in ``theta = (A, B, C, N f)`` (``mecanum_jax.regressor``:
``Y(dphi, ddphi) theta = S tau``; for the rolling model ``Y`` carries ``m_pc = 8 A / k^2`` in
its Coriolis terms), and also in the optional nuisance parameters: the effort scale ``kt``
(``S (kt tau)``), per-wheel effort biases and viscous friction. Rates and accelerations come
from a zero-phase Savitzky-Golay filter (cubic, ``SG_WINDOW_S`` window; ``_data.savgol``); the
effort is smoothed by the same filter (and, under a zero-order hold, first shifted by half a
sample to the sample instants), so the filter's small bias cancels between both sides.

Weights: two passes; the second weights each equation row by the inverse of its residual
variance from the first. A weak ridge term pulls every parameter towards its prior guess in
relative units (``RIDGE_REL``), so combinations the log cannot separate stay at the prior's
proportions instead of going singular. Covariance ``s^2 (X^T W X + ridge)^-1``, inflated by the
residuals' autocorrelation over the filter window (``1 + 2 sum rho_l``).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import cached_jit

from ._data import LogData, savgol
from ._params import FRICTION

RIDGE_REL = 1e-8  # prior weight relative to the mean diagonal of the normal matrix
ROWS = 1024  # samples per call of the rows' program (fixed: a log of any length compiles nothing new)


@dataclasses.dataclass
class RegressionResult:
    """Initial estimate by weighted least squares.

    Attributes:
        names: parameter names.
        value: estimates (physical units: [kg m^2] for A, B, C, [N m] for Nf).
        cov: their covariance (physical units).
        rel_std: standard deviation over |value| (inf where undetermined).
        n_equations: equations used.
        inflation: the autocorrelation factor applied to the covariance [1].
    """

    names: tuple[str, ...]
    value: np.ndarray
    cov: np.ndarray
    rel_std: np.ndarray
    n_equations: int
    inflation: float

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.names, self.value.tolist(), strict=True))


@dataclasses.dataclass(frozen=True)
class Equations:
    """The inverse-dynamics equations ``Y theta = S tau`` of one log, sample by sample.

    Attributes:
        Y: (T, neq, 4) regressor of theta = (A, B, C, N f) (``mecanum_jax.regressor``).
        S: (neq, 4) selection applied to the torques.
        tau: (T, 4) smoothed effort (shifted half a sample under a zero-order hold).
        dphi: (T, 4) smoothed wheel rates. sgn: (T, 4) the friction sgn approximation of them.
    """

    Y: np.ndarray
    S: np.ndarray
    tau: np.ndarray
    dphi: np.ndarray
    sgn: np.ndarray


def equations(log: LogData, model: str, sharp: float) -> Equations:
    """The smoothed inverse-dynamics equations of ``log`` (module docstring)."""
    dphi_s, ddphi_s, m = savgol(log.dphi, log.dt)
    tau = log.tau
    if log.hold == "zoh":  # the sample instant sits on an edge: average of both held values
        tau = 0.5 * (tau + np.concatenate([tau[:1], tau[:-1]]))
    tau_s, _, _ = savgol(tau, log.dt)
    g = log.geometry
    geo = np.array([g["R"], g["r"], g["sx"], g["sy"]], float)
    Y, S, sg = _rows_blocked(geo, np.asarray(sharp, float), dphi_s, ddphi_s, model)
    return Equations(Y, S[0], tau_s, dphi_s, sg)


def _rows_blocked(geo, sharp, dphi, ddphi, model):
    """``_rows`` over blocks of ``ROWS`` samples (the last one padded with zeros, its padding
    rows dropped): one compiled program for every log length."""
    T = dphi.shape[0]
    n = max(ROWS, -(-T // ROWS) * ROWS)
    pad = np.zeros((n - T,) + dphi.shape[1:])
    dphi, ddphi = np.concatenate([dphi, pad]), np.concatenate([ddphi, pad])
    geo, sharp = jax.device_put((geo, sharp))
    parts = [_rows(geo, sharp, *jax.device_put((dphi[i:i + ROWS], ddphi[i:i + ROWS])), model=model)
             for i in range(0, n, ROWS)]
    return tuple(np.concatenate([np.asarray(p[k]) for p in parts])[:T] for k in range(3))


@functools.partial(cached_jit, static_argnames=("model",))
def _rows(geo, sharp, dphi, ddphi, model):
    """Regressor, selection and friction sgn of every sample: one program (not one per
    operation), its trace kept by the command-line program's cache (``cached_jit``)."""
    R, r, sx, sy = geo
    p = mj.ModelParams(A=1.0, B=1.0, C=1.0, f=0.0, R=R, r=r, sx=sx, sy=sy)

    def one(dphi, ddphi):
        Y, S = mj.regressor(p, dphi, ddphi, model, sharp)
        return Y, S, mj.sgn(dphi, sharp)

    return jax.vmap(one)(dphi, ddphi)


def _columns(log: LogData, model: str, sharp: float, names: tuple[str, ...]):
    """Per-sample regressor columns X (T, neq, len(names)) and the measured torques S tau."""
    eq = equations(log, model, sharp)
    Y, S, sg, dphi_s, tau_s = eq.Y, eq.S, eq.sgn, eq.dphi, eq.tau
    cols = {n: Y[..., j] for j, n in enumerate(mj.THETA_NAMES)}  # A, B, C and the friction torques
    for i in range(4):
        for t in FRICTION:  # a wheel's own friction torque acts through its sgn(dphi_i) (4.2)
            cols[t.wheel_keys[i]] = S[None, :, i] * sg[:, None, i]
        cols[f"bias{i + 1}"] = -np.broadcast_to(S[None, :, i], Y[..., 0].shape)
        cols[f"b{i + 1}"] = S[None, :, i] * dphi_s[:, None, i]
    cols["b"] = dphi_s @ S.T
    cols["kt"] = -(tau_s @ S.T)
    X = np.stack([cols[n] for n in names], axis=-1)
    return X, tau_s @ S.T


def regression(
    logs: list[LogData], model: str, sharp: float, names: tuple[str, ...],
    fixed: dict[str, float], prior: dict[str, float], scales: dict[str, float],
) -> RegressionResult:
    """Weighted least-squares estimate of the parameters ``names``.

    Args:
        logs: validated logs (shared parameters).
        model: 'paper' or 'rolling'.
        sharp: friction sigmoid sharpness (as in the model fitted).
        names: parameters to estimate (A, B, C, Nf or Nf1..4, kt, bias1..4, b or b1..4).
        fixed: known values of other parameters (e.g. A from a known mass, kt = 1 for torque).
        prior: prior guess of the positive parameters (the ridge target).
        scales: scale of the signed parameters (biases, viscous friction); their prior is 0.

    Returns:
        The [`RegressionResult`][identification.RegressionResult].
    """
    every = tuple(names) + tuple(fixed)
    Xs, Ts = [], []
    for lg in logs:
        X, T = _columns(lg, model, sharp, every)
        Xs.append(X)
        Ts.append(T)
    X = np.concatenate(Xs)  # (T, neq, n_all)
    n = len(names)
    fixed_v = np.array([fixed[k] for k in fixed], float)
    rhs = -X[..., n:] @ fixed_v if len(fixed_v) else np.zeros(X.shape[:2])
    X = X[..., :n]
    ref = np.array([prior.get(k, scales.get(k, 1.0)) for k in names], float)
    target = np.array([1.0 if k in prior else 0.0 for k in names])
    Xs_ = X * ref  # columns in relative units
    neq = X.shape[1]
    w = np.ones(neq)
    for _ in range(2):
        A_ = np.einsum("tep,e,teq->pq", Xs_, w, Xs_)
        lam = RIDGE_REL * np.trace(A_) / n
        b_ = np.einsum("tep,e,te->p", Xs_, w, rhs)
        psi = np.linalg.solve(A_ + lam * np.eye(n), b_ + lam * target)
        res = rhs - Xs_ @ psi  # (T, neq)
        var = np.mean(res**2, axis=0)
        w = 1.0 / np.maximum(var, 1e-300)
    dof = max(res.size - n, 1)
    s2 = float(np.sum(res**2 * w) / dof)
    # autocorrelation of the (smoothed, hence correlated) equation errors, up to one filter window
    m = max(3, int(round(0.1 / logs[0].dt / 2)))
    rn = res * np.sqrt(w)
    rho = [np.mean(rn[lag:] * rn[:-lag]) / np.mean(rn * rn) for lag in range(1, 2 * m + 1)]
    inflation = float(max(1.0, 1.0 + 2.0 * np.sum(np.array(rho) * (1 - np.arange(1, 2 * m + 1) / (2 * m + 1)))))
    cov_psi = s2 * inflation * np.linalg.inv(A_ + lam * np.eye(n))
    value = psi * ref
    cov = cov_psi * np.outer(ref, ref)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(divide="ignore"):
        rel = np.where(np.abs(value) > 0, std / np.abs(value), np.inf)
    # directions held only by the ridge are undetermined whatever their std says
    ev, V = np.linalg.eigh(A_)
    null = ev < 1e3 * lam
    if np.any(null):
        touched = np.sum(V[:, null] ** 2, axis=1) > 1e-6
        rel = np.where(touched, np.inf, rel)
    return RegressionResult(tuple(names), value, cov, rel, int(res.size), inflation)
