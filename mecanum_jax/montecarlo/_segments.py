"""A study's rollouts in segments of `SEGMENT` steps (shape buckets).

[`rollout`][mecanum_jax.montecarlo.rollout] compiles one program per number of steps, so a study of
another duration compiled again. `rollout_segments` runs the same time loop in calls of
`SEGMENT` steps each, carrying the state and the running reductions from call to call in
the internal layout: every call has the same shapes, and a study of any duration runs the
programs an earlier one compiled. Each call sees the global step index, so every stage time,
table row and reduction is computed with the same operations, in the same order, as one
``rollout`` over all the steps. The steps run in blocks from one saved instant (a multiple of
``path_every``, a traced argument: it depends on the duration) to the next, each block a
``while_loop`` that stops at the segment's or the study's end: no step past the end is taken,
so nothing is masked, and the kept robots' poses are written to the segment's buffer only at the
saved instants (earlier: a pose output and a ``where`` on the whole state at every step cost
1.3x the run time of one ``rollout``; benchmarks/RESULTS.md).

Used by [`run_study`][mecanum_jax.montecarlo.run_study] (not by ``rollout``, whose programs stay
keyed by its ``n_steps``); a batch in several cache tiles, or a ``mean`` summary, runs as one
``rollout`` (`segmentable`).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.sharding import NamedSharding
from jax.sharding import PartitionSpec as P

from mecanum_jax import Model, OptionError, model_of
from mecanum_jax.internal import combine, explicit_step

from ._controller import TimeSplit
from ._engine import (
    freeze,
    outcome,
    params_layout,
    prepare,
    rows_at,
    start_layout,
    step_fns,
    summary_fns,
    thaw,
    torque_fn,
)
from ._options import Execution, SavePaths
from ._rollout import RolloutResult, rollout
from ._summaries import reduce_init

SEGMENT = 1024  # steps per call: a study of any duration runs the same programs
_STATIC = ("static", "p_axes", "d_axes", "model", "integrator", "kind", "summaries", "n_paths",
           "fast_trig", "split")


def segmentable(summaries, n_tiles: int) -> bool:
    """Whether `rollout_segments` runs this batch (one cache tile, no ``mean`` summary)."""
    return n_tiles == 1 and all(s.reduce != "mean" for s in summaries)


def _start_impl(p, state0, *, p_axes, model, summaries):
    """The internal layout of the first state (the model's rates, as simulate starts) and the
    neutral reductions."""
    y0 = start_layout(params_layout(p, thaw(p_axes)), state0, model)
    like = jnp.zeros_like(y0.x_S)
    return y0, (like, tuple(reduce_init(s.reduce, like) for s in summaries))


def _segment_impl(p, y0, acc0, dyn, dt, t0, sharp, max_rate, n0, n_end, every, *, static, p_axes,
                  d_axes, model, integrator, kind, summaries, n_paths, fast_trig, split):
    """Steps ``n0 .. min(n0 + SEGMENT, n_end) - 1`` from ``y0`` with the reductions ``acc0``.

    Returns the state and reductions after them (to carry on), the poses of the kept robots at
    the instants of the segment that are multiples of ``every`` (the first ``count`` rows of a
    ``(SEGMENT, n_paths, 3)`` buffer) and ``count``, and the result as if the rollout ended
    there (the last instant observed, as ``rollout`` does).
    """
    dtype = dt.dtype
    p_axes, d_axes = thaw(p_axes), thaw(d_axes)
    smoothing = "sign" if kind == "sign" else sharp
    ps = params_layout(p, p_axes)
    S = SEGMENT
    s_split = tuple(isinstance(s.fn, TimeSplit) for s in summaries)
    tables = None
    if split == "table" or any(s_split):  # the rows of the segment's half-steps, global index
        t_half = t0 + (0.5 * (2 * n0 + jnp.arange(2 * S + 3)).astype(dtype)) * dt
        tau_table = jax.vmap(combine(dyn, static)[0].time_table)(t_half) if split == "table" else None
        tables = (tau_table, tuple(jax.vmap(s.fn.time_table)(t_half) if ok else None
                                   for s, ok in zip(summaries, s_split, strict=True)))
    torque = torque_fn(dyn, static, d_axes, False, dtype, split)
    s_fns = summary_fns(summaries, s_split)

    rates, observe = step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig, dtype,
                               t0, dt)

    def one_step(carry):
        y, n, rows, acc = carry
        y1, tau_n = explicit_step(rates, y, (n, rows), dt, integrator, static_c=True)  # rows by c
        acc = observe(acc, y, (n, rows), tau_n)
        return y1, n + 1, None if tables is None else rows_at(tables, n + 1 - n0), acc

    # No step past the end is taken (the loops stop there: nothing to mask), and the poses are
    # taken only at the saved instants: blocks of steps from one multiple of ``every`` to the
    # next (the first and last block of a segment cut at its ends).
    seg_end = jnp.minimum(n0 + S, n_end)
    pose = lambda y: jnp.stack([y.x_S[:n_paths], y.y_S[:n_paths], y.beta[:n_paths]], -1)  # noqa: E731

    def block(state):
        carry, buf, count = state
        n = carry[1]
        if n_paths:  # written at row count; kept (count + 1) only at a saved instant
            buf = lax.dynamic_update_slice_in_dim(buf, pose(carry[0])[None], count, axis=0)
            count = count + (n % every == 0).astype(jnp.int32)
        stop = jnp.minimum((n // every + 1) * every, seg_end)
        carry = lax.while_loop(lambda c: c[1] < stop, one_step, carry)
        return carry, buf, count

    rows0 = None if tables is None else rows_at(tables, jnp.zeros((), jnp.int32))
    buf0 = jnp.zeros((S if n_paths else 0, n_paths, 3), dtype)
    state = (y0, n0, rows0, acc0), buf0, jnp.zeros((), jnp.int32)
    carry, paths, count = lax.while_loop(lambda st: st[0][1] < seg_end, block, state)
    y_end, n_last, rows_end, acc = carry
    _, tau_end = rates(y_end, (n_last, rows_end), 0.0)
    peak, sums = observe(acc, y_end, (n_last, rows_end), tau_end)  # the last instant
    out = {s.name: a for s, a in zip(summaries, sums, strict=True)}
    final, status = outcome(y_end, peak, max_rate)
    return (y_end, acc), (paths, count), (final, out, status, peak)


_start_jit = jax.jit(_start_impl, static_argnames=("p_axes", "model", "summaries"))
_segment_jit = jax.jit(_segment_impl, static_argnames=_STATIC)


def _committed(tree, like):
    """Every leaf of ``tree`` on the devices of the sharding ``like``, once: a leaf already
    split over them as it is, the others replicated.

    With several devices, the segments' inputs then keep one sharding from call to call, and a
    call does not move the shared leaves and scalars to the devices again (about 5 ms a call).
    The neutral reductions are constants, which XLA leaves replicated: they are split as the
    state (`rollout_segments`), or the first call would compile a program of its own.
    """
    if len(like.device_set) == 1:
        return tree
    leaves, treedef = jax.tree.flatten(tree)
    move = [i for i, x in enumerate(leaves) if not (isinstance(getattr(x, "sharding", None), NamedSharding)
                                                    and x.sharding.mesh == like.mesh)]
    moved = jax.device_put([leaves[i] for i in move], NamedSharding(like.mesh, P()))  # one transfer
    for i, x in zip(move, moved, strict=True):
        leaves[i] = x
    return jax.tree.unflatten(treedef, leaves)


def rollout_segments(p, state0, tau, dt, n_steps: int, *, n_robots: int, model: str | Model, integrator: str,
                     smoothing, summaries, n_paths: int, path_every: int, max_wheel_rate: float,
                     t0=0.0) -> RolloutResult:
    """[`rollout`][mecanum_jax.montecarlo.rollout] of a study's chunk (the options it uses), in
    segments of `SEGMENT` steps; the same result (module docstring).

    Falls back to one ``rollout`` where the batch is not `segmentable` or one process
    drives several hosts.

    Raises:
        OptionError: ``path_every`` does not divide ``n_steps`` (with poses to save).
    """
    b = n_robots
    if n_paths and n_steps % path_every:
        raise OptionError("save.every", path_every, f"must divide n_steps ({n_steps})")
    execution = Execution()
    model = model_of(model)
    prep = prepare(p, state0, tau, None, b, SEGMENT, smoothing, False, execution, execution.tile)
    n_paths = min(n_paths, b)
    if not segmentable(summaries, prep.n_tiles) or jax.process_count() > 1:
        return rollout(p, state0, tau, dt, n_steps, n_robots=b, model=model, integrator=integrator,
                       smoothing=smoothing, summaries=summaries, save=SavePaths(n_paths, path_every),
                       max_wheel_rate=max_wheel_rate, execution=execution, t0=t0)
    dtype = prep.dtype
    split = prep.split  # "table" for a shared split torque (2 SEGMENT + 3 <= MAX_TABLE_ROWS)
    p_axes = freeze(prep.p_axes)
    y, acc = _start_jit(prep.p, prep.state0, p_axes=p_axes, model=model, summaries=tuple(summaries))
    args = (jnp.asarray(dt, dtype), jnp.asarray(t0, dtype), prep.sharp, jnp.asarray(max_wheel_rate, dtype))
    n0s = [jnp.asarray(k * SEGMENT, jnp.int32) for k in range(math.ceil(n_steps / SEGMENT))]
    # no poses to keep: blocks of a whole segment
    ends = (jnp.asarray(n_steps, jnp.int32), jnp.asarray(path_every if n_paths else SEGMENT, jnp.int32))
    p_seg, dyn, args, n0s, ends = _committed((prep.p, prep.dyn, args, n0s, ends), y.x_S.sharding)
    if len(y.x_S.sharding.device_set) > 1:  # the neutral reductions split as the state
        acc = jax.device_put(acc, y.x_S.sharding)
    saved = []
    for k in range(math.ceil(n_steps / SEGMENT)):
        (y, acc), (paths, count), result = _segment_jit(
            p_seg, y, acc, dyn, *args, n0s[k], *ends,
            static=prep.static, p_axes=p_axes, d_axes=freeze(prep.d_axes), model=model,
            integrator=integrator, kind=prep.kind, summaries=tuple(summaries), n_paths=n_paths,
            fast_trig=bool(execution.fast_trig), split=split)
        saved.append((paths, count))  # read after the loop: the calls are dispatched back to back
    final, out, status, peak = result
    if n_paths:  # the segments' instants on the decimated grid, and the last one (n_steps is a
        # multiple of path_every): the final state
        saved = [np.asarray(paths)[: int(count)] for paths, count in saved]
        saved.append(np.stack([np.asarray(final.x_S)[:n_paths], np.asarray(final.y_S)[:n_paths],
                               np.asarray(final.beta)[:n_paths]], -1)[None])
        paths = np.concatenate(saved, axis=0)
        t_paths = (np.asarray(t0, dtype) + np.asarray(dt, dtype)
                   * (path_every * np.arange(paths.shape[0])).astype(dtype)).astype(dtype)
    else:
        paths, t_paths = np.zeros((0, 0, 3), dtype), np.zeros((0,), dtype)
    cut = lambda x: x[:b]  # noqa: E731  (padding robots)
    return RolloutResult(jax.tree.map(cut, final), {k: cut(v) for k, v in out.items()}, cut(status),
                         cut(peak), t_paths, paths)
