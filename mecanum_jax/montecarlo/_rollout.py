"""Batched rollouts of many robots in the structure-of-arrays layout, optionally sharded.

:func:`rollout` integrates n robots at once with the same kernels as :func:`simulate`
(``forward_dynamics`` (3.29) or the rolling model, ``forward_kinematics`` (2.15)-(2.18), the
rotation (3.31)-(3.32)), but lays the batch out as the *minor* axis: each state component is one
``(n,)`` array (``(4, n)`` for wheel quantities), which the kernels accept by broadcasting, so
XLA vectorises across robots (6-10x over an ``(n, 11)`` state; benchmarks/RESULTS.md).

Inputs and outputs use the per-robot convention of ``jax.vmap(simulate)``: the robot index
leads (``(n,)`` scalars, ``(n, 4)`` wheel quantities); the transposition to and from the
internal layout happens once, outside the time loop (``_tiling.py``). A leaf of the parameters,
the initial state or the torque arguments whose leading dimension is n is per robot; any other
leaf is shared.

A torque function or summary split into a time-only part and a state part
(:class:`~mecanum_jax.montecarlo.TimeSplit`, e.g. :class:`ComputedTorque`) has its time-only
part (the reference path and its two derivatives) tabulated once for every stage time before
the loop: it is the same for every robot.

Nothing of size ``n x n_steps`` is kept: per-robot summaries are reduced on the fly in the scan
carry, and the poses of a few robots are saved (:class:`SavePaths`). With more than one JAX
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
from jax.sharding import NamedSharding

from mecanum_jax import ModelParams, OptionError, State, forward_dynamics, forward_kinematics, inverse_kinematics
from mecanum_jax.internal import check_int, check_options, combine, explicit_step, is_traced, partition, split_smoothing

from . import _tiling as tl
from ._controller import TimeSplit
from ._options import AUTO, Execution, SavePaths, deprecated
from ._sincos import sincos_of, to_world
from ._statistics import DIVERGED, LIMIT, OK
from ._summaries import Summary, reduce_init, reduce_update

__all__ = ["DIVERGED", "LIMIT", "OK", "RolloutResult", "rollout", "stack_params"]

MAX_TABLE_ROWS = 1 << 19  # stage times tabulated at most (longer rollouts evaluate per stage)


class RolloutResult(NamedTuple):
    """Result of :func:`rollout`, robot index leading.

    Attributes:
        final: the :class:`State` at ``t0 + n_steps dt`` (leaves (n, 4) and (n,)).
        summaries: ``{name: (n,) array}`` for each :class:`Summary`.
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
    model: str = "paper", integrator: str = "rk4", smoothing="paper", tau_args=None,
    batched_tau: bool = False, summaries: Sequence[Summary] = (), save: SavePaths = _NO_PATHS,
    max_wheel_rate: float = math.inf, execution: Execution = _DEFAULT, t0=0.0, **old,
) -> RolloutResult:
    """Integrate n robots in the structure-of-arrays layout; equal to ``vmap(simulate)``.

    Args:
        p: parameters; each leaf shared or per robot (leading dimension n); cast to the
            dtype of ``state0``, which sets the precision of the run.
        state0: initial :class:`State`, shared (leaves (4,), ()) or per robot ((n, 4), (n,)).
            For ``model="rolling"`` its dphi is projected onto the range of J, as in simulate.
        tau: torque: a callable ``tau(t, state)`` or ``tau(t, state, tau_args)`` for ONE robot
            (vmapped over the batch; a controller closes the loop through ``state``), or a
            constant (4,) or (n, 4) array. Callables are static for jit; array leaves of a
            pytree callable are traced (per robot if their leading dimension is n).
        dt: step [s].
        n_steps: number of steps.
        n_robots: n; inferred from ``state0.x_S`` or ``p.A`` when they are batched.
        model: 'paper' or 'rolling', as in :func:`~mecanum_jax.simulate`.
        integrator: 'rk4', 'heun' or 'euler'.
        smoothing: the friction sgn approximation (:func:`~mecanum_jax.friction_torque`).
        tau_args: pytree passed to a callable tau (leaves with leading dimension n per robot).
        batched_tau: the callable already works on the internal layout (``state`` leaves
            (4, n) and (n,), returns (4, n)); it receives ``tau_args`` as given, whose leaves
            with *last* dimension n are per robot. Faster when it can use cross-robot structure
            (see ``benchmarks/throughput.py``).
        summaries: per-robot outcomes reduced in the scan carry (:class:`Summary`).
        save: which poses to save (:class:`SavePaths`; ``every`` must divide n_steps, default
            ``max(1, n_steps // 100)``).
        max_wheel_rate: a robot whose ``|dphi|`` exceeds this is marked ``DIVERGED``.
        execution: sharding, cache tiles and trigonometry (:class:`Execution`).
        t0: start time [s].
        **old: the keywords of the previous release (``n_paths``, ``path_every``, ``shard``,
            ``fast_trig``, ``tile``), deprecated.

    Returns:
        A :class:`RolloutResult` (robot index leading).

    Raises:
        OptionError: bad options or shapes (checked before tracing).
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
    prep = _prepare(p, state0, tau, tau_args, b, n_steps, smoothing, batched_tau, execution, tile)
    dtype, n_pad = prep.dtype, prep.n_pad
    out = _rollout_jit(
        prep.p, prep.state0, prep.dyn, jnp.asarray(dt, dtype), jnp.asarray(t0, dtype), prep.sharp,
        jnp.asarray(max_wheel_rate, dtype),
        static=prep.static, p_axes=_freeze(prep.p_axes), d_axes=_freeze(prep.d_axes), n_steps=n_steps,
        model=model, integrator=integrator, kind=prep.kind, summaries=tuple(summaries),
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


class _Prepared(NamedTuple):
    """The batch laid out for the jitted loop (``_prepare``)."""

    p: Any
    state0: Any
    dyn: Any
    static: Any
    p_axes: Any
    d_axes: Any
    kind: str
    sharp: Any
    dtype: Any
    n_tiles: int
    n_pad: int
    split: str | None


def _prepare(p, state0, tau, tau_args, b, n_steps, smoothing, batched_tau, execution, tile) -> _Prepared:
    """Cast to the state's dtype, pad the robots to whole tiles, shard them over the devices,
    and decide how a split torque's time-only part is evaluated."""
    kind, sharp = split_smoothing(smoothing)
    dyn, static = partition((tau, tau_args))
    dtype = jnp.result_type(*jax.tree.leaves(state0))
    state0 = jax.tree.map(lambda x: jnp.asarray(x, dtype), state0)
    p = jax.tree.map(lambda x: jnp.asarray(x, dtype), p)  # the state's dtype is the caller's

    devices = jax.devices()
    shard = len(devices) > 1 if execution.shard is None else bool(execution.shard)
    nd = len(devices) if shard else 1
    n_tiles, per = tl.plan(b, nd, tile, dtype, devices[0].platform)
    n_pad = n_tiles * per - b
    p_axes, s_axes = tl.robot_axes(p, b), tl.robot_axes(state0, b)
    d_axes = tl.robot_axes(dyn, b, trailing=batched_tau)
    full = lambda x, a: tl.pad(x if a == 0 else jnp.broadcast_to(x, (b, *jnp.shape(x))), n_pad)  # noqa: E731
    state0 = jax.tree.map(full, state0, s_axes)  # the state is always per robot
    pad_if = lambda x, a: tl.pad(jnp.asarray(x), n_pad, a) if a >= 0 else x  # noqa: E731
    p, dyn = jax.tree.map(pad_if, p, p_axes), jax.tree.map(pad_if, dyn, d_axes)
    p_axes, d_axes = tl.robot_axes(p, b + n_pad), tl.robot_axes(dyn, b + n_pad, trailing=batched_tau)
    if shard:
        mesh = jax.make_mesh((nd,), (tl.AXIS,), devices=devices,
                             axis_types=(jax.sharding.AxisType.Auto,))  # GSPMD propagation
        put = lambda x, a: tl.put(x, NamedSharding(mesh, tl.spec(x, a))) if a >= 0 else x  # noqa: E731
        state0 = jax.tree.map(lambda x: put(x, 0), state0)
        p, dyn = jax.tree.map(put, p, p_axes), jax.tree.map(put, dyn, d_axes)
    # the time-only part of a shared split torque is computed once per stage time for all robots
    split = None
    if (callable(tau) and isinstance(tau, TimeSplit) and not batched_tau and tau_args is None
            and all(a < 0 for a in jax.tree.leaves(d_axes))):
        split = "table" if 2 * n_steps + 3 <= MAX_TABLE_ROWS else "stage"
    return _Prepared(p, state0, dyn, static, p_axes, d_axes, kind, sharp, dtype, n_tiles, n_pad, split)


class _Frozen(tuple):
    """A hashable stand-in for a pytree of axes (static argument of jit)."""


def _freeze(axes):
    leaves, treedef = jax.tree.flatten(axes)
    return _Frozen((treedef, tuple(leaves)))


def _thaw(frozen):
    treedef, leaves = frozen
    return jax.tree.unflatten(treedef, list(leaves))


def _rows_at(tables, n):
    """The table rows of step n: half-steps 2n, 2n + 1, 2n + 2 (times t, t + dt/2, t + dt)."""
    return jax.tree.map(lambda x: lax.dynamic_slice_in_dim(x, 2 * n, 3, axis=0), tables)


def _soa(row, c):
    """Stage c's row (c in 0, 0.5, 1) of a step's rows, each leaf with a trailing robot axis of
    1 so that it broadcasts against the internal layout."""
    return jax.tree.map(lambda x: x[round(2 * c)][..., None], row)


def _torque_fn(dyn, static, d_axes, batched_tau, dtype, split):
    """``torque(t, row, y)`` in the internal layout (``row``: the step's table rows, or None)."""
    tau, tau_args = combine(dyn, static)
    if not callable(tau):
        tau_soa = tl.to_soa(tau, jnp.ndim(tau) == 2)
        return lambda t, row, y: jnp.broadcast_to(tau_soa, y.dphi.shape).astype(dtype)
    if batched_tau:
        return lambda t, row, y: (tau(t, y) if tau_args is None else tau(t, y, tau_args)).astype(dtype)
    if split == "table":  # shared and split: the tabulated row, the state part on the whole layout
        # broadcast: a torque of time only (feed-forward) comes back with a robot axis of 1
        return lambda t, row, y: jnp.broadcast_to(tau.from_table(row, y), y.dphi.shape).astype(dtype)
    if split == "stage":  # shared and split, too long to tabulate: the time part once per stage
        trail = lambda tree: jax.tree.map(lambda x: x[..., None], tree)  # noqa: E731
        return lambda t, row, y: jnp.broadcast_to(tau.from_table(trail(tau.time_table(t)), y),
                                                  y.dphi.shape).astype(dtype)

    # One robot's function, vmapped over the minor (robot) axis of the state and the leading
    # axis of per-robot leaves of the torque pytree and its arguments.
    def one(t, y, d):
        tau1, args1 = combine(d, static)
        return tau1(t, y) if args1 is None else tau1(t, y, args1)

    in_d = jax.tree.map(lambda a: None if a < 0 else 0, d_axes)
    vm = jax.vmap(one, in_axes=(None, -1, in_d), out_axes=-1)
    return lambda t, row, y: vm(t, y, dyn).astype(dtype)


def _summary_fns(summaries, tabulated):
    """Per summary, ``f(t, row, y, tau)`` in the internal layout (``row``: its table row)."""
    fns = []
    for s, tab in zip(summaries, tabulated, strict=True):
        if tab:
            fns.append(lambda t, row, y, tau, f=s.fn.from_table: f(row, y, tau))
        else:
            vm = jax.vmap(s.fn, in_axes=(None, -1, -1))
            fns.append(lambda t, row, y, tau, vm=vm: vm(t, y, tau))
    return fns


def _step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig, dtype, t0, dt):
    """``rates(y, (n, rows), c)``: the state's rates and torque at stage c of step n (the
    integrator's right-hand side), and ``observe(acc, y, (n, rows), tau)``: the running peak wheel
    rate and summaries updated with instant n, in the internal (structure-of-arrays) layout."""

    def rates(y, step, c):
        n, rows = step
        row = None if rows is None or rows[0] is None else _soa(rows[0], c)
        tau_nc = torque(t0 + (n.astype(dtype) + c) * dt, row, y)
        ddphi = forward_dynamics(ps, y.dphi, tau_nc, model, smoothing)  # (3.29) / rolling
        v = forward_kinematics(ps, y.dphi)  # (2.15)-(2.18)
        dx, dy = to_world(sincos_of(y.beta, fast_trig), v)  # (3.31)-(3.32) inverted
        return State(y.dphi, ddphi, dx, dy, v[2]), tau_nc

    def observe(acc, y, step, tau_n):
        n, rows = step
        t = t0 + n.astype(dtype) * dt
        peak, sums = acc
        peak = jnp.maximum(peak, jnp.max(jnp.abs(y.dphi), axis=0))
        s_rows = [None if rows is None or r is None else _soa(r, 0) for r in
                  (rows[1] if rows is not None else [None] * len(summaries))]
        sums = tuple(reduce_update(s.reduce, a, f(t, r, y, tau_n).astype(dtype))
                     for s, f, a, r in zip(summaries, s_fns, sums, s_rows, strict=True))
        return peak, sums

    return rates, observe


def _rollout_impl(p, state0, dyn, dt, t0, sharp, max_rate, *, static, p_axes, d_axes, n_steps,
                  model, integrator, kind, summaries, n_paths, path_every, fast_trig, batched_tau,
                  n_tiles, split):
    dtype = dt.dtype
    p_axes, d_axes = _thaw(p_axes), _thaw(d_axes)
    smoothing = "sign" if kind == "sign" else sharp
    ps = jax.tree.map(lambda x, a: tl.to_soa(x, a == 0), p, p_axes)  # (n,), (4, n) or shared
    y0 = jax.tree.map(lambda x: tl.to_soa(x, True), state0)
    if model == "rolling":  # three degrees of freedom: dphi in the range of J, as in simulate
        y0 = dataclasses.replace(y0, dphi=inverse_kinematics(ps, forward_kinematics(ps, y0.dphi)))
    # Time-only parts tabulated on the half-step grid, row j at t0 + (j / 2) dt (the same numbers
    # as t0 + (n + c) dt below), two rows past the end so every step has three. The rows of the
    # next step ride in the scan carry: read from the table inside the robots' kernels, XLA:CPU
    # would fuse the lookup into them and not vectorise them (benchmarks/RESULTS.md).
    tabulate = 2 * n_steps + 3 <= MAX_TABLE_ROWS
    s_split = tuple(tabulate and isinstance(s.fn, TimeSplit) for s in summaries)
    tables = None
    if tabulate and (split == "table" or any(s_split)):
        t_half = t0 + (0.5 * jnp.arange(2 * n_steps + 3, dtype=dtype)) * dt
        tau_table = jax.vmap(combine(dyn, static)[0].time_table)(t_half) if split == "table" else None
        tables = (tau_table, tuple(jax.vmap(s.fn.time_table)(t_half) if ok else None
                                   for s, ok in zip(summaries, s_split, strict=True)))

    def run(ps, y0, dyn, n_local):
        """The whole time loop for one block of robots (all of them, or one tile)."""
        torque = _torque_fn(dyn, static, d_axes, batched_tau, dtype, split)
        s_fns = _summary_fns(summaries, s_split)

        rates, observe = _step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig,
                                   dtype, t0, dt)

        def one_step(carry, _):
            y, n, rows, acc = carry
            y1, tau_n = explicit_step(rates, y, (n, rows), dt, integrator, static_c=True)  # rows by c
            acc = observe(acc, y, (n, rows), tau_n)
            return (y1, n + 1, None if tables is None else _rows_at(tables, n + 1), acc), None

        n0 = jnp.zeros((), jnp.int32)
        rows0 = None if tables is None else _rows_at(tables, n0)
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
    finite = jnp.isfinite(peak)
    for leaf in jax.tree.leaves(y_end):
        finite = finite & jnp.all(jnp.isfinite(leaf).reshape(-1, leaf.shape[-1]), axis=0)
    status = jnp.where(finite & (peak <= max_rate), OK, DIVERGED).astype(jnp.int32)
    final = jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), y_end)
    return RolloutResult(final, out, status, peak, t_paths, paths)


_rollout_jit = jax.jit(
    _rollout_impl,
    static_argnames=("static", "p_axes", "d_axes", "n_steps", "model", "integrator", "kind",
                     "summaries", "n_paths", "path_every", "fast_trig", "batched_tau", "n_tiles",
                     "split"),
)


def stack_params(params: Sequence[ModelParams]) -> ModelParams:
    """Stack per-robot :class:`ModelParams` into one with a leading robot axis.

    Args:
        params: one :class:`~mecanum_jax.ModelParams` per robot.

    Returns:
        One :class:`~mecanum_jax.ModelParams` whose every leaf has the robot index leading.
    """
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *params)
