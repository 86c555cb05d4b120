"""Levenberg-Marquardt on the multiple-shooting problem, with the exact forward-mode Jacobian.

Unknowns: the global parameters ``z`` (P,) and each window's start state ``x0_w`` (nx,).
Window w's residuals depend on ``z`` and ``x0_w`` only, so the Gauss-Newton matrix is an
arrow: ``[[H_gg, H_gl_w], [H_lg_w, H_ll_w]]``. The step eliminates the window states by the
Schur complement (``S = H_gg - sum_w H_gl_w H_ll_w^-1 H_lg_w``), costing O(W) small solves
instead of one dense (P + W nx) system. The Jacobian of each window is ``jax.jvp`` pushed along
the P + nx unit directions (forward mode: few parameters, long simulations), ``vmap``-ed over
windows. A weak Gaussian prior on ``z`` (std ``PRIOR_LOG_STD`` in log coordinates, centred on
the start) keeps directions the log does not determine where they started.

Kernels here are pure; `identification._solver` jits them once per fit structure.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._model import Spec, window_residual

PRIOR_LOG_STD = 10.0  # e^10: a prior that no log with information about a direction notices
LOCK_STD = 1e-3  # std (log coordinates) of the lock on directions the log does not determine
LOCK_REL_STD = 0.1  # lock directions known to worse than 10% at the start (looser than the
# 25% of "identified", so a direction near that line cannot drift into looking determined)
MARQUARDT_FLOOR = 1e-12  # relative floor of the damping diagonal (a zero column stays solvable)


class Problem(NamedTuple):
    """Data and constants of one group of windows (arrays; vmap over a leading group axis).

    y, tau: (W, L, 4); weight: (W, L); pad: (W,) 1 for padding windows (no data);
    refs: (P,); fixed: (F,); geo: (5,) R, r, sx, sy, g; z_prior: (P,);
    prior_prec: (P, P) precision of the prior on z (the weak prior plus any lock on directions
    the log does not determine); dt, sharp: ().
    """

    y: jax.Array
    tau: jax.Array
    weight: jax.Array
    pad: jax.Array
    refs: jax.Array
    fixed: jax.Array
    geo: jax.Array
    z_prior: jax.Array
    prior_prec: jax.Array
    dt: jax.Array
    sharp: jax.Array


def _window_fn(pr: Problem, spec: Spec):
    P = len(spec.names)

    def res(zx, y, tau, weight):
        return window_residual(zx[:P], zx[P:], y, tau, weight, pr.refs, pr.fixed, pr.geo,
                               pr.dt, pr.sharp, spec)

    return res


def residuals(z, X0, pr: Problem, spec: Spec):
    """Weighted residuals (W, 4L) at (z, X0)."""
    res = _window_fn(pr, spec)
    zx = jnp.concatenate([jnp.broadcast_to(z, (X0.shape[0], z.shape[0])), X0], axis=1)
    return jax.vmap(res)(zx, pr.y, pr.tau, pr.weight)


def cost(z, X0, pr: Problem, spec: Spec):
    """Half the sum of squared residuals plus the prior term."""
    r = residuals(z, X0, pr, spec)
    d = z - pr.z_prior
    return 0.5 * (jnp.sum(r**2) + d @ pr.prior_prec @ d)


def linearize(z, X0, pr: Problem, spec: Spec):
    """Residuals (W, n) and Jacobian (W, n, P + nx) of every window (forward mode)."""
    res = _window_fn(pr, spec)

    def one(zx, y, tau, weight):
        f = lambda v: res(v, y, tau, weight)  # noqa: E731
        basis = jnp.eye(zx.shape[0], dtype=zx.dtype)
        r, J = jax.vmap(lambda e: jax.jvp(f, (zx,), (e,)), out_axes=(None, 1))(basis)
        return r, J

    zx = jnp.concatenate([jnp.broadcast_to(z, (X0.shape[0], z.shape[0])), X0], axis=1)
    return jax.vmap(one)(zx, pr.y, pr.tau, pr.weight)


class Normal(NamedTuple):
    """Blocks of the Gauss-Newton system (prior included in the global block)."""

    Hgg: jax.Array  # (P, P)
    Hgl: jax.Array  # (W, P, nx)
    Hll: jax.Array  # (W, nx, nx)
    bg: jax.Array  # (P,)
    bl: jax.Array  # (W, nx)
    cost: jax.Array  # ()


# traced programs that take or return these are serialised (mecanum_jax/_trace_cache.py; a JAX
# without this registration leaves those programs to plain jit)
if hasattr(jax.export, "register_namedtuple_serialization"):
    jax.export.register_namedtuple_serialization(Problem, serialized_name="identification.Problem")
    jax.export.register_namedtuple_serialization(Normal, serialized_name="identification.Normal")


def normal_equations(z, r, J, pr: Problem, P: int) -> Normal:
    """Gauss-Newton blocks from residuals and Jacobian."""
    Jg, Jl = J[..., :P], J[..., P:]
    Hgg = jnp.einsum("wnp,wnq->pq", Jg, Jg) + pr.prior_prec
    Hgl = jnp.einsum("wnp,wnq->wpq", Jg, Jl)
    nx = Jl.shape[-1]
    Hll = jnp.einsum("wnp,wnq->wpq", Jl, Jl) + pr.pad[:, None, None] * jnp.eye(nx, dtype=J.dtype)
    d = z - pr.z_prior
    bg = jnp.einsum("wnp,wn->p", Jg, r) + pr.prior_prec @ d
    bl = jnp.einsum("wnp,wn->wp", Jl, r)
    c = 0.5 * (jnp.sum(r**2) + d @ pr.prior_prec @ d)
    return Normal(Hgg, Hgl, Hll, bg, bl, c)


def _damp(H, lam):
    d = jnp.diagonal(H, axis1=-2, axis2=-1)
    d = jnp.maximum(d, MARQUARDT_FLOOR * jnp.max(d, axis=-1, keepdims=True))
    return H + lam * d[..., None] * jnp.eye(H.shape[-1], dtype=H.dtype)


def schur_solve(ne: Normal, lam):
    """Damped step (dz, dX0) of the arrow system by the Schur complement."""
    Hll = _damp(ne.Hll, lam)
    Hgg = _damp(ne.Hgg, lam)
    Hlg = jnp.swapaxes(ne.Hgl, 1, 2)
    Ainv_Hlg = jnp.linalg.solve(Hll, Hlg)  # (W, nx, P)
    Ainv_bl = jnp.linalg.solve(Hll, ne.bl[..., None])[..., 0]  # (W, nx)
    S = Hgg - jnp.einsum("wpx,wxq->pq", ne.Hgl, Ainv_Hlg)
    rhs = ne.bg - jnp.einsum("wpx,wx->p", ne.Hgl, Ainv_bl)
    dz = -jnp.linalg.solve(S, rhs)
    dX = -(Ainv_bl + jnp.einsum("wxp,p->wx", Ainv_Hlg, dz))
    return dz, dX


def predicted_decrease(ne: Normal, dz, dX):
    """Decrease of the Gauss-Newton model ``-(g.d + d.H.d / 2)`` for the step."""
    g_d = ne.bg @ dz + jnp.sum(ne.bl * dX)
    Hd_g = ne.Hgg @ dz + jnp.einsum("wpx,wx->p", ne.Hgl, dX)
    Hd_l = jnp.einsum("wpx,p->wx", ne.Hgl, dz) + jnp.einsum("wxy,wy->wx", ne.Hll, dX)
    dHd = dz @ Hd_g + jnp.sum(dX * Hd_l)
    return -(g_d + 0.5 * dHd)


def lock_precision(info, P: int, rel_std: float, lock_std: float):
    """Prior precision: weak everywhere, strong along directions the information leaves with a
    relative standard deviation above ``rel_std`` (they then stay where they started instead of
    drifting with the noise to where the log coordinates make them look determined).

    NumPy in, NumPy out (runs once per fit, outside jit). Returns (precision, weak, eigvecs).
    """
    import numpy as np

    ev, V = np.linalg.eigh(0.5 * (info + info.T))
    weak = ev < 1.0 / rel_std**2
    lock = np.where(weak, 1.0 / lock_std**2, 0.0)
    return np.eye(P) / PRIOR_LOG_STD**2 + (V * lock) @ V.T, weak, V


# The same iteration in blocks of windows (``_solver`` runs it chunk by chunk, so its compiled
# programs see a fixed number of windows whatever the log's duration). Global blocks are sums
# over windows, so they add up over chunks; the window blocks stay per chunk.


def chunk_normal_equations(r, J, pad, P: int):
    """Data-only Gauss-Newton blocks of a chunk of windows (no prior).

    Returns:
        ``((Hgg, bg, rr), (Hgl, Hll, bl))``: the global blocks (sums over the chunk's windows,
        ``rr`` the sum of squared residuals) and the window blocks; a padding window
        (``pad`` 1, zero residuals and Jacobian) adds zeros and an identity ``Hll``.
    """
    Jg, Jl = J[..., :P], J[..., P:]
    nx = Jl.shape[-1]
    Hgg = jnp.einsum("wnp,wnq->pq", Jg, Jg)
    bg = jnp.einsum("wnp,wn->p", Jg, r)
    Hgl = jnp.einsum("wnp,wnq->wpq", Jg, Jl)
    Hll = jnp.einsum("wnp,wnq->wpq", Jl, Jl) + pad[:, None, None] * jnp.eye(nx, dtype=J.dtype)
    bl = jnp.einsum("wnp,wn->wp", Jl, r)
    return (Hgg, bg, jnp.sum(r**2)), (Hgl, Hll, bl)


def chunk_schur(local, lam):
    """A chunk's part of the Schur complement: ``(sum_w H_gl H_ll^-1 H_lg, sum_w H_gl H_ll^-1
    b_l)`` with damped ``H_ll``, and the per-window solves the back-substitution needs."""
    Hgl, Hll, bl = local
    Hll = _damp(Hll, lam)
    Ainv_Hlg = jnp.linalg.solve(Hll, jnp.swapaxes(Hgl, 1, 2))  # (W, nx, P)
    Ainv_bl = jnp.linalg.solve(Hll, bl[..., None])[..., 0]  # (W, nx)
    red = (jnp.einsum("wpx,wxq->pq", Hgl, Ainv_Hlg), jnp.einsum("wpx,wx->p", Hgl, Ainv_bl))
    return red, (Ainv_Hlg, Ainv_bl)


def global_step(z, glob, red, lam, prior_prec, z_prior):
    """The damped global step ``dz`` from the summed blocks, and its part of the predicted
    decrease (``-(bg.dz + dz.Hgg.dz / 2)``; the window parts follow in `chunk_back`)."""
    Hgg, bg, _ = glob
    Hgg = Hgg + prior_prec
    bg = bg + prior_prec @ (z - z_prior)
    S = _damp(Hgg, lam) - red[0]
    dz = -jnp.linalg.solve(S, bg - red[1])
    return dz, -(bg @ dz + 0.5 * dz @ Hgg @ dz)


def chunk_back(aux, local, dz, X0):
    """A chunk's window steps ``dX`` (back-substitution), its trial start states and its part
    of the predicted decrease (``-(bl.dX + dz.Hgl.dX + dX.Hll.dX / 2)``)."""
    Ainv_Hlg, Ainv_bl = aux
    Hgl, Hll, bl = local
    dX = -(Ainv_bl + jnp.einsum("wxp,p->wx", Ainv_Hlg, dz))
    part = (jnp.sum(bl * dX) + jnp.einsum("p,wpx,wx->", dz, Hgl, dX)
            + 0.5 * jnp.einsum("wx,wxy,wy->", dX, Hll, dX))
    return X0 + dX, -part


def total_cost(z, glob, prior_prec, z_prior):
    """Half the summed squared residuals plus the prior term."""
    d = z - z_prior
    return 0.5 * (glob[2] + d @ prior_prec @ d)
