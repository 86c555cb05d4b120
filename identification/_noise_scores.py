"""What the logged effort's noise does to the fit's scores: the model-based part of the covariance.

The logged effort is the effort that drove the robot plus white noise of std ``tau_sigma`` per
sample (a current sensor's noise; estimated by ``_data.noise_std``). Through the dynamics that
noise becomes a smooth, strongly correlated wheel-rate error inside each shooting window: the
residuals are ``r = e + G n`` (``e`` the white sensor noise, ``n`` the effort noise, ``G`` the
window's residual Jacobian with respect to its logged effort). The fit's error in the global
parameters is ``dz = -S^-1 J~^T r`` (``J~`` the profiled Jacobian), whose covariance is the
sandwich ``S^-1 (S + M) S^-1`` with

    M = sum_w tau_sigma_w^2 (G_w^T J~_w)^T (G_w^T J~_w)

(whitened units: the sensor part of the meat is ``S`` itself). ``G_w^T J~_w`` is P
vector-Jacobian products of one window's simulation with respect to its effort (reverse mode
through the RK4 substeps), exact, with no random draws; windows are independent (each is
simulated from its own estimated start), so ``M`` is a sum over windows.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from ._data import LogData, noise_std
from ._model import Spec, window_residual


def wheel_effort_noise(d: LogData) -> np.ndarray:
    """(4,) each wheel's effort noise std [effort units] (``noise_std`` on its column: a sensor
    whose noise scales with each wheel's effort, as ``Sensor.effort_rel`` does)."""
    return np.array([noise_std(d.tau[:, [k]], d.dt) for k in range(d.tau.shape[1])])


@functools.partial(jax.jit, static_argnames=("spec",))
def _window_meat(z, X0, y, tau, weight, Jt, refs, fixed, geo, dt, sharp, sigma, spec: Spec):
    """(W, P, P): per window ``(G^T J~)^T diag(sigma^2) (G^T J~)``, sigma (W, 4) per wheel."""

    def one(x0, yw, tw, ww, jt, sw):
        f = lambda t: window_residual(z, x0, yw, t, ww, refs, fixed, geo, dt, sharp, spec)  # noqa: E731
        _, vjp = jax.vjp(f, tw)
        H = jax.vmap(lambda c: vjp(c)[0])(jt.T) * sw  # (P, L, 4), each wheel's noise std
        H = H.reshape(H.shape[0], -1)
        return H @ H.T

    return jax.vmap(one)(X0, y, tau, weight, Jt, sigma)


def effort_noise_meat(z, X0, y, tau, weight, Jt, refs, fixed, geo, dt, sharp, sigma, spec: Spec) -> np.ndarray:
    """The effort noise's part ``M`` of the scores' covariance (whitened units).

    Args:
        z: (P,) fit coordinates at the solution. X0: (W, nx) window start states.
        y, tau: (W, L, 4) measured wheel rates [rad/s] and logged effort. weight: (W, L)
            residual weights [s/rad]. Jt: (W, 4 L, P) profiled Jacobian (window states
            projected out). refs, fixed, geo: the group's constants (``_lm.Problem``).
        dt: sample period [s]. sharp: friction sharpness. sigma: (W,) or (W, 4) effort noise
            std of each window's log (per wheel) [effort units]. spec: the fit's structure.

    Returns:
        (P, P) ``sum_w sigma_w^2 (G_w^T J~_w)^T (G_w^T J~_w)``.
    """
    if not np.any(np.asarray(sigma) > 0):
        return np.zeros((Jt.shape[-1], Jt.shape[-1]))
    sigma = np.broadcast_to(np.asarray(sigma, float).reshape(len(sigma), -1), (len(sigma), 4))
    m = _window_meat(jnp.asarray(z), jnp.asarray(X0), jnp.asarray(y), jnp.asarray(tau), jnp.asarray(weight),
                     jnp.asarray(Jt), jnp.asarray(refs), jnp.asarray(fixed), jnp.asarray(geo), jnp.asarray(dt),
                     jnp.asarray(sharp), jnp.asarray(sigma), spec=spec)
    return np.nan_to_num(np.asarray(m)).sum(axis=0)


def meat_for(pr, X0, z, gi: int, W: int, sigma: np.ndarray, spec: Spec):
    """:func:`effort_noise_meat` of group ``gi``'s first ``W`` windows, as a function of the
    profiled Jacobian (what ``_uncertainty.covariance`` takes).

    Args:
        pr: the stacked ``_lm.Problem`` (leading group axis). X0: (G, W', nx) start states.
        z: (G, P) fit coordinates. gi: the group. W: its windows (padding left out).
        sigma: (W,) or (W, 4) effort noise std of each window's log. spec: the fit's structure.
    """
    a = {k: np.asarray(getattr(pr, k))[gi] for k in ("y", "tau", "weight", "refs", "fixed", "geo", "dt", "sharp")}

    def meat(Jt: np.ndarray) -> np.ndarray:
        return effort_noise_meat(np.asarray(z)[gi], np.asarray(X0)[gi, :W], a["y"][:W], a["tau"][:W],
                                 a["weight"][:W], Jt, a["refs"], a["fixed"], a["geo"], a["dt"], a["sharp"],
                                 sigma, spec)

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
