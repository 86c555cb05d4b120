"""The batched time loop's engine, shared by its two drivers: [`rollout`][mecanum_jax.montecarlo.rollout]
(``_rollout``: one call over all the steps) and ``rollout_segments`` (``_segments``: calls of a
fixed number of steps).

* `prepare`: the batch cast, padded to whole tiles and sharded, before the jitted loop;
* `freeze` / `thaw`: pytrees of axes as static arguments of jit;
* `params_layout`, `start_layout`: the parameters and the first state in the
  internal (structure-of-arrays) layout, the state's rates the model's own
  (``Model.project_rates``);
* `torque_fn`, `summary_fns`, `step_fns`: the torque, the summaries and the
  right-hand side of a step in that layout (``forward_dynamics`` (3.29) or the rolling model,
  ``forward_kinematics`` (2.15)-(2.18), the rotation (3.31)-(3.32));
* `tabulates`, `rows_at`: whether the time-only parts are tabulated, and a step's rows;
* `outcome`: the final state, robot index leading, and each robot's status.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax import lax
from jax.sharding import NamedSharding

from mecanum_jax import Model, State, forward_kinematics
from mecanum_jax.internal import combine, partition, split_smoothing

from . import _tiling as tl
from ._controller import TimeSplit
from ._sincos import sincos_of, to_world
from ._statistics import DIVERGED, OK
from ._summaries import reduce_update

MAX_TABLE_ROWS = 1 << 19  # stage times tabulated at most (longer rollouts evaluate per stage)


def tabulates(n_steps: int) -> bool:
    """Whether the time-only parts of ``n_steps`` steps are tabulated (their ``2 n_steps + 3``
    half-step rows fit `MAX_TABLE_ROWS`) rather than evaluated per stage."""
    return 2 * n_steps + 3 <= MAX_TABLE_ROWS


class Prepared(NamedTuple):
    """The batch laid out for the jitted loop (`prepare`)."""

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


def prepare(p, state0, tau, tau_args, b, n_steps, smoothing, batched_tau, execution, tile) -> Prepared:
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
        split = "table" if tabulates(n_steps) else "stage"
    return Prepared(p, state0, dyn, static, p_axes, d_axes, kind, sharp, dtype, n_tiles, n_pad, split)


class Frozen(tuple):
    """A hashable stand-in for a pytree of axes (static argument of jit)."""


def freeze(axes):
    """A hashable `Frozen` of a pytree of axes; `thaw` gives the pytree back."""
    leaves, treedef = jax.tree.flatten(axes)
    return Frozen((treedef, tuple(leaves)))


def thaw(frozen):
    """The pytree of axes that `freeze` froze."""
    treedef, leaves = frozen
    return jax.tree.unflatten(treedef, list(leaves))


def rows_at(tables, n):
    """The table rows of step n: half-steps 2n, 2n + 1, 2n + 2 (times t, t + dt/2, t + dt)."""
    return jax.tree.map(lambda x: lax.dynamic_slice_in_dim(x, 2 * n, 3, axis=0), tables)


def _soa(row, c):
    """Stage c's row (c in 0, 0.5, 1) of a step's rows, each leaf with a trailing robot axis of
    1 so that it broadcasts against the internal layout."""
    return jax.tree.map(lambda x: x[round(2 * c)][..., None], row)


def torque_fn(dyn, static, d_axes, batched_tau, dtype, split):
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


def summary_fns(summaries, tabulated):
    """Per summary, ``f(t, row, y, tau)`` in the internal layout (``row``: its table row)."""
    fns = []
    for s, tab in zip(summaries, tabulated, strict=True):
        if tab:
            fns.append(lambda t, row, y, tau, f=s.fn.from_table: f(row, y, tau))
        else:
            vm = jax.vmap(s.fn, in_axes=(None, -1, -1))
            fns.append(lambda t, row, y, tau, vm=vm: vm(t, y, tau))
    return fns


def step_fns(ps, torque, s_fns, summaries, model, smoothing, fast_trig, dtype, t0, dt):
    """``rates(y, (n, rows), c)``: the state's rates and torque at stage c of step n (the
    integrator's right-hand side), and ``observe(acc, y, (n, rows), tau)``: the running peak wheel
    rate and summaries updated with instant n, in the internal (structure-of-arrays) layout."""

    def rates(y, step, c):
        n, rows = step
        row = None if rows is None or rows[0] is None else _soa(rows[0], c)
        tau_nc = torque(t0 + (n.astype(dtype) + c) * dt, row, y)
        ddphi = model.forward_dynamics(ps, y.dphi, tau_nc, smoothing)  # (3.29) / rolling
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



def params_layout(p, p_axes):
    """The prepared parameters (`prepare`) in the internal layout: a leaf per robot
    (axis 0 in ``p_axes``, the pytree of robot axes; -1: shared) becomes ``(n,)`` or ``(4, n)``."""
    return jax.tree.map(lambda x, a: tl.to_soa(x, a == 0), p, p_axes)


def start_layout(ps, state0, model: Model):
    """The prepared first state in the internal layout (leaves ``(n,)``, ``(4, n)``), its rates
    the model's own (``Model.project_rates``: the rolling model's in the range of J), as
    [`simulate`][mecanum_jax.simulate] starts.

    Args:
        ps: the parameters in the internal layout (`params_layout`).
        state0: the prepared first state, every leaf per robot (robot index leading).
        model: the robots' model.

    Returns:
        The first [`State`][mecanum_jax.State] in the internal layout.
    """
    y0 = jax.tree.map(lambda x: tl.to_soa(x, True), state0)
    return dataclasses.replace(y0, dphi=model.project_rates(ps, y0.dphi))


def outcome(y_end, peak, max_rate):
    """``(final, status)``: the last state with the robot index leading, and per robot ``OK`` or
    ``DIVERGED`` (a non-finite state or peak wheel rate, or a peak above ``max_rate``)."""
    finite = jnp.isfinite(peak)
    for leaf in jax.tree.leaves(y_end):
        finite = finite & jnp.all(jnp.isfinite(leaf).reshape(-1, leaf.shape[-1]), axis=0)
    status = jnp.where(finite & (peak <= max_rate), OK, DIVERGED).astype(jnp.int32)
    final = jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), y_end)
    return final, status
