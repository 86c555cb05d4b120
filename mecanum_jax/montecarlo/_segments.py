"""A study's rollouts in segments of :data:`SEGMENT` steps (shape buckets, issue 17 part 2).

:func:`~mecanum_jax.montecarlo.rollout` compiles one program per number of steps, so a study of
another duration compiled again. :func:`rollout_segments` runs the same time loop in calls of
:data:`SEGMENT` steps each, carrying the state and the running reductions from call to call in
the internal layout: every call has the same shapes, and a study of any duration runs the
programs an earlier one compiled. Each call sees the global step index, so every stage time,
table row and reduction is computed with the same operations, in the same order, as one
``rollout`` over all the steps; in the last call the steps past the end leave the state, the
step index and the reductions as they are (``where``), so they change no result. The poses of
the kept robots are saved at every step and decimated on the host to ``path_every``.

Used by :func:`~mecanum_jax.montecarlo.run_study` (not by ``rollout``, whose programs stay
keyed by its ``n_steps``); a batch in several cache tiles, or a ``mean`` summary, runs as one
``rollout`` (:func:`segmentable`).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from mecanum_jax import forward_kinematics, inverse_kinematics
from mecanum_jax.internal import combine, explicit_step

from . import _tiling as tl
from ._controller import TimeSplit
from ._options import Execution
from ._rollout import (
    RolloutResult,
    _freeze,
    _prepare,
    _rows_at,
    _step_fns,
    _summary_fns,
    _thaw,
    _torque_fn,
    rollout,
)
from ._statistics import DIVERGED, OK
from ._summaries import reduce_init

SEGMENT = 1024  # steps per call: a study of any duration runs the same programs
_STATIC = ("static", "p_axes", "d_axes", "model", "integrator", "kind", "summaries", "n_paths",
           "fast_trig", "split")


def segmentable(summaries, n_tiles: int) -> bool:
    """Whether :func:`rollout_segments` runs this batch (one cache tile, no ``mean`` summary)."""
    return n_tiles == 1 and all(s.reduce != "mean" for s in summaries)


def _start_impl(p, state0, *, p_axes, model, summaries):
    """The internal layout of the first state (projected for the rolling model, as simulate)
    and the neutral reductions."""
    ps = jax.tree.map(lambda x, a: tl.to_soa(x, a == 0), p, _thaw(p_axes))
    y0 = jax.tree.map(lambda x: tl.to_soa(x, True), state0)
    if model == "rolling":
        y0 = dataclasses.replace(y0, dphi=inverse_kinematics(ps, forward_kinematics(ps, y0.dphi)))
    like = jnp.zeros_like(y0.x_S)
    return y0, (like, tuple(reduce_init(s.reduce, like) for s in summaries))


def _segment_impl(p, y0, acc0, dyn, dt, t0, sharp, max_rate, n0, n_end, *, static, p_axes, d_axes,
                  model, integrator, kind, summaries, n_paths, fast_trig, split):
    """Steps ``n0 .. min(n0 + SEGMENT, n_end) - 1`` from ``y0`` with the reductions ``acc0``.

    Returns the state and reductions after them (to carry on), the poses of the kept robots at
    every instant of the segment, and the result as if the rollout ended there (the last
    instant observed, as ``rollout`` does).
    """
    dtype = dt.dtype
    p_axes, d_axes = _thaw(p_axes), _thaw(d_axes)
    smoothing = "sign" if kind == "sign" else sharp
    ps = jax.tree.map(lambda x, a: tl.to_soa(x, a == 0), p, p_axes)
    S = SEGMENT
    s_split = tuple(isinstance(s.fn, TimeSplit) for s in summaries)
    tables = None
    if split == "table" or any(s_split):  # the rows of the segment's half-steps, global index
        t_half = t0 + (0.5 * (2 * n0 + jnp.arange(2 * S + 3)).astype(dtype)) * dt
        tau_table = jax.vmap(combine(dyn, static)[0].time_table)(t_half) if split == "table" else None
        tables = (tau_table, tuple(jax.vmap(s.fn.time_table)(t_half) if ok else None
                                   for s, ok in zip(summaries, s_split, strict=True)))
    torque = _torque_fn(dyn, static, d_axes, False, dtype, split)
    s_fns = _summary_fns(summaries, s_split)

    rates, observe = _step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig, dtype,
                               t0, dt)

    keep = lambda live, new, old: jax.tree.map(lambda a, b: jnp.where(live, a, b), new, old)  # noqa: E731

    def one_step(carry, _):
        y, n, rows, acc = carry
        y1, tau_n = explicit_step(rates, y, (n, rows), dt, integrator)
        acc1 = observe(acc, y, (n, rows), tau_n)
        live = n < n_end  # past the end: nothing moves
        n1 = jnp.where(live, n + 1, n)
        rows1 = None if tables is None else _rows_at(tables, n1 - n0)
        return (keep(live, y1, y), n1, rows1, keep(live, acc1, acc)), None

    pose = lambda y: jnp.stack([y.x_S[:n_paths], y.y_S[:n_paths], y.beta[:n_paths]], -1)  # noqa: E731
    rows0 = None if tables is None else _rows_at(tables, jnp.zeros((), jnp.int32))
    carry0 = (y0, n0, rows0, acc0)
    if n_paths:

        def saved(carry, _):
            return one_step(carry, None)[0], pose(carry[0])

        carry, paths = lax.scan(saved, carry0, None, length=S)
        paths = jnp.concatenate([paths, pose(carry[0])[None]], axis=0)
    else:
        carry, _ = lax.scan(one_step, carry0, None, length=S)
        paths = jnp.zeros((0, 0, 3), dtype)
    y_end, n_last, rows_end, acc = carry
    _, tau_end = rates(y_end, (n_last, rows_end), 0.0)
    peak, sums = observe(acc, y_end, (n_last, rows_end), tau_end)  # the last instant
    out = {s.name: a for s, a in zip(summaries, sums, strict=True)}
    finite = jnp.isfinite(peak)
    for leaf in jax.tree.leaves(y_end):
        finite = finite & jnp.all(jnp.isfinite(leaf).reshape(-1, leaf.shape[-1]), axis=0)
    status = jnp.where(finite & (peak <= max_rate), OK, DIVERGED).astype(jnp.int32)
    final = jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), y_end)
    return (y_end, acc), paths, (final, out, status, peak)


_start_jit = jax.jit(_start_impl, static_argnames=("p_axes", "model", "summaries"))
_segment_jit = jax.jit(_segment_impl, static_argnames=_STATIC)


def rollout_segments(p, state0, tau, dt, n_steps: int, *, n_robots: int, model: str, integrator: str,
                     smoothing, summaries, n_paths: int, path_every: int, max_wheel_rate: float,
                     t0=0.0) -> RolloutResult:
    """:func:`~mecanum_jax.montecarlo.rollout` of a study's chunk (the options it uses), in
    segments of :data:`SEGMENT` steps; the same result (module docstring).

    Falls back to one ``rollout`` where the batch is not :func:`segmentable` or one process
    drives several hosts.
    """
    from ._options import SavePaths

    b = n_robots
    execution = Execution()
    prep = _prepare(p, state0, tau, None, b, SEGMENT, smoothing, False, execution, execution.tile)
    n_paths = min(n_paths, b)
    if not segmentable(summaries, prep.n_tiles) or jax.process_count() > 1:
        return rollout(p, state0, tau, dt, n_steps, n_robots=b, model=model, integrator=integrator,
                       smoothing=smoothing, summaries=summaries, save=SavePaths(n_paths, path_every),
                       max_wheel_rate=max_wheel_rate, execution=execution, t0=t0)
    dtype = prep.dtype
    split = prep.split  # "table" for a shared split torque (2 SEGMENT + 3 <= MAX_TABLE_ROWS)
    p_axes = _freeze(prep.p_axes)
    y, acc = _start_jit(prep.p, prep.state0, p_axes=p_axes, model=model, summaries=tuple(summaries))
    args = (jnp.asarray(dt, dtype), jnp.asarray(t0, dtype), prep.sharp, jnp.asarray(max_wheel_rate, dtype))
    n_end = jnp.asarray(n_steps, jnp.int32)
    saved = []
    for k in range(math.ceil(n_steps / SEGMENT)):
        n0 = k * SEGMENT
        (y, acc), paths, result = _segment_jit(
            prep.p, y, acc, prep.dyn, *args, jnp.asarray(n0, jnp.int32), n_end,
            static=prep.static, p_axes=p_axes, d_axes=_freeze(prep.d_axes), model=model,
            integrator=integrator, kind=prep.kind, summaries=tuple(summaries), n_paths=n_paths,
            fast_trig=bool(execution.fast_trig), split=split)
        if n_paths:  # instants n0 .. n0 + SEGMENT: those on the decimated grid, up to the end
            paths = np.asarray(paths)
            j = np.arange(n0, n0 + SEGMENT + (k == math.ceil(n_steps / SEGMENT) - 1))
            sel = (j % path_every == 0) & (j <= n_steps)
            saved.append(paths[: len(j)][sel])
    final, out, status, peak = result
    if n_paths:
        paths = np.concatenate(saved, axis=0)
        t_paths = (np.asarray(t0, dtype) + np.asarray(dt, dtype)
                   * (path_every * np.arange(paths.shape[0])).astype(dtype)).astype(dtype)
    else:
        paths, t_paths = np.zeros((0, 0, 3), dtype), np.zeros((0,), dtype)
    cut = lambda x: x[:b]  # noqa: E731  (padding robots)
    return RolloutResult(jax.tree.map(cut, final), {k: cut(v) for k, v in out.items()}, cut(status),
                         cut(peak), t_paths, paths)
