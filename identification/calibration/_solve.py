"""Levenberg-Marquardt for the calibration windows, and the block-jackknife covariance.

Unknowns: the global parameters ``z`` (scaled coordinates, ``_model``) and each window's
start pose of the kinematic centre (3 per window, free, so a capture outlier at a window's
start costs one residual, not the window). The Gauss-Newton system is the arrow of
``identification._lm``: its ``normal_equations``, ``schur_solve`` and ``predicted_decrease``
solve it here too; the Jacobian is ``jax.jvp`` along the P + 3 unit directions, ``vmap``-ed
over windows, chunk by chunk of windows (shape buckets: below).

Uncertainty: residuals are correlated in time (capture noise is white, but model error and
slip are not), so the covariance is a delete-one-block jackknife over contiguous time blocks
of windows (one Gauss-Newton step from the solution without each block, the CR3 form), never
below the white-noise Gauss-Newton one on the diagonal.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax.internal import cached_jit

from .. import _lm
from .._solver import pick_chunk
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


# Shape buckets: every program below sees one chunk of windows, and the windows are
# padded to a whole number of chunks (a padding window has zero weights: zero residuals and
# Jacobian, an identity H_ll, exact zeros in every sum). The iteration's global blocks are sums
# over windows, accumulated chunk by chunk (``identification._lm``'s chunk functions), so a log
# of another duration runs the programs an earlier one compiled. Traces are kept on disk when
# the command-line program turns its cache on (``cached_jit``); ``choose_chunk`` asks it.


if hasattr(jax.export, "register_namedtuple_serialization"):  # traces kept on disk name it
    jax.export.register_namedtuple_serialization(Window, serialized_name="identification.calibration.Window")


def _add(a, b):
    return jax.tree.map(jnp.add, a, b)


@cached_jit
def _chunk_ne(z, X, win: Window, nominal, sigma, pad, acc):
    """One chunk's data-only Gauss-Newton blocks: global ones added to ``acc``, window ones."""
    r, J = _linearize(z, X, win, nominal, sigma)
    glob, local = _lm.chunk_normal_equations(r, J, pad, z.shape[0])
    return _add(acc, glob), local


@cached_jit
def _chunk_reduce(local, lam, acc):
    """One chunk's part of the Schur complement (added to ``acc``) and its window solves."""
    red, aux = _lm.chunk_schur(local, lam)
    return _add(acc, red), aux


@cached_jit
def _global_step(z, glob, red, lam, prior_prec, z_prior):
    """The damped global step and the trial point."""
    dz, _ = _lm.global_step(z, glob, red, lam, prior_prec, z_prior)
    return z + dz, dz


@cached_jit
def _chunk_back(aux, local, dz, X):
    """One chunk's trial start poses (back-substitution)."""
    return _lm.chunk_back(aux, local, dz, X)[0]


@cached_jit
def _chunk_rr(z, X, win: Window, nominal, sigma, acc):
    """``acc`` plus the sum of one chunk's squared residuals."""
    return acc + jnp.sum(_residuals(z, X, win, nominal, sigma) ** 2)


@cached_jit
def _accept(z, glob, z_t, rr_t, prior_prec, z_prior):
    """(costs at the iterate and at the trial point, step accepted, converged)."""
    c = _lm.total_cost(z, glob, prior_prec, z_prior)
    d = z_t - z_prior
    c_new = 0.5 * (rr_t + d @ prior_prec @ d)
    ok = jnp.isfinite(c_new) & (c_new < c)
    small = ok & (c - c_new < 1e-10 * c + 1e-300)
    return c, c_new, ok, small


@cached_jit
def _start_chunk(z, win: Window, nominal):
    """One chunk's start poses from the ground truth at each window's first instant."""
    return jax.vmap(start_state, in_axes=(None, 0, None))(z, win, nominal)


_linearize_chunk = cached_jit(_linearize)
_residuals_chunk = cached_jit(_residuals)

# chunk sizes and their reuse: identify's (SIZES, MAX_CHUNKS, MAX_PADDING of _solver)
_USED: set[tuple] = set()  # (L, G, x64, chunk) run in this process


def _ne_shapes(C: int, L: int, G: int, P: int) -> tuple:
    f = lambda *shape: jax.ShapeDtypeStruct(shape, np.float64)  # noqa: E731
    win = Window(f(C, L, 4), f(C, L + 1), f(C, G, 3), f(C, 4, G))
    return f(P), f(C, NX), win, f(2), f(2), f(C), (f(P, P), f(P), f())


def choose_chunk(W: int, L: int, G: int, P: int) -> int:
    """Windows per chunk for ``W`` windows of ``L`` samples and ``G`` capture samples with ``P``
    parameters: the smallest size of `SIZES` that holds them all in one chunk if its
    programs were compiled before (in this process, or traced in the command-line program's
    cache), else an earlier calibration's size that cuts them into at most `MAX_CHUNKS`
    chunks with at most `MAX_PADDING` times the windows, else the one-chunk size."""
    x64 = bool(jax.config.jax_enable_x64)

    def known(C: int) -> bool:
        return (L, G, x64, C) in _USED or (x64 and _chunk_ne.stored(*_ne_shapes(C, L, G, P)))

    return pick_chunk(W, known)


class Chunked(NamedTuple):
    """Windows on the device, one `Window` (and padding flags) per chunk."""

    wins: tuple
    pads: tuple
    size: int


def chunked(win: Window, pad, size: int) -> Chunked:
    """Split padded windows (a whole number of chunks of ``size``) into device chunks."""
    win = jax.tree.map(np.asarray, win)
    pad = np.asarray(pad)
    W = pad.shape[0]
    if W % size:
        raise ValueError(f"{W} windows are not a whole number of chunks of {size}")
    _USED.add((win.dph.shape[1], win.gt.shape[2], bool(jax.config.jax_enable_x64), size))
    cut = lambda a, i: jax.device_put(a[i:i + size])  # noqa: E731
    return Chunked(tuple(jax.tree.map(lambda a, i=i: cut(a, i), win) for i in range(0, W, size)),
                   tuple(cut(pad, i) for i in range(0, W, size)), size)


def _split(X, size: int) -> list:
    X = np.asarray(X)
    return [jax.device_put(X[i:i + size]) for i in range(0, X.shape[0], size)]


def _cat(parts) -> np.ndarray:
    return np.concatenate([np.asarray(a) for a in parts])


def start_states(z, ch: Chunked, nominal) -> np.ndarray:
    """Every window's start pose from the ground truth at its first instant, (W, 3)."""
    return _cat(_start_chunk(z, w, nominal) for w in ch.wins)


def residuals(z, X, ch: Chunked, nominal, sigma) -> np.ndarray:
    """Weighted residuals of every window, (W, 3 G)."""
    return _cat(_residuals_chunk(z, x, w, nominal, sigma) for x, w in zip(_split(X, ch.size), ch.wins,
                                                                          strict=True))


def linearize(z, X, ch: Chunked, nominal, sigma) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (W, n) and Jacobian (W, n, P + 3) of every window."""
    parts = [_linearize_chunk(z, x, w, nominal, sigma)
             for x, w in zip(_split(X, ch.size), ch.wins, strict=True)]
    return _cat(r for r, _ in parts), _cat(J for _, J in parts)


def _blocks(z, Xs, ch: Chunked, nominal, sigma):
    P = z.shape[0]
    acc = jax.device_put((np.zeros((P, P)), np.zeros(P), np.zeros(())))
    local = []
    for x, w, pd in zip(Xs, ch.wins, ch.pads, strict=True):
        acc, loc = _chunk_ne(z, x, w, nominal, sigma, pd, acc)
        local.append(loc)
    return acc, local


def solve(z, X, ch: Chunked, nominal, sigma, prior: Prior, max_iter: int = 50):
    """Levenberg-Marquardt from (z, X) over the chunks. Returns (z, X, cost, iterations).

    Each iteration: the damped Schur step from the blocks at the iterate, the cost at the trial
    point, accepted if lower (damping / 3, else x 4, within [1e-12, 1e12]); it stops when the
    cost decreases by less than 1e-10 of itself, at the damping's upper bound or after
    ``max_iter`` iterations.
    """
    z = jnp.asarray(z)  # a transfer (no program)
    dtype = z.dtype
    Xs = _split(X, ch.size)
    prior_prec, z_prior = jnp.asarray(prior.prior_prec, dtype), jnp.asarray(prior.z_prior, dtype)
    P = z.shape[0]
    red0 = jax.device_put((np.zeros((P, P), dtype), np.zeros(P, dtype)))
    rr0 = jax.device_put(np.zeros((), dtype))
    glob, local = _blocks(z, Xs, ch, nominal, sigma)
    lam, it, c = 1e-3, 0, None
    while it < max_iter:
        lam_a = jax.device_put(np.asarray(lam, dtype))
        red, aux = red0, []
        for loc in local:
            red, a = _chunk_reduce(loc, lam_a, red)
            aux.append(a)
        z_t, dz = _global_step(z, glob, red, lam_a, prior_prec, z_prior)
        X_t = [_chunk_back(a, loc, dz, x) for a, loc, x in zip(aux, local, Xs, strict=True)]
        rr = rr0
        for x, w in zip(X_t, ch.wins, strict=True):
            rr = _chunk_rr(z_t, x, w, nominal, sigma, rr)
        c_old, c_new, ok, small = (np.asarray(v) for v in _accept(z, glob, z_t, rr, prior_prec, z_prior))
        it += 1
        if ok:
            z, Xs, c = z_t, X_t, float(c_new)
            glob, local = _blocks(z, Xs, ch, nominal, sigma)
        else:
            c = float(c_old)
        lam = min(max(lam / 3.0 if ok else lam * 4.0, 1e-12), 1e12)
        if small or lam >= 1e12:
            break
    return z, _cat(Xs), c, it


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
