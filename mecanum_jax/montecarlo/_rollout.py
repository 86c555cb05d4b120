"""Batched rollouts of many robots in the structure-of-arrays layout, optionally sharded.

[`rollout`][mecanum_jax.montecarlo.rollout] integrates n robots at once with the same kernels as
[`simulate`][mecanum_jax.simulate] (``forward_dynamics`` (3.29) or the rolling model, ``forward_kinematics``
(2.15)-(2.18), the rotation (3.31)-(3.32)), but lays the batch out as the *minor* axis: each state component is one
``(n,)`` array (``(4, n)`` for wheel quantities), which the kernels accept by broadcasting, so
XLA vectorises across robots (6-10x over an ``(n, 11)`` state; benchmarks/RESULTS.md).

Inputs and outputs use the per-robot convention of ``jax.vmap(simulate)``: the robot index
leads (``(n,)`` scalars, ``(n, 4)`` wheel quantities); the transposition to and from the
internal layout happens once, outside the time loop (``_tiling.py``). A leaf of the parameters,
the initial state or the torque arguments whose leading dimension is n is per robot; any other
leaf is shared.

A torque function or summary split into a time-only part and a state part
([`TimeSplit`][mecanum_jax.montecarlo.TimeSplit], e.g. [`ComputedTorque`][mecanum_jax.montecarlo.ComputedTorque]) has
its time-only part (the reference path and its two derivatives) tabulated once for every stage time before
the loop: it is the same for every robot.

Nothing of size ``n x n_steps`` is kept: per-robot summaries are reduced on the fly in the scan
carry, and the poses of a few robots are saved ([`SavePaths`][mecanum_jax.montecarlo.SavePaths]). With more than one JAX
device the batch is split over a 1-D mesh of all devices (``NamedSharding``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

from mecanum_jax import Model, ModelParams, OptionError, State, model_of
from mecanum_jax.internal import check_int, check_options, combine, explicit_step, is_traced

from . import _tiling as tl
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
    tabulates,
    thaw,
    torque_fn,
)
from ._options import AUTO, Execution, SavePaths, deprecated
from ._statistics import DIVERGED, LIMIT, OK
from ._summaries import Summary, reduce_init

__all__ = ["DIVERGED", "LIMIT", "OK", "RolloutResult", "rollout", "stack_params"]

class RolloutResult(NamedTuple):
    """Result of [`rollout`][mecanum_jax.montecarlo.rollout], robot index leading.

    Attributes:
        final: the [`State`][mecanum_jax.State] at ``t0 + n_steps dt`` (leaves (n, 4) and (n,)).
        summaries: ``{name: (n,) array}`` for each [`Summary`][mecanum_jax.montecarlo.Summary].
        status: (n,) int32: ``OK`` (0), ``DIVERGED`` (1: a non-finite state, or a wheel rate
            above ``max_wheel_rate``).
        peak_wheel_rate: (n,) max over time and wheels of ``|dphi|``.
        t_paths: (n_saved,) times of the saved poses.
        paths: (n_saved, save.n, 3) ``[x_S, y_S, beta]`` of robots ``0 .. save.n - 1``.
    """

    final: State
    summaries: dict
    status: Any
    peak_wheel_rate: Any
    t_paths: Any
    paths: Any


_NO_PATHS, _DEFAULT = SavePaths(), Execution()  # frozen defaults
_MOVED = {"n_paths": "save=SavePaths(n=...)", "path_every": "save=SavePaths(every=...)",
          "shard": "execution=Execution(shard=...)", "fast_trig": "execution=Execution(fast_trig=...)",
          "tile": "execution=Execution(tile=...)"}


def _n_robots(p, state0, n_robots):
    if n_robots is not None:
        return check_int("n_robots", n_robots, 1)
    if jnp.ndim(state0.x_S) == 1:
        return int(jnp.shape(state0.x_S)[0])
    if jnp.ndim(p.A) == 1:
        return int(jnp.shape(p.A)[0])
    raise OptionError("n_robots", None, "is required when neither state0 nor p is batched")


def _legacy(save, execution, old):
    """The new option objects from the deprecated keywords (``tile=-1`` meant ``"auto"``)."""
    old = deprecated("rollout", old, _MOVED)
    if "n_paths" in old or "path_every" in old:
        save = SavePaths(old.get("n_paths", save.n), old.get("path_every", save.every))
    ex = {k: old[k] for k in ("shard", "fast_trig", "tile") if k in old}
    if ex.get("tile") == -1:
        ex["tile"] = AUTO
    return save, dataclasses.replace(execution, **ex) if ex else execution


def rollout(
    p: ModelParams, state0: State, tau, dt, n_steps: int, *, n_robots: int | None = None,
    model: str | Model = "paper", integrator: str = "rk4", smoothing="paper", tau_args=None,
    batched_tau: bool = False, summaries: Sequence[Summary] = (), save: SavePaths = _NO_PATHS,
    max_wheel_rate: float = math.inf, execution: Execution = _DEFAULT, t0=0.0, **old,
) -> RolloutResult:
    """Integrate n robots in the structure-of-arrays layout; equal to ``vmap(simulate)``.

    Args:
        p: parameters; each leaf shared or per robot (leading dimension n); cast to the
            dtype of ``state0``, which sets the precision of the run.
        state0: initial [`State`][mecanum_jax.State], shared (leaves (4,), ()) or per robot ((n, 4), (n,)).
            Its dphi is projected onto the model's rates (for ``model="rolling"`` onto the range
            of J), as in simulate.
        tau: torque: a callable ``tau(t, state)`` or ``tau(t, state, tau_args)`` for ONE robot
            (vmapped over the batch; a controller closes the loop through ``state``), or a
            constant (4,) or (n, 4) array. Callables are static for jit; array leaves of a
            pytree callable are traced (per robot if their leading dimension is n).
        dt: step [s].
        n_steps: number of steps.
        n_robots: n; inferred from ``state0.x_S`` or ``p.A`` when they are batched.
        model: 'paper' or 'rolling' (or a [`Model`][mecanum_jax.Model]), as in
            [`simulate`][mecanum_jax.simulate].
        integrator: 'rk4', 'heun' or 'euler'.
        smoothing: the friction sgn approximation ([`friction_torque`][mecanum_jax.friction_torque]).
        tau_args: pytree passed to a callable tau (leaves with leading dimension n per robot).
        batched_tau: the callable already works on the internal layout (``state`` leaves
            (4, n) and (n,), returns (4, n)); it receives ``tau_args`` as given, whose leaves
            with *last* dimension n are per robot. Faster when it can use cross-robot structure
            (see ``benchmarks/throughput.py``).
        summaries: per-robot outcomes reduced in the scan carry ([`Summary`][mecanum_jax.montecarlo.Summary]).
        save: which poses to save ([`SavePaths`][mecanum_jax.montecarlo.SavePaths]; ``every`` must divide n_steps,
            default ``max(1, n_steps // 100)``).
        max_wheel_rate: a robot whose ``|dphi|`` exceeds this is marked ``DIVERGED``.
        execution: sharding, cache tiles and trigonometry ([`Execution`][mecanum_jax.montecarlo.Execution]).
        t0: start time [s].
        **old: the keywords of the previous release (``n_paths``, ``path_every``, ``shard``,
            ``fast_trig``, ``tile``), deprecated.

    Returns:
        A [`RolloutResult`][mecanum_jax.montecarlo.RolloutResult] (robot index leading).

    Raises:
        OptionError: bad options or shapes (checked before tracing).

    Examples:
        Eight robots from the same start, one torque for all (for different robots, pass
        parameters stacked with [`stack_params`][mecanum_jax.montecarlo.stack_params]):

        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> from mecanum_jax import montecarlo as mc
        >>> p = mj.ModelParams.paper()
        >>> s0 = mj.State.from_body(p, jnp.array([0.3, 0.0, 0.0]))
        >>> res = mc.rollout(p, s0, jnp.full(4, 0.02), 1e-3, 500, n_robots=8)
        >>> res.status.tolist()  # 0 is OK (STATUS_NAMES)
        [0, 0, 0, 0, 0, 0, 0, 0]
    """
    save, execution = _legacy(save, execution, old) if old else (save, execution)
    check_options(model, integrator, "zoh")
    n_steps = check_int("n_steps", n_steps, 1)
    if not is_traced(dt) and not (float(dt) > 0 and math.isfinite(float(dt))):
        raise OptionError("dt", dt, "must be finite and > 0")
    if not is_traced(max_wheel_rate) and not float(max_wheel_rate) > 0:
        raise OptionError("max_wheel_rate", max_wheel_rate, "must be > 0 (inf: no limit)")
    b = _n_robots(p, state0, n_robots)
    n_paths = min(check_int("save.n", save.n, 0), b)
    path_every = max(1, n_steps // 100) if save.every is None else check_int("save.every", save.every, 1)
    if n_paths and n_steps % path_every:
        raise OptionError("save.every", path_every, f"must divide n_steps ({n_steps})")
    tile = execution.tile
    if tile not in (AUTO, None):
        tile = check_int("execution.tile", tile, 1)
    if not callable(tau):
        shape = jnp.shape(tau)
        if shape not in ((4,), (b, 4)):
            raise OptionError("tau", f"<shape {shape}>", f"must be a callable, a (4,) or ({b}, 4) array")
    names = [s.name for s in summaries]
    if len(set(names)) != len(names):
        raise OptionError("summaries", names, "names must be unique")
    prep = prepare(p, state0, tau, tau_args, b, n_steps, smoothing, batched_tau, execution, tile)
    dtype, n_pad = prep.dtype, prep.n_pad
    out = _rollout_jit(
        prep.p, prep.state0, prep.dyn, jnp.asarray(dt, dtype), jnp.asarray(t0, dtype), prep.sharp,
        jnp.asarray(max_wheel_rate, dtype),
        static=prep.static, p_axes=freeze(prep.p_axes), d_axes=freeze(prep.d_axes), n_steps=n_steps,
        model=model_of(model), integrator=integrator, kind=prep.kind, summaries=tuple(summaries),
        n_paths=n_paths, path_every=path_every, fast_trig=bool(execution.fast_trig),
        batched_tau=batched_tau, n_tiles=prep.n_tiles, split=prep.split,
    )
    if jax.process_count() > 1:  # several hosts: every process gets the whole result
        from jax.experimental import multihost_utils

        out = multihost_utils.process_allgather(out, tiled=True)
    if n_pad:
        out = out._replace(
            final=jax.tree.map(lambda x: x[:b], out.final),
            summaries={k: v[:b] for k, v in out.summaries.items()},
            status=out.status[:b], peak_wheel_rate=out.peak_wheel_rate[:b],
        )
    return out


def _rollout_impl(p, state0, dyn, dt, t0, sharp, max_rate, *, static, p_axes, d_axes, n_steps,
                  model, integrator, kind, summaries, n_paths, path_every, fast_trig, batched_tau,
                  n_tiles, split):
    dtype = dt.dtype
    p_axes, d_axes = thaw(p_axes), thaw(d_axes)
    smoothing = "sign" if kind == "sign" else sharp
    ps = params_layout(p, p_axes)  # (n,), (4, n) or shared
    y0 = start_layout(ps, state0, model)  # the model's rates (rolling: in the range of J), as simulate
    # Time-only parts tabulated on the half-step grid, row j at t0 + (j / 2) dt (the same numbers
    # as t0 + (n + c) dt below), two rows past the end so every step has three. The rows of the
    # next step ride in the scan carry: read from the table inside the robots' kernels, XLA:CPU
    # would fuse the lookup into them and not vectorise them (benchmarks/RESULTS.md).
    tabulate = tabulates(n_steps)
    s_split = tuple(tabulate and isinstance(s.fn, TimeSplit) for s in summaries)
    tables = None
    if tabulate and (split == "table" or any(s_split)):
        t_half = t0 + (0.5 * jnp.arange(2 * n_steps + 3, dtype=dtype)) * dt
        tau_table = jax.vmap(combine(dyn, static)[0].time_table)(t_half) if split == "table" else None
        tables = (tau_table, tuple(jax.vmap(s.fn.time_table)(t_half) if ok else None
                                   for s, ok in zip(summaries, s_split, strict=True)))

    def run(ps, y0, dyn, n_local):
        """The whole time loop for one block of robots (all of them, or one tile)."""
        torque = torque_fn(dyn, static, d_axes, batched_tau, dtype, split)
        s_fns = summary_fns(summaries, s_split)

        rates, observe = step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig,
                                   dtype, t0, dt)

        def one_step(carry, _):
            y, n, rows, acc = carry
            y1, tau_n = explicit_step(rates, y, (n, rows), dt, integrator, static_c=True)  # rows by c
            acc = observe(acc, y, (n, rows), tau_n)
            return (y1, n + 1, None if tables is None else rows_at(tables, n + 1), acc), None

        n0 = jnp.zeros((), jnp.int32)
        rows0 = None if tables is None else rows_at(tables, n0)
        _, tau_first = rates(y0, (n0, rows0), 0.0)
        first = observe((jnp.zeros_like(y0.x_S), tuple(jnp.zeros_like(y0.x_S) for _ in summaries)),
                        y0, (n0, rows0), tau_first)[1]
        sums0 = tuple(reduce_init(s.reduce, a) for s, a in zip(summaries, first, strict=True))
        carry0 = (y0, n0, rows0, (jnp.zeros_like(y0.x_S), sums0))
        pose = lambda y: jnp.stack([y.x_S[:n_local], y.y_S[:n_local], y.beta[:n_local]], -1)  # noqa: E731
        if n_local:

            def saved_block(carry, _):
                out, _ = lax.scan(one_step, carry, None, length=path_every)
                return out, pose(carry[0])

            carry, paths = lax.scan(saved_block, carry0, None, length=n_steps // path_every)
            paths = jnp.concatenate([paths, pose(carry[0])[None]], axis=0)
            t_paths = t0 + dt * (path_every * jnp.arange(paths.shape[0])).astype(dtype)
        else:
            carry, _ = lax.scan(one_step, carry0, None, length=n_steps)
            paths, t_paths = jnp.zeros((0, 0, 3), dtype), jnp.zeros((0,), dtype)
        y_end, n_end, rows_end, acc = carry
        _, tau_end = rates(y_end, (n_end, rows_end), 0.0)
        peak, sums = observe(acc, y_end, (n_end, rows_end), tau_end)  # the last instant, as simulate saves it
        return y_end, peak, sums, paths, t_paths

    if n_tiles == 1:
        y_end, peak, sums, paths, t_paths = run(ps, y0, dyn, n_paths)
    else:
        n_local = tl.cdiv(n_paths, n_tiles)
        codes = (jax.tree.map(lambda a: 1 if a == 0 else -1, p_axes), jax.tree.map(lambda x: 1, y0), d_axes)
        y_end, peak, sums, paths, t_paths = tl.tile_map(
            lambda ps_, y0_, d_: run(ps_, y0_, d_, n_local), (ps, y0, dyn), codes, n_tiles)
        if n_paths:  # (n_tiles, n_saved, n_local, 3) -> robots j * n_tiles + i, in order
            paths = jnp.moveaxis(paths, 0, 2).reshape(paths.shape[1], -1, 3)[:, :n_paths]
        t_paths = t_paths[0]

    out = {s.name: a / (n_steps + 1) if s.reduce == "mean" else a
           for s, a in zip(summaries, sums, strict=True)}
    final, status = outcome(y_end, peak, max_rate)
    return RolloutResult(final, out, status, peak, t_paths, paths)


_rollout_jit = jax.jit(
    _rollout_impl,
    static_argnames=("static", "p_axes", "d_axes", "n_steps", "model", "integrator", "kind",
                     "summaries", "n_paths", "path_every", "fast_trig", "batched_tau", "n_tiles",
                     "split"),
)


def stack_params(params: Sequence[ModelParams]) -> ModelParams:
    """Stack per-robot [`ModelParams`][mecanum_jax.ModelParams] into one with a leading robot axis.

    Args:
        params: one [`ModelParams`][mecanum_jax.ModelParams] per robot.

    Returns:
        One [`ModelParams`][mecanum_jax.ModelParams] whose every leaf has the robot index leading.
    """
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *params)
