"""Predicted precision of the targets: the Fisher information a plan gives the fit.

The prediction is for the estimator ``identification.fit`` runs: multiple shooting over windows
of ``window`` seconds, each simulated (the fit's own kernel, ``identification._model``'s
``simulate_rates``, RK4 with the fit's substeps) from its start state, which is estimated with the
parameters, with the logged effort held between samples. At the nominal robot, with the plan's
torques and wheel rates sampled at the log rate:

* ``J_w = d sim_w / d(z, x0_w)`` by forward-mode AD (z: log parameters; x0: the window's start
  state); the start state is profiled out, ``J~_w = J_g - J_l (J_l^T J_l)^-1 J_l^T J_g``, and
  ``S = sum_w J~_w^T J~_w`` (as ``identification._uncertainty``);
* white wheel-rate noise of variance ``sigma^2 = velocity_std^2 + stamp_jitter^2 mean(ddphi^2)``
  (a sample taken ``e`` late reads ``dphi + ddphi e``) gives ``cov_z = sigma^2 S^-1``: the
  information the optimiser works on (a criterion of ``_criteria``);
* the reported prediction (`predicted_covariance`) is the sandwich of the same
  least-squares estimator under the full noise model, ``S^-1 (sum_w J~_w^T Sigma_w J~_w) S^-1``
  with ``Sigma_w = sigma_r^2 I + jitter^2 diag(ddphi^2) + sigma_e^2 G_w G_w^T``, where
  ``G_w = d sim_w / d tau_w`` carries white effort noise (``sigma_e`` = ``effort_std`` +
  ``effort_rel`` x the RMS torque) through the dynamics (a vector-Jacobian product per column of ``J~_w``). Effort
  noise is integrated by the dynamics and so correlated in time; the fit's cluster-robust
  covariance accounts for it in the same way.

Both add the fit's weak prior (``PRIOR_LOG_STD`` in every log coordinate). The targets'
covariance is ``T cov_z T^T`` with ``T`` the Jacobian of ``_targets.coordinates``; its target
block is the inverse of the targets' information with the nuisance coordinates profiled out.
Encoder quantisation is not modelled: the fit's residuals are wheel rates, not angles.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

from .._lm import PRIOR_LOG_STD
from .._model import Spec, model_of, values_of
from ._targets import Targets, coordinates


@dataclasses.dataclass(frozen=True)
class Setting:
    """Static structure and constants of an information computation (hashable for jit).

    Attributes:
        spec: the fit's static structure (``identification._model.Spec``).
        targets: the `Targets`.
        rate: log rate [Hz].
        W: windows.
    """

    spec: Spec
    targets: Targets
    rate: float
    W: int

    @property
    def L(self) -> int:
        return self.spec.L


def windows(sig_tau, sig_dphi, L: int, W: int, model: str):
    """Window arrays of a plan, as ``identification._data.make_windows`` cuts a log: the
    effort (W, L + 1, 4) with the sample before, and the start states (W, nx)."""
    N = sig_tau.shape[0]
    starts = jnp.arange(W) * L
    prev = jnp.maximum(starts - 1, 0)
    idx = starts[:, None] + jnp.arange(L)[None, :]
    idx = jnp.minimum(idx, N - 1)
    tau = jnp.concatenate([sig_tau[prev][:, None], sig_tau[idx]], axis=1)
    x0 = sig_dphi[starts]
    x0 = mj.model_of(model).state_coordinates(x0)  # the fit's window start states (W, nx)
    return tau, x0, idx


def _step_maps(sig, consts, setting: Setting, effort: bool = True):
    """Per sample k: ``Phi_k`` (4, 4), ``Gamma_k`` (4, P), ``D_k`` (4, 4) of the variational
    recurrence ``s_(k+1) = Phi_k s_k + Gamma_k dz + D_k dtau_k`` (module docstring)."""
    refs, fixed, geo, sharp = consts
    spec = setting.spec
    P = len(spec.names)
    h = 1.0 / setting.rate

    def f(z, dphi, tau):
        v = values_of(z, refs, fixed, spec)
        p, kt, bias = model_of(v, geo)
        return mj.forward_dynamics(p, dphi, kt * tau + bias, spec.model, sharp)  # (3.29) / rolling

    z0 = jnp.zeros(P, dtype=sig.tau.dtype)

    def one(dphi, tau):
        if effort:
            Bz, A, C = jax.jacfwd(f, argnums=(0, 1, 2))(z0, dphi, tau)
        else:
            Bz, A = jax.jacfwd(f, argnums=(0, 1))(z0, dphi, tau)
        I = jnp.eye(4, dtype=A.dtype)
        lhs = I - 0.5 * h * A  # trapezoidal rule: A-stable for the stiff friction modes
        rhs = [I + 0.5 * h * A, h * Bz] + ([h * C] if effort else [])
        sol = jnp.linalg.solve(lhs, jnp.concatenate(rhs, axis=1))
        Phi, Gam = sol[:, :4], sol[:, 4 : 4 + Bz.shape[1]]
        return Phi, Gam, (sol[:, 4 + Bz.shape[1] :] if effort else None)

    return jax.vmap(one)(sig.dphi, sig.tau)


def _start_map(model: str, dtype):
    """d dphi_0 / d x0 (4, nx) of the model's state coordinates (``Model.rates_of_state``, linear):
    the identity, or the rolling model's ``from_modal(x0, 0) / 4``."""
    m = mj.model_of(model)
    return jax.jacfwd(m.rates_of_state)(jnp.zeros(m.n_dof, dtype))


def _window_sensitivity(Phi, Gam, X0):
    """J (L, 4, P + nx) of one window from its maps (L, ...) and the start map X0 (4, nx)."""
    P = Gam.shape[-1]
    s0 = jnp.concatenate([jnp.zeros((4, P), Phi.dtype), X0], axis=1)

    def step(s, m):
        Ph, G = m
        nxt = Ph @ s + jnp.concatenate([G, jnp.zeros_like(X0)], axis=1)
        return nxt, s

    _, Js = jax.lax.scan(step, s0, (Phi, Gam))
    return Js


def _profile(J, P: int):
    """The window's sensitivity to the parameters with its start state profiled out (4 L, P)."""
    J = J.reshape(-1, J.shape[-1])
    Jg, Jl = J[:, :P], J[:, P:]
    Hll = Jl.T @ Jl
    nx = Jl.shape[1]
    Hll = Hll + 1e-12 * jnp.trace(Hll) / nx * jnp.eye(nx, dtype=J.dtype)
    return Jg - Jl @ jnp.linalg.solve(Hll, Jl.T @ Jg)


def _cut(x, L: int, W: int):
    return x[: W * L].reshape((W, L) + x.shape[1:])


def information(sig, consts, setting: Setting, noise, weight=1.0) -> tuple[Any, Any]:
    """White-noise information of the free parameters and the per-window profiled sensitivities.

    Args:
        sig: the plan's signals on the grid of ``setting`` (its rate).
        consts: the fit kernel's constants.
        setting: the structure.
        noise: the sensor-noise model.
        weight: samples of the log each grid sample stands for (``q`` on a grid of every
            ``q``-th sample: the information's quadrature, ``_problem``).

    Returns:
        ``(F, Jt)``: F (P, P) in log coordinates (with the fit's weak prior), Jt (W, 4 L, P).
    """
    L, W = setting.L, setting.W
    Phi, Gam, _ = _step_maps(sig, consts, setting, effort=False)
    X0 = _start_map(setting.spec.model, Phi.dtype)
    P = Gam.shape[-1]
    J = jax.vmap(lambda a, b: _window_sensitivity(a, b, X0))(_cut(Phi, L, W), _cut(Gam, L, W))
    Jt = jax.vmap(lambda j: _profile(j, P))(J)
    S = jnp.einsum("wnp,wnq->pq", Jt, Jt)
    s2 = white_variance(sig, noise)
    F = weight * S / s2 + jnp.eye(P, dtype=S.dtype) / PRIOR_LOG_STD**2
    return F, Jt


def white_variance(sig, noise):
    """Variance of the white part of the wheel-rate error [(rad/s)^2] (module docstring)."""
    return noise.velocity_std**2 + noise.stamp_jitter**2 * jnp.mean(sig.ddphi**2)


def target_transform(nominal: dict[str, float], targets: Targets, dtype=jnp.float64):
    """``T = d coordinates / d z`` at the nominal (square, invertible)."""
    P = len(targets.free)
    return jax.jacfwd(lambda z: coordinates(z, nominal, targets))(jnp.zeros(P, dtype))


def target_covariance(cov_z, T, n_targets: int):
    """The targets' covariance block of ``T cov_z T^T`` (the nuisance profiled out)."""
    c = T @ cov_z @ T.T
    return c[:n_targets, :n_targets]


def predicted_covariance(sig, consts, setting: Setting, noise) -> np.ndarray:
    """The sandwich covariance of z under the full noise model (module docstring), (P, P)."""
    return np.asarray(_predicted_covariance(sig, consts, setting, noise))


@functools.partial(jax.jit, static_argnames=("setting", "noise"))
def _predicted_covariance(sig, consts, setting: Setting, noise):
    return sandwich(sig, consts, setting, noise)


def sandwich(sig, consts, setting: Setting, noise, weight=1.0):
    """The sandwich covariance of z (P, P) (module docstring), traced: what
    `predicted_covariance` returns, and what the optimiser minimises a criterion of.

    Args:
        sig: the plan's signals on the grid of ``setting``.
        consts: the fit kernel's constants.
        setting: the structure.
        noise: the sensor-noise model.
        weight: samples of the log each grid sample stands for (``q`` on every ``q``-th
            sample): the information and the meat are sums over samples, so each is ``q`` times
            the coarse grid's (the effort noise of a coarse step, ``q`` log samples held, moves
            the wheel rates as ``q`` independent ones do on average).
    """
    L, W = setting.L, setting.W
    Phi, Gam, D = _step_maps(sig, consts, setting)
    X0 = _start_map(setting.spec.model, Phi.dtype)
    P = Gam.shape[-1]
    sigma_e = noise.effort_std + noise.effort_rel * jnp.sqrt(jnp.mean(sig.tau**2))
    jit2 = noise.stamp_jitter**2 * _cut(sig.ddphi, L, W).reshape(W, -1) ** 2  # (W, 4 L)

    def one(Ph, G, Dm, jit2_w):
        Jt = _profile(_window_sensitivity(Ph, G, X0), P)

        def response(dtau):  # wheel-rate response (4 L,) to effort errors (L, 4) in the window
            def step(s, m):
                Pk, Dk, e = m
                return Pk @ s + Dk @ e, s

            _, ys = jax.lax.scan(step, jnp.zeros(4, Ph.dtype), (Ph, Dm, dtau))
            return ys.reshape(-1)

        _, vjp = jax.vjp(response, jnp.zeros((L, 4), Ph.dtype))
        V = jax.vmap(lambda c: vjp(c)[0].reshape(-1))(Jt.T)  # (P, 4 L): G^T J~
        meat = (noise.velocity_std**2 * Jt.T @ Jt + (Jt * jit2_w[:, None]).T @ Jt
                + sigma_e**2 * V @ V.T)
        return Jt.T @ Jt, meat

    S, meat = jax.vmap(one)(_cut(Phi, L, W), _cut(Gam, L, W), _cut(D, L, W), jit2)
    S, meat = weight * S.sum(0), weight * meat.sum(0)
    s2 = white_variance(sig, noise)
    Sp = S + s2 * jnp.eye(P, dtype=S.dtype) / PRIOR_LOG_STD**2
    Si = jnp.linalg.inv(Sp)
    return Si @ meat @ Si
