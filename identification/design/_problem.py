"""One design problem: the nominal robot, the limits and the noise, and the jitted functions of
a plan's optimiser coordinates ``u`` (3, 2, K) that the optimiser and the baseline call.

Everything that fixes a program's structure (the fit's ``Spec``, the targets, the limits, the
noise model, the criterion, the optimisation grid's decimation) is a static, hashable
`Static`; the numbers (the nominal parameters, the grid and its Fourier basis, the
coefficient scale) are traced arguments, so a second design of the same structure reuses the
compiled programs.

Two grids: the log-rate grid (every sample: the limits that are enforced, the prediction) and,
while optimising, every ``q``-th sample of it (``QUADRATURE_RATE``, about 40 Hz): the
information integrand ``sum_k J_k^T J_k`` is a sum over samples of a smooth function of time,
so ``q`` times the sum over every ``q``-th sample estimates it (the trapezoidal sensitivity
recurrence runs on the coarse step; the log-det moved by 0.03 on 30 s plans at 40-50 Hz), and
the limit penalty is evaluated there too. The final plan is scaled on the full grid, and its
prediction computed there.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp

import mecanum_jax as mj

from ._criteria import criterion
from ._information import Setting, information, target_covariance
from ._limits import NAMES, usage
from ._path import path_of
from ._signals import signals_of_samples

PENALTY_WEIGHT = 1e3  # limit penalty weight: a 3% overshoot costs about as much as a factor e^1 in det
PENALTY_START = 0.97  # the penalty starts below the limit, so the optimiser stays inside
QUADRATURE_RATE = 40.0  # [Hz] lowest rate of the information's grid while optimising


def decimation(rate: float, L: int) -> int:
    """The optimisation grid's ``q``: the largest divisor of the window length ``L`` [samples]
    with ``rate / q >= QUADRATURE_RATE`` (1: the log-rate grid itself)."""
    best = 1
    for q in range(1, L + 1):
        if L % q == 0 and rate / q >= QUADRATURE_RATE and L // q >= 4:
            best = q
    return best


@dataclasses.dataclass(frozen=True)
class Static:
    """The static part of a design problem (hashable: part of the jit cache key).

    Attributes:
        setting: the information computation's structure.
        limits: the checked limits.
        footprint: (length, width) [m].
        noise: the sensor-noise model.
        criterion: the design criterion's name (``_criteria``).
        model: 'paper' or 'rolling'.
        q: the optimisation grid's decimation (module docstring).
    """

    setting: Setting
    limits: Any
    footprint: tuple[float, float]
    noise: Any
    criterion: str
    model: str
    q: int = 1

    @property
    def coarse(self) -> Setting:
        """The information's structure on the optimisation grid."""
        s = self.setting
        return dataclasses.replace(s, spec=dataclasses.replace(s.spec, L=s.spec.L // self.q),
                                   rate=s.rate / self.q)


@dataclasses.dataclass(frozen=True)
class Data:
    """The traced part of a design problem.

    Attributes:
        p: nominal ModelParams.
        t: (N,) grid [s].
        scale: (3, K) coefficient scale.
        pose0: (3,) start pose.
        T: duration [s].
        consts: the fit kernel's (refs, fixed, geo, sharp).
        Tmat: the targets' coordinate Jacobian.
        sharp: friction sharpness.
        basis: the grid's Fourier basis ``(cos, sin)``, each (N, K) (``_path.basis``).
    """

    p: mj.ModelParams
    t: Any
    scale: Any
    pose0: Any
    T: Any
    consts: tuple
    Tmat: Any
    sharp: Any
    basis: tuple


jax.tree_util.register_dataclass(Data, data_fields=[f.name for f in dataclasses.fields(Data)],
                                 meta_fields=[])


def plan_signals(u, d: Data, st: Static, q: int = 1):
    """The path and the nominal robot's signals of coordinates ``u`` on every ``q``-th sample."""
    path = path_of(u, d.scale, d.pose0, d.T)
    cs = (d.basis[0][::q], d.basis[1][::q])
    return path, signals_of_samples(d.t[::q], *path.sample_basis(cs), d.p, st.model, d.sharp)


def loss(u, d: Data, st: Static):
    """Criterion plus the limit penalty (minimised), and the criterion alone, on the
    optimisation grid (module docstring)."""
    _, sig = plan_signals(u, d, st, st.q)
    F, _ = information(sig, d.consts, st.coarse, st.noise, weight=st.q)
    cov_t = target_covariance(jnp.linalg.inv(F), d.Tmat, len(st.setting.targets.names))
    crit = criterion(cov_t, st.criterion)
    use = usage(sig, st.limits, st.footprint)
    pen = sum(jnp.mean(jax.nn.relu(use[n] - PENALTY_START) ** 2) + jax.nn.relu(jnp.max(use[n]) - 1.0) ** 2
              for n in NAMES)
    peak = jnp.stack([jnp.max(use[n]) for n in NAMES])
    return crit + PENALTY_WEIGHT * pen, (crit, peak)


jitted_signals = jax.jit(plan_signals, static_argnames=("st", "q"))


@functools.partial(jax.jit, static_argnames=("st", "q"))
def scaled_max_usage(u, cs, d: Data, st: Static, q: int = 1):
    """(G, len(NAMES)): the largest used / allowed of each limit over every ``q``-th sample of
    the plan ``c u``, for each factor ``c`` of ``cs`` (G,).

    The path is linear in ``u``, so the pose excursion, the velocity and the acceleration of
    ``c u`` are ``c`` times those of ``u``: one sampling of the path serves every factor.
    """
    path = path_of(u, d.scale, d.pose0, d.T)
    pose, vel, acc = path.sample_basis((d.basis[0][::q], d.basis[1][::q]))
    dpose = pose - d.pose0

    def one(c):
        sig = signals_of_samples(d.t[::q], d.pose0 + c * dpose, c * vel, c * acc, d.p, st.model,
                                 d.sharp)
        use = usage(sig, st.limits, st.footprint)
        return jnp.stack([jnp.max(use[n]) for n in NAMES])

    return jax.vmap(one)(cs)


@functools.partial(jax.jit, static_argnames=("st",))
def adam(u0, d: Data, st: Static, steps, learning_rate):
    """Adam (optax) from every start of ``u0`` (B, 3, 2, K) on `loss`, all starts in one
    vmapped step and every step in one compiled loop.

    Args:
        u0: the starts.
        d: the problem's traced part.
        st: its static part.
        steps: Adam steps (traced).
        learning_rate: Adam's step size (traced).

    Returns:
        ``(best_u, best_crit, last_u)``: each start's best iterate that kept every limit on the
        optimisation grid (criterion inf if none did), and its last iterate.
    """
    import optax

    opt = optax.adam(learning_rate)

    def one(u):
        (val, (crit, peak)), g = jax.value_and_grad(loss, has_aux=True)(u, d, st)
        return crit, peak, g

    def body(_, carry):
        u, state, best_u, best_c = carry
        crit, peak, g = jax.vmap(one)(u)
        better = jnp.all(peak <= 1.0, axis=1) & (crit < best_c)
        best_u = jnp.where(better[:, None, None, None], u, best_u)
        best_c = jnp.where(better, crit, best_c)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        upd, state = opt.update(g, state, u)
        return optax.apply_updates(u, upd), state, best_u, best_c

    u0 = jnp.asarray(u0)
    carry = (u0, opt.init(u0), u0, jnp.full(u0.shape[0], jnp.inf, u0.dtype))
    u, _, best_u, best_c = jax.lax.fori_loop(0, steps, body, carry)
    return best_u, best_c, u
