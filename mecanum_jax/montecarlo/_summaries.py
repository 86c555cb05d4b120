"""Per-robot outcomes of a rollout, reduced over time in the scan carry (nothing of size
robots x steps is kept): [`Summary`][mecanum_jax.montecarlo.Summary], the reference errors and the peak torque."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax import OptionError
from mecanum_jax.internal import node_types

from ._reference import wrap_angle

REDUCTIONS = ("max", "min", "mean", "final")


@dataclasses.dataclass(frozen=True)
class Summary:
    """A per-robot outcome reduced over the instants ``t0, t0 + dt, ..., t0 + n_steps dt``.

    Attributes:
        name: key in `RolloutResult.summaries`.
        fn: ``fn(t, state, tau) -> scalar`` for one robot (``state`` a [`State`][mecanum_jax.State] with
            (4,) wheel leaves, ``tau`` the (4,) torque of the step's first stage). It is vmapped
            over the batch; it must be a pure JAX function (it is static for ``jax.jit``: define
            it once). A ``fn`` that also has ``time_table(t)`` and ``from_table(row, state,
            tau)`` ([`TimeSplit`][mecanum_jax.montecarlo.TimeSplit]) gets its time-only part
            tabulated once before the time loop.
        reduce: 'max', 'min', 'mean' or 'final'.
    """

    name: str
    fn: Callable
    reduce: str = "max"

    def __post_init__(self):
        if self.reduce not in REDUCTIONS:
            raise OptionError(f"Summary({self.name!r}).reduce", self.reduce,
                              "must be one of " + ", ".join(REDUCTIONS))


def reduce_init(reduce: str, like):
    """The neutral start of a reduction, shaped like ``like``."""
    if reduce == "max":
        return jnp.full_like(like, -jnp.inf)
    if reduce == "min":
        return jnp.full_like(like, jnp.inf)
    return jnp.zeros_like(like)


def reduce_update(reduce: str, acc, x):
    """One instant ``x`` folded into the reduction ``acc``."""
    if reduce == "max":
        return jnp.maximum(acc, x)
    if reduce == "min":
        return jnp.minimum(acc, x)
    if reduce == "mean":
        return acc + x
    return x  # final


def value_key(tree):
    """A hashable key of a pytree by value (treedef, node types and leaf bytes)."""
    leaves, treedef = jax.tree.flatten(tree)
    vals = []
    for x in leaves:
        a = np.asarray(x)
        vals.append((a.dtype.str, a.shape, a.tobytes()) if a.dtype != object else x)
    return treedef, node_types(treedef), tuple(vals)


class _RefSummary:
    """Base of summaries of a reference: equal (one compilation) when the references are equal.

    The reference pose is the time-only part (``time_table``), tabulated by ``rollout``.
    """

    def __init__(self, ref):
        self.ref = ref
        self._key = (type(self), value_key(ref))

    def __eq__(self, other):
        return isinstance(other, _RefSummary) and self._key == other._key

    def __hash__(self):
        return hash(self._key)

    def time_table(self, t):
        return self.ref(t)

    def __call__(self, t, y, tau):
        return self.from_table(self.time_table(t), y, tau)


class _PositionError(_RefSummary):
    def from_table(self, r, y, tau):
        return jnp.hypot(y.x_S - r[0], y.y_S - r[1])


class _HeadingError(_RefSummary):
    def from_table(self, r, y, tau):
        return jnp.abs(wrap_angle(y.beta - r[2]))


def position_error(ref: Callable, name: str = "path_deviation", reduce: str = "max") -> Summary:
    """Distance of S from a reference ``ref(t) -> [x, y, beta]`` (max over time by default).

    ``ref`` (a pytree of concrete numbers) is baked into the compiled program; summaries of
    equal references compare equal, so they reuse it.

    Args:
        ref: the reference pose ``ref(t) -> [x, y, beta]`` [m, m, rad].
        name: the outcome's name in the results.
        reduce: 'max', 'min', 'mean' or 'final' over time.

    Returns:
        A [`Summary`][mecanum_jax.montecarlo.Summary] of the distance [m].
    """
    return Summary(name, _PositionError(ref), reduce)


def heading_error(ref: Callable, name: str = "heading_deviation", reduce: str = "max") -> Summary:
    """``|beta - beta_ref(t)|`` wrapped to [0, pi] (max over time by default).

    Args:
        ref: the reference pose ``ref(t) -> [x, y, beta]`` [m, m, rad].
        name: the outcome's name in the results.
        reduce: 'max', 'min', 'mean' or 'final' over time.

    Returns:
        A [`Summary`][mecanum_jax.montecarlo.Summary] of the heading error [rad].
    """
    return Summary(name, _HeadingError(ref), reduce)


def _peak_torque(t, y, tau):
    return jnp.max(jnp.abs(tau))


PEAK_TORQUE = Summary("peak_torque", _peak_torque, "max")
"""Max over time and wheels of ``|tau|`` [N m]."""
