"""Levenberg-Marquardt for the calibration windows, and the block-jackknife covariance.

Unknowns: the global parameters ``z`` (scaled coordinates, ``_model``) and each window's
start pose of the kinematic centre (3 per window, free, so a capture outlier at a window's
start costs one residual, not the window). The Gauss-Newton system is the arrow of
``identification._lm``: its ``normal_equations``, ``schur_solve`` and ``predicted_decrease``
solve it here too; the Jacobian is ``jax.jvp`` along the P + 3 unit directions, ``vmap``-ed
over windows. The whole iteration runs in one ``lax.while_loop`` under one ``jit``.

Uncertainty: residuals are correlated in time (capture noise is white, but model error and
slip are not), so the covariance is a delete-one-block jackknife over contiguous time blocks
of windows (one Gauss-Newton step from the solution without each block, the CR3 form), never
below the white-noise Gauss-Newton one on the diagonal.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import _lm
from ._model import Window, start_state, window_residual

NX = 3  # a window's start pose: x, y, beta of the centre
BLOCKS = 20  # jackknife blocks (contiguous groups of windows)


class Prior(NamedTuple):
    """What ``_lm.normal_equations`` reads besides residuals: prior on z, padding windows."""

    prior_prec: jax.Array
    pad: jax.Array
    z_prior: jax.Array


def _residuals(z, X, win: Window, nominal, sigma):
    return jax.vmap(window_residual, in_axes=(None, 0, 0, None, None))(z, X, win, nominal, sigma)


def _linearize(z, X, win: Window, nominal, sigma):
    P = z.shape[0]

    def one(zx, w):
        f = lambda v: window_residual(v[:P], v[P:], w, nominal, sigma)  # noqa: E731
        basis = jnp.eye(zx.shape[0], dtype=zx.dtype)
        return jax.vmap(lambda e: jax.jvp(f, (zx,), (e,)), out_axes=(None, 1))(basis)

    zx = jnp.concatenate([jnp.broadcast_to(z, (X.shape[0], P)), X], axis=1)
    return jax.vmap(one)(zx, win)


def _cost(z, X, win, nominal, sigma, prior: Prior):
    r = _residuals(z, X, win, nominal, sigma)
    d = z - prior.z_prior
    return 0.5 * (jnp.sum(r**2) + d @ prior.prior_prec @ d)


@jax.jit
def start_states(z, win: Window, nominal):
    """Every window's start pose from the ground truth at its first instant."""
    return jax.vmap(start_state, in_axes=(None, 0, None))(z, win, nominal)


@functools.partial(jax.jit, static_argnames=("max_iter",))
def solve(z, X, win: Window, nominal, sigma, prior: Prior, max_iter: int = 50):
    """Levenberg-Marquardt from (z, X). Returns (z, X, cost, iterations)."""
    P = z.shape[0]

    def body(state):
        z, X, lam, c, it, _ = state
        r, J = _linearize(z, X, win, nominal, sigma)
        ne = _lm.normal_equations(z, r, J, prior, P)
        dz, dX = _lm.schur_solve(ne, lam)
        c_new = _cost(z + dz, X + dX, win, nominal, sigma, prior)
        ok = jnp.isfinite(c_new) & (c_new < ne.cost)
        small = ok & (ne.cost - c_new < 1e-10 * ne.cost + 1e-300)
        z = jnp.where(ok, z + dz, z)
        X = jnp.where(ok, X + dX, X)
        lam = jnp.clip(jnp.where(ok, lam / 3.0, lam * 4.0), 1e-12, 1e12)
        done = small | (lam >= 1e12)
        return z, X, lam, jnp.where(ok, c_new, ne.cost), it + 1, done

    def cond(state):
        return (state[4] < max_iter) & ~state[5]

    c0 = _cost(z, X, win, nominal, sigma, prior)
    init = (z, X, jnp.asarray(1e-3, z.dtype), c0, jnp.asarray(0), jnp.asarray(False))
    z, X, _, c, it, _ = jax.lax.while_loop(cond, body, init)
    return z, X, c, it


linearize = jax.jit(_linearize)
residuals = jax.jit(_residuals)


def profiled(J: np.ndarray, P: int) -> np.ndarray:
    """Global-parameter Jacobian with each window's start pose profiled out, (W, n, P)."""
    Jg, Jl = J[..., :P], J[..., P:]
    Hll = np.einsum("wnp,wnq->wpq", Jl, Jl)
    proj = np.einsum("wxy,wyp->wxp", np.linalg.pinv(Hll, hermitian=True),
                     np.einsum("wnp,wnq->wpq", Jl, Jg))
    return Jg - np.einsum("wnx,wxp->wnp", Jl, proj)


def block_of(items: list[tuple[int, int, int]], W: int) -> np.ndarray:
    """Jackknife block of each window: BLOCKS contiguous groups (padding windows: -1)."""
    n = len(items)
    B = min(BLOCKS, n)
    out = -np.ones(W, int)
    out[:n] = (np.arange(n) * B) // n
    return out


def jackknife(r: np.ndarray, Jt: np.ndarray, blocks: np.ndarray, prior_prec: np.ndarray):
    """Covariance of z: delete-one-block jackknife (one Gauss-Newton step per block).

    Args:
        r: (W, n) whitened residuals at the solution; Jt: (W, n, P) profiled Jacobian;
        blocks: (W,) block of each window (-1: padding); prior_prec: (P, P).

    Returns:
        (cov, cov_naive, information, s2, n_blocks): the reported covariance, the white-noise
        one, the data's information about z (no prior) and the residual variance.
    """
    real = blocks >= 0
    B = int(blocks.max()) + 1
    P = Jt.shape[-1]
    n_obs = int(np.count_nonzero(r[real]))
    n_win = int(real.sum())
    s2 = float(np.sum(r**2) / max(n_obs - P - NX * n_win, 1))
    A = np.einsum("wnp,wnq->wpq", Jt, Jt)
    g = np.einsum("wnp,wn->wp", Jt, r)
    S = A[real].sum(0)
    Sp = S + prior_prec * s2
    cov_naive = s2 * np.linalg.pinv(Sp, hermitian=True)
    if B < 3:
        return cov_naive, cov_naive, S / s2, s2, B
    d = []
    for b in range(B):
        m = blocks == b
        d.append(np.linalg.solve(Sp - A[m].sum(0), g[m].sum(0)))
    d = np.array(d)
    dc = d - d.mean(0)
    cov = (B - 1) / B * dc.T @ dc
    dn, dj = np.diag(cov_naive), np.diag(cov)
    D = np.sqrt(np.maximum(1.0, dn / np.maximum(dj, 1e-300)))
    return cov * np.outer(D, D), cov_naive, S / s2, s2, B


def lock(info: np.ndarray, rel_std: float, lock_std: float):
    """Prior precision that holds the directions the data leave wider than ``rel_std`` (in
    scaled coordinates) at their nominal values (``_lm.lock_precision``)."""
    return _lm.lock_precision(info, info.shape[0], rel_std, lock_std)
