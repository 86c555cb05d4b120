"""Batched rollouts of many robots in the structure-of-arrays layout, optionally sharded.

:func:`rollout` integrates B robots at once with the same kernels as :func:`simulate`
(``forward_dynamics`` (3.29) or the rolling model, ``forward_kinematics`` (2.15)-(2.18), the
rotation (3.31)-(3.32)), but lays the batch out as the *minor* axis: each state component is one
``(B,)`` array (``(4, B)`` for wheel quantities), which the kernels accept by broadcasting, so
XLA vectorises across robots (PERFORMANCE_NOTES measured 6-10x over a ``(B, 11)`` state).

Inputs and outputs use the per-robot convention of ``jax.vmap(simulate)``: the robot index
leads (``(B,)`` scalars, ``(B, 4)`` wheel quantities); the transposition to and from the
internal layout happens once, outside the time loop. A leaf of the parameters, the initial state
or the torque arguments whose leading dimension is B is per robot; any other leaf is shared.

Nothing of size ``B x n_steps`` is kept: per-robot summaries (:class:`Summary`, e.g. peak wheel
rate, path deviation) are reduced on the fly in the scan carry, and the poses of a few robots
(``n_paths``) are saved every ``path_every`` steps. With more than one JAX device, the batch is
split over a 1-D mesh of all devices (``NamedSharding``); every robot's arithmetic is the same
as in a single-device run.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.sharding import NamedSharding
from jax.sharding import PartitionSpec as P

from mecanum_jax import ModelParams, State, forward_dynamics, forward_kinematics, inverse_kinematics
from mecanum_jax.internal import check_options as _check_options
from mecanum_jax.internal import combine as _combine
from mecanum_jax.internal import explicit_step as _explicit_step
from mecanum_jax.internal import node_types as _node_types
from mecanum_jax.internal import partition as _partition
from mecanum_jax.internal import split_smoothing

from ._sincos import sincos

OK, DIVERGED, LIMIT = 0, 1, 2  # per-robot status codes
REDUCTIONS = ("max", "min", "mean", "final")
AXIS = "robots"  # name of the mesh axis the batch is split over
DEFAULT_CPU_TILE = 8192  # float32 robots per device per cache block (half in float64; benchmarks/RESULTS.md)
_TILE_ALIGN = 64  # robots per device in a tile are a multiple of this


@dataclasses.dataclass(frozen=True)
class Summary:
    """A per-robot outcome reduced over the instants ``t0, t0 + dt, ..., t0 + n_steps dt``.

    Attributes:
        name: key in :attr:`RolloutResult.summaries`.
        fn: ``fn(t, state, tau) -> scalar`` for one robot (``state`` a :class:`State` with
            (4,) wheel leaves, ``tau`` the (4,) torque of the step's first stage). It is vmapped
            over the batch; it must be a pure JAX function (it is static for ``jax.jit``: define
            it once).
        reduce: 'max', 'min', 'mean' or 'final'.
    """

    name: str
    fn: Callable
    reduce: str = "max"

    def __post_init__(self):
        if self.reduce not in REDUCTIONS:
            raise ValueError(f"Summary {self.name!r}: reduce must be one of {REDUCTIONS}")


class RolloutResult(NamedTuple):
    """Result of :func:`rollout`, robot index leading.

    Attributes:
        final: the :class:`State` at ``t0 + n_steps dt`` (leaves (B, 4) and (B,)).
        summaries: ``{name: (B,) array}`` for each :class:`Summary`.
        status: (B,) int32: ``OK`` (0), ``DIVERGED`` (1: a non-finite state, or a wheel rate
            above ``max_wheel_rate``).
        peak_wheel_rate: (B,) max over time and wheels of ``|dphi|``.
        t_paths: (n_saved,) times of the saved poses.
        paths: (n_saved, n_paths, 3) ``[x_S, y_S, beta]`` of robots ``0 .. n_paths-1``.
    """

    final: State
    summaries: dict
    status: Any
    peak_wheel_rate: Any
    t_paths: Any
    paths: Any


def _robot_axes(tree, n: int, trailing: bool = False):
    """Per leaf: 0 if its leading dimension is n (per robot), else -1 (shared). With
    ``trailing``, the robot axis is the last one instead, and per-robot leaves get 1."""

    def ax(x):
        shape = getattr(x, "shape", ())
        if trailing:
            return 1 if len(shape) >= 1 and shape[-1] == n else -1
        return 0 if len(shape) >= 1 and shape[0] == n else -1

    return jax.tree.map(ax, tree)


def _n_robots(p, state0, n_robots):
    if n_robots is not None:
        return int(n_robots)
    if jnp.ndim(state0.x_S) == 1:
        return int(jnp.shape(state0.x_S)[0])
    if jnp.ndim(p.A) == 1:
        return int(jnp.shape(p.A)[0])
    raise ValueError("n_robots is required when neither state0 nor p is batched")


def _to_soa(x, batched: bool):
    """Per-robot leaf (B, ...) -> (..., B); shared leaf (...) -> (..., 1) (broadcasts)."""
    x = jnp.asarray(x)
    if batched:
        return jnp.moveaxis(x, 0, -1)
    return x if x.ndim == 0 else x[..., None]


def _pad(x, n_pad: int, axis: int = 0):
    """Repeat the last robot n_pad times along the robot axis (0 leading, 1 trailing)."""
    if n_pad == 0:
        return x
    ax = 0 if axis == 0 else x.ndim - 1
    last = lax.slice_in_dim(x, x.shape[ax] - 1, x.shape[ax], axis=ax)
    return jnp.concatenate([x, jnp.repeat(last, n_pad, axis=ax)], axis=ax)


def _spec(x, axis: int):
    """PartitionSpec splitting the robot axis of a leaf over the mesh."""
    return P(AXIS) if axis == 0 else P(*([None] * (jnp.ndim(x) - 1)), AXIS)


def _cdiv(a: int, b: int) -> int:
    return -(-a // b)


def _put(x, sharding):
    """A global array from the same values on every process (also with several hosts, where
    each process supplies only the shards its own devices hold)."""
    x = np.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])


def _rotate(beta, v, fast_trig: bool):
    """World velocity of S from the body velocity, the inverse of (3.31)-(3.32)."""
    s, c = sincos(beta) if fast_trig else (jnp.sin(beta), jnp.cos(beta))
    return v[0] * c - v[1] * s, v[0] * s + v[1] * c


def rollout(
    p: ModelParams, state0: State, tau, dt, n_steps: int, *, n_robots: int | None = None,
    model: str = "paper", integrator: str = "rk4", smoothing="paper", tau_args=None,
    batched_tau: bool = False, summaries: Sequence[Summary] = (), n_paths: int = 0,
    path_every: int | None = None, max_wheel_rate: float = float("inf"), shard: bool | None = None,
    fast_trig: bool = True, tile: int | None = -1, t0=0.0,
) -> RolloutResult:
    """Integrate B robots in the structure-of-arrays layout; equal to ``vmap(simulate)``.

    Args:
        p: parameters; each leaf shared or per robot (leading dimension B); cast to the
            dtype of ``state0``, which sets the precision of the run.
        state0: initial :class:`State`, shared (leaves (4,), ()) or per robot ((B, 4), (B,)).
            For ``model="rolling"`` its dphi is projected onto the range of J, as in simulate.
        tau: torque: a callable ``tau(t, state)`` or ``tau(t, state, tau_args)`` for ONE robot
            (vmapped over the batch; a controller closes the loop through ``state``), or a
            constant (4,) or (B, 4) array. Callables are static for jit; array leaves of a
            pytree callable are traced (per robot if their leading dimension is B).
        dt: step [s]. n_steps: number of steps.
        n_robots: B; inferred from ``state0.x_S`` or ``p.A`` when they are batched.
        model, integrator, smoothing: as in :func:`simulate`.
        tau_args: pytree passed to a callable tau (leaves with leading dimension B per robot).
        batched_tau: the callable already works on the internal layout (``state`` leaves
            (4, B) and (B,), returns (4, B)); it receives ``tau_args`` as given, whose leaves
            with *last* dimension B are per robot (padded and sharded on that axis). Faster
            when it can use cross-robot structure (see ``benchmarks/throughput.py``).
        summaries: per-robot outcomes reduced in the scan carry (:class:`Summary`).
        n_paths: save the poses of robots ``0 .. n_paths-1`` every ``path_every`` steps.
        path_every: decimation of the saved paths (must divide n_steps; default n_steps // 100).
        max_wheel_rate: a robot whose ``|dphi|`` exceeds this is marked ``DIVERGED``.
        shard: split the batch over all JAX devices (default: when there is more than one).
        fast_trig: rotate with the vectorisable :func:`sincos` polynomial (1 ulp of libm)
            instead of ``jnp.sin``/``jnp.cos``, which XLA:CPU does not vectorise.
        tile: robots per device in one cache block: the time loop runs tile by tile (a
            ``lax.map`` over tiles), so the state and the stage temporaries stay in cache
            (2-2.5x at 100k-1M robots on a CPU). ``-1`` (default): 4096 on CPU devices, no
            tiling on accelerators, which want the whole batch at once; ``None``: no tiling.
        t0: start time [s].

    Returns:
        A :class:`RolloutResult` (robot index leading).

    Raises:
        ValueError: bad options or shapes (checked before tracing).
    """
    _check_options(model, integrator, "zoh")
    n_steps = int(n_steps)
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    b = _n_robots(p, state0, n_robots)
    n_paths = min(int(n_paths), b)
    path_every = max(1, n_steps // 100) if path_every is None else int(path_every)
    if n_paths and n_steps % path_every:
        raise ValueError(f"path_every ({path_every}) must divide n_steps ({n_steps})")
    if not callable(tau):
        shape = jnp.shape(tau)
        if shape not in ((4,), (b, 4)):
            raise ValueError(f"tau must be a callable, a (4,) or ({b}, 4) array; got shape {shape}")
    names = [s.name for s in summaries]
    if len(set(names)) != len(names):
        raise ValueError(f"summary names must be unique, got {names}")
    kind, sharp = split_smoothing(smoothing)
    dyn, static = _partition((tau, tau_args))
    dtype = jnp.result_type(*jax.tree.leaves(state0))
    state0 = jax.tree.map(lambda x: jnp.asarray(x, dtype), state0)
    p = jax.tree.map(lambda x: jnp.asarray(x, dtype), p)  # the state's dtype is the caller's

    devices = jax.devices()
    shard = len(devices) > 1 if shard is None else bool(shard)
    nd = len(devices) if shard else 1
    if tile == -1:
        # the same bytes per cache block in either precision
        tile = DEFAULT_CPU_TILE * 4 // jnp.dtype(dtype).itemsize if devices[0].platform == "cpu" else None
    n_tiles = 1 if not tile or b <= tile * nd else _cdiv(b, int(tile) * nd)
    # robots per tile: a multiple of the device count and, when tiled, of _TILE_ALIGN robots per
    # device (odd tile sizes cost up to 2.5x: the vector loops lose their alignment)
    align = nd * (_TILE_ALIGN if n_tiles > 1 else 1)
    per = _cdiv(_cdiv(b, n_tiles), align) * align
    bp = n_tiles * per
    n_pad = bp - b
    p_axes, s_axes = _robot_axes(p, b), _robot_axes(state0, b)
    d_axes = _robot_axes(dyn, b, trailing=batched_tau)
    full = lambda x, a: _pad(x if a == 0 else jnp.broadcast_to(x, (b, *jnp.shape(x))), n_pad)  # noqa: E731
    state0 = jax.tree.map(full, state0, s_axes)  # the state is always per robot
    pad_if = lambda x, a: _pad(jnp.asarray(x), n_pad, a) if a >= 0 else x  # noqa: E731
    p, dyn = jax.tree.map(pad_if, p, p_axes), jax.tree.map(pad_if, dyn, d_axes)
    p_axes, d_axes = _robot_axes(p, bp), _robot_axes(dyn, bp, trailing=batched_tau)
    if shard:
        mesh = jax.make_mesh((nd,), (AXIS,), devices=devices,
                             axis_types=(jax.sharding.AxisType.Auto,))  # GSPMD propagation
        put = lambda x, a: _put(x, NamedSharding(mesh, _spec(x, a))) if a >= 0 else x  # noqa: E731
        state0 = jax.tree.map(lambda x: put(x, 0), state0)
        p, dyn = jax.tree.map(put, p, p_axes), jax.tree.map(put, dyn, d_axes)
    out = _rollout_jit(
        p, state0, dyn, jnp.asarray(dt, dtype), jnp.asarray(t0, dtype), sharp,
        jnp.asarray(max_wheel_rate, dtype),
        static=static, p_axes=_freeze(p_axes), d_axes=_freeze(d_axes), n_steps=n_steps,
        model=model, integrator=integrator, kind=kind, summaries=tuple(summaries),
        n_paths=n_paths, path_every=path_every, fast_trig=fast_trig, batched_tau=batched_tau,
        n_tiles=n_tiles,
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


class _Frozen(tuple):
    """A hashable stand-in for a pytree of axes (static argument of jit)."""


def _freeze(axes):
    leaves, treedef = jax.tree.flatten(axes)
    return _Frozen((treedef, tuple(leaves)))


def _thaw(frozen):
    treedef, leaves = frozen
    return jax.tree.unflatten(treedef, list(leaves))


def _reduce_init(reduce, like):
    if reduce == "max":
        return jnp.full_like(like, -jnp.inf)
    if reduce == "min":
        return jnp.full_like(like, jnp.inf)
    return jnp.zeros_like(like)


def _reduce_update(reduce, acc, x):
    if reduce == "max":
        return jnp.maximum(acc, x)
    if reduce == "min":
        return jnp.minimum(acc, x)
    if reduce == "mean":
        return acc + x
    return x  # final


def _rollout_impl(p, state0, dyn, dt, t0, sharp, max_rate, *, static, p_axes, d_axes, n_steps,
                  model, integrator, kind, summaries, n_paths, path_every, fast_trig, batched_tau,
                  n_tiles):
    dtype = dt.dtype
    p_axes, d_axes = _thaw(p_axes), _thaw(d_axes)
    smoothing = "sign" if kind == "sign" else sharp
    ps = jax.tree.map(lambda x, a: _to_soa(x, a == 0), p, p_axes)  # (B,), (4, B) or shared
    y0 = jax.tree.map(lambda x: _to_soa(x, True), state0)
    if model == "rolling":  # three degrees of freedom: dphi in the range of J, as in simulate
        y0 = dataclasses.replace(y0, dphi=inverse_kinematics(ps, forward_kinematics(ps, y0.dphi)))
    def block(ps, y0, dyn, n_local):
        """The whole time loop for one block of robots (all of them, or one tile)."""
        tau, tau_args = _combine(dyn, static)

        if not callable(tau):
            tau_soa = _to_soa(tau, jnp.ndim(tau) == 2)

            def torque(t, y):
                return jnp.broadcast_to(tau_soa, y.dphi.shape).astype(dtype)
        elif batched_tau:

            def torque(t, y):
                return (tau(t, y) if tau_args is None else tau(t, y, tau_args)).astype(dtype)
        else:
            # One robot's function, vmapped over the minor (robot) axis of the state and the
            # leading axis of per-robot leaves of the torque pytree and its arguments.
            def one(t, y, d):
                tau1, args1 = _combine(d, static)
                return tau1(t, y) if args1 is None else tau1(t, y, args1)

            in_d = jax.tree.map(lambda a: None if a < 0 else 0, d_axes)
            vm = jax.vmap(one, in_axes=(None, -1, in_d), out_axes=-1)

            def torque(t, y):
                return vm(t, y, dyn).astype(dtype)

        def rates(y, n, c):
            tau_nc = torque(t0 + (n.astype(dtype) + c) * dt, y)
            ddphi = forward_dynamics(ps, y.dphi, tau_nc, model, smoothing)  # (3.29) / rolling
            v = forward_kinematics(ps, y.dphi)  # (2.15)-(2.18)
            dx, dy = _rotate(y.beta, v, fast_trig)  # (3.31)-(3.32) inverted
            return State(y.dphi, ddphi, dx, dy, v[2]), tau_nc

        s_fns = [jax.vmap(s.fn, in_axes=(None, -1, -1)) for s in summaries]

        def observe(acc, y, n, tau_n):
            t = t0 + n.astype(dtype) * dt
            peak, sums = acc
            peak = jnp.maximum(peak, jnp.max(jnp.abs(y.dphi), axis=0))
            sums = tuple(
                _reduce_update(s.reduce, a, f(t, y, tau_n).astype(dtype))
                for s, f, a in zip(summaries, s_fns, sums, strict=True)
            )
            return peak, sums

        def one_step(carry, _):
            y, n, acc = carry
            y1, tau_n = _explicit_step(rates, y, n, dt, integrator)
            return (y1, n + 1, observe(acc, y, n, tau_n)), None

        n0 = jnp.zeros((), jnp.int32)
        t_first = jnp.broadcast_to(t0, ())
        tau_first = torque(t0 + jnp.zeros((), dtype), y0)
        sums0 = tuple(
            _reduce_init(s.reduce, f(t_first, y0, tau_first).astype(dtype))
            for s, f in zip(summaries, s_fns, strict=True)
        )
        acc0 = (jnp.zeros_like(y0.x_S), sums0)
        carry0 = (y0, n0, acc0)
        pose = lambda y: jnp.stack([y.x_S[:n_local], y.y_S[:n_local], y.beta[:n_local]], -1)  # noqa: E731
        if n_local:

            def block(carry, _):
                out, _ = lax.scan(one_step, carry, None, length=path_every)
                return out, pose(carry[0])

            carry, paths = lax.scan(block, carry0, None, length=n_steps // path_every)
            paths = jnp.concatenate([paths, pose(carry[0])[None]], axis=0)
            t_paths = t0 + dt * (path_every * jnp.arange(paths.shape[0])).astype(dtype)
        else:
            carry, _ = lax.scan(one_step, carry0, None, length=n_steps)
            paths, t_paths = jnp.zeros((0, 0, 3), dtype), jnp.zeros((0,), dtype)
        y_end, n_end, acc = carry
        _, tau_end = rates(y_end, n_end, 0.0)
        peak, sums = observe(acc, y_end, n_end, tau_end)  # the last instant, as simulate saves it
        return y_end, peak, sums, paths, t_paths

    if n_tiles == 1:
        y_end, peak, sums, paths, t_paths = block(ps, y0, dyn, n_paths)
    else:
        # Cache blocking: run the time loop tile by tile, so a tile's state and stage
        # temporaries stay in cache. Tile i holds robots j * n_tiles + i (a reshape of the robot
        # axis, which keeps each device's contiguous block of robots on that device).
        n_local = -(-n_paths // n_tiles)
        codes = (jax.tree.map(lambda a: 1 if a == 0 else -1, p_axes),
                 jax.tree.map(lambda x: 1, y0), d_axes)
        y_end, peak, sums, paths, t_paths = _tile_map(
            lambda ps_, y0_, d_: block(ps_, y0_, d_, n_local), (ps, y0, dyn), codes, n_tiles)
        if n_paths:  # (n_tiles, n_saved, n_local, 3) -> robots j * n_tiles + i, in order
            paths = jnp.moveaxis(paths, 0, 2).reshape(paths.shape[1], -1, 3)[:, :n_paths]
        t_paths = t_paths[0]

    out = {}
    for s, a in zip(summaries, sums, strict=True):
        out[s.name] = a / (n_steps + 1) if s.reduce == "mean" else a
    finite = jnp.isfinite(peak)
    for leaf in jax.tree.leaves(y_end):
        finite = finite & jnp.all(jnp.isfinite(leaf).reshape(-1, leaf.shape[-1]), axis=0)
    status = jnp.where(finite & (peak <= max_rate), OK, DIVERGED).astype(jnp.int32)
    final = jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), y_end)
    return RolloutResult(final, out, status, peak, t_paths, paths)


_rollout_jit = jax.jit(
    _rollout_impl,
    static_argnames=("static", "p_axes", "d_axes", "n_steps", "model", "integrator", "kind",
                     "summaries", "n_paths", "path_every", "fast_trig", "batched_tau", "n_tiles"),
)


def _split(x, code: int, n_tiles: int):
    """Per-robot leaf -> (n_tiles, ..., per) (code 1: robot axis last) or (n_tiles, per, ...)
    (code 0: robot axis first); robot b goes to tile b % n_tiles at position b // n_tiles."""
    if code == 1:
        return jnp.moveaxis(x.reshape(x.shape[:-1] + (-1, n_tiles)), -1, 0)
    return jnp.moveaxis(x.reshape((-1, n_tiles) + x.shape[1:]), 1, 0)


def _merge(x):
    """Inverse of ``_split`` for outputs with the robot axis last: (n_tiles, ..., per) -> (..., B)."""
    x = jnp.moveaxis(x, 0, -1)
    return x.reshape(x.shape[:-2] + (-1,))


def _tile_map(fn, trees, codes, n_tiles):
    """``lax.map`` of ``fn`` over tiles of the per-robot leaves of ``trees`` (shared leaves are
    closed over); returns (y_end, peak, sums) merged back and the per-tile paths as they are."""
    leaves, treedef = jax.tree.flatten(trees)
    cl = jax.tree.leaves(codes)
    mapped = [i for i, c in enumerate(cl) if c >= 0]

    def one(xs):
        full = list(leaves)
        for i, x in zip(mapped, xs, strict=True):
            full[i] = x
        return fn(*jax.tree.unflatten(treedef, full))

    y_end, peak, sums, paths, t_paths = lax.map(
        one, [_split(leaves[i], cl[i], n_tiles) for i in mapped])
    return (jax.tree.map(_merge, y_end), _merge(peak), tuple(_merge(a) for a in sums), paths,
            t_paths)


def stack_params(params: Sequence[ModelParams]) -> ModelParams:
    """Stack per-robot :class:`ModelParams` into one with a leading robot axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *params)


def _value_key(tree):
    """A hashable key of a pytree by value (treedef, node types and leaf bytes)."""
    leaves, treedef = jax.tree.flatten(tree)
    vals = []
    for x in leaves:
        a = np.asarray(x)
        vals.append((a.dtype.str, a.shape, a.tobytes()) if a.dtype != object else x)
    return treedef, _node_types(treedef), tuple(vals)


class _RefSummary:
    """Base of summaries of a reference: equal (one compilation) when the references are equal."""

    def __init__(self, ref):
        self.ref = ref
        self._key = (type(self), _value_key(ref))

    def __eq__(self, other):
        return isinstance(other, _RefSummary) and self._key == other._key

    def __hash__(self):
        return hash(self._key)


class _PositionError(_RefSummary):
    def __call__(self, t, y, tau):
        r = self.ref(t)
        return jnp.hypot(y.x_S - r[0], y.y_S - r[1])


class _HeadingError(_RefSummary):
    def __call__(self, t, y, tau):
        d = y.beta - self.ref(t)[2]
        return jnp.abs(d - (2.0 * math.pi) * jnp.round(d / (2.0 * math.pi)))


def position_error(ref: Callable, name: str = "path_deviation", reduce: str = "max") -> Summary:
    """Distance of S from a reference ``ref(t) -> [x, y, beta]`` (max over time by default).

    ``ref`` (a pytree of concrete numbers) is baked into the compiled program; summaries of
    equal references compare equal, so they reuse it.
    """
    return Summary(name, _PositionError(ref), reduce)


def heading_error(ref: Callable, name: str = "heading_deviation", reduce: str = "max") -> Summary:
    """``|beta - beta_ref(t)|`` wrapped to [0, pi] (max over time by default)."""
    return Summary(name, _HeadingError(ref), reduce)


def _peak_torque(t, y, tau):
    return jnp.max(jnp.abs(tau))


PEAK_TORQUE = Summary("peak_torque", _peak_torque, "max")
"""Max over time and wheels of ``|tau|`` [N m]."""
