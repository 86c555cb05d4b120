"""One design problem: the nominal robot, the limits and the noise, and the jitted functions of
a plan's optimiser coordinates ``u`` (3, 2, K) that the optimiser and the baseline call.

Everything that fixes a program's structure (the fit's ``Spec``, the targets, the limits, the
noise model, the criterion) is a static, hashable :class:`Static`; the numbers (the nominal
parameters, the grid, the coefficient scale) are traced arguments, so a second design of the
same structure reuses the compiled program.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp

import mecanum_jax as mj

from ._information import Setting, criterion, information, target_covariance
from ._limits import NAMES, usage
from ._path import path_of
from ._signals import signals

PENALTY_WEIGHT = 1e3  # limit penalty weight: a 3% overshoot costs about as much as a factor e^1 in det
PENALTY_START = 0.97  # the penalty starts below the limit, so the optimiser stays inside


@dataclasses.dataclass(frozen=True)
class Static:
    """The static part of a design problem (hashable: part of the jit cache key).

    Attributes:
        setting: the information computation's structure. limits: the checked limits.
        footprint: (length, width) [m]. noise: the sensor-noise model. criterion: its name.
        model: 'paper' or 'rolling'.
    """

    setting: Setting
    limits: Any
    footprint: tuple[float, float]
    noise: Any
    criterion: str
    model: str


@dataclasses.dataclass(frozen=True)
class Data:
    """The traced part of a design problem.

    Attributes:
        p: nominal ModelParams. t: (N,) grid [s]. scale: (3, K) coefficient scale.
        pose0: (3,) start pose. T: duration [s]. consts: the fit kernel's (refs, fixed, geo,
        sharp). Tmat: the targets' coordinate Jacobian. sharp: friction sharpness.
    """

    p: mj.ModelParams
    t: Any
    scale: Any
    pose0: Any
    T: Any
    consts: tuple
    Tmat: Any
    sharp: Any


jax.tree_util.register_dataclass(Data, data_fields=[f.name for f in dataclasses.fields(Data)],
                                 meta_fields=[])


def plan_signals(u, d: Data, st: Static):
    """The path and the nominal robot's signals of coordinates ``u``."""
    path = path_of(u, d.scale, d.pose0, d.T)
    return path, signals(path, d.p, d.t, st.model, d.sharp)


def max_usage(u, d: Data, st: Static):
    """(len(NAMES),) the largest used / allowed of each limit over the plan."""
    _, sig = plan_signals(u, d, st)
    use = usage(sig, st.limits, st.footprint)
    return jnp.stack([jnp.max(use[n]) for n in NAMES])


def loss(u, d: Data, st: Static):
    """Criterion plus the limit penalty (minimised), and the criterion alone."""
    _, sig = plan_signals(u, d, st)
    F, _ = information(sig, d.consts, st.setting, st.noise)
    cov_t = target_covariance(jnp.linalg.inv(F), d.Tmat, len(st.setting.targets.names))
    crit = criterion(cov_t, st.criterion)
    use = usage(sig, st.limits, st.footprint)
    pen = sum(jnp.mean(jax.nn.relu(use[n] - PENALTY_START) ** 2) + jax.nn.relu(jnp.max(use[n]) - 1.0) ** 2
              for n in NAMES)
    peak = jnp.stack([jnp.max(use[n]) for n in NAMES])
    return crit + PENALTY_WEIGHT * pen, (crit, peak)


_max_usage = jax.jit(max_usage, static_argnames=("st",))
jitted_signals = jax.jit(plan_signals, static_argnames=("st",))


def batched_max_usage(us, d: Data, st: Static):
    """``max_usage`` of a batch of coordinates (B, 3, 2, K) -> (B, len(NAMES)), one plan at a
    time (one compiled program whatever the batch size)."""
    return jnp.stack([_max_usage(u, d, st) for u in jnp.asarray(us)])


@functools.partial(jax.jit, static_argnames=("st",))
def batched_loss_and_grad(us, d: Data, st: Static):
    """Loss, criterion, largest usage of each limit and gradient of a batch of coordinates."""
    def one(u):
        (val, (crit, peak)), g = jax.value_and_grad(loss, has_aux=True)(u, d, st)
        return val, crit, peak, g

    return jax.vmap(one)(us)
