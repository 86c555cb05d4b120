"""One design problem: the nominal robot, the limits and the noise, and the jitted functions of
a plan's optimiser coordinates ``u`` (3, 2, K) that the optimiser and the baseline call.

Everything that fixes a program's structure (the fit's ``Spec``, the targets, the noise model,
the criterion, the optimisation grid's decimation) is a static, hashable `Static`; the
numbers (the nominal parameters, every limit, the footprint, the start pose, the grid and its
Fourier basis, the coefficient scale) are traced arguments (`Data`), so a second design of
the same structure, with other limits, reuses the compiled programs. The harmonics are too: a
family of K harmonics is computed on ``_path.family_width(K)`` columns with the first K active,
so every family up to that width is one program (the functions below take ``u`` of any K up to
the width, and pad it).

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
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

from ._criteria import criterion
from ._information import Setting, sandwich, target_covariance
from ._limits import NAMES, usage
from ._path import path_of
from ._signals import signals_of_samples

PENALTY_WEIGHT = 1e3  # limit penalty weight: a 3% overshoot costs about as much as a factor e^1 in det
PENALTY_START = 0.97  # the penalty starts below the limit, so the optimiser stays inside
LBFGS_MEMORY = 10  # L-BFGS's stored curvature pairs
QUADRATURE_RATE = 40.0  # [Hz] lowest rate of the information's grid while optimising


def decimation(rate: float, L: int) -> int:
    """The optimisation grid's ``q``: the largest divisor of the window length ``L`` [samples]
    with ``rate / q >= QUADRATURE_RATE`` (1: the log-rate grid itself)."""
    best = 1
    for q in range(1, L + 1):
        if L % q == 0 and rate / q >= QUADRATURE_RATE and L // q >= 4:
            best = q
    return best


class Bounds(NamedTuple):
    """The limits as traced numbers (what ``_limits.usage`` reads of a ``Limits``).

    Attributes:
        torque: torque limit [N m].
        torque_margin: the feedback margin (fraction).
        wheel_speed: [rad/s].
        speed: [m/s].
        yaw_rate: [rad/s].
        acceleration: [m/s^2].
        room: (2,) length, width [m].
    """

    torque: Any
    torque_margin: Any
    wheel_speed: Any
    speed: Any
    yaw_rate: Any
    acceleration: Any
    room: Any


def bounds_of(lim) -> Bounds:
    """The checked ``Limits`` as `Bounds` of float64 arrays."""
    return Bounds(*(jnp.asarray(getattr(lim, f), jnp.float64) for f in Bounds._fields))


@dataclasses.dataclass(frozen=True)
class Static:
    """The static part of a design problem (hashable: part of the jit cache key).

    Attributes:
        setting: the information computation's structure.
        noise: the sensor-noise model.
        criterion: the design criterion's name (``_criteria``).
        model: 'paper' or 'rolling'.
        q: the optimisation grid's decimation (module docstring).
        disturbance: the criterion's unexplained torque [N m] (``DesignOptions.disturbance``).
    """

    setting: Setting
    noise: Any
    criterion: str
    model: str
    q: int = 1
    disturbance: float = 0.0

    @property
    def criterion_noise(self):
        """The noise model of the criterion: the sensor's, with the disturbance as effort noise."""
        if not self.disturbance:
            return self.noise
        return dataclasses.replace(self.noise, effort_std=self.noise.effort_std + self.disturbance)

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
        scale: (3, Kmax) coefficient scale.
        pose0: (3,) start pose.
        T: duration [s].
        consts: the fit kernel's (refs, fixed, geo, sharp).
        Tmat: the targets' coordinate Jacobian.
        sharp: friction sharpness.
        basis: the grid's Fourier basis ``(cos, sin)``, each (N, Kmax) (``_path.basis``).
        bounds: the limits (`Bounds`).
        footprint: (2,) the robot's outline, length and width [m].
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
    bounds: Any = None
    footprint: Any = None


jax.tree_util.register_dataclass(Data, data_fields=[f.name for f in dataclasses.fields(Data)],
                                 meta_fields=[])


def width(d: Data) -> int:
    """The family's array width ``Kmax`` of a problem."""
    return int(d.scale.shape[-1])


def padded(u, d: Data):
    """``u`` (..., 3, 2, K) padded with zeros to (..., 3, 2, Kmax), and the (Kmax,) mask of its K
    harmonics."""
    u = np.asarray(u, dtype=np.float64)
    K, Kmax = u.shape[-1], width(d)
    if K > Kmax:
        raise ValueError(f"{K} harmonics on a family of width {Kmax}")
    pad = [(0, 0)] * (u.ndim - 1) + [(0, Kmax - K)]
    return np.pad(u, pad), (np.arange(Kmax) < K).astype(np.float64)


def _signals(u, mask, d: Data, st: Static, q: int = 1):
    path = path_of(u, d.scale, d.pose0, d.T, mask)
    cs = (d.basis[0][::q], d.basis[1][::q])
    return path, signals_of_samples(d.t[::q], *path.sample_basis(cs), d.p, st.model, d.sharp)


def loss(u, mask, d: Data, st: Static):
    """Criterion plus the limit penalty (minimised), and the criterion alone, on the
    optimisation grid (module docstring), of ``u`` (3, 2, Kmax) with the harmonics of ``mask``."""
    _, sig = _signals(u, mask, d, st, st.q)
    cov_z = sandwich(sig, d.consts, st.coarse, st.criterion_noise, weight=st.q)
    cov_t = target_covariance(cov_z, d.Tmat, len(st.setting.targets.names))
    crit = criterion(cov_t, st.criterion)
    use = usage(sig, d.bounds, d.footprint)
    pen = sum(jnp.mean(jax.nn.relu(use[n] - PENALTY_START) ** 2) + jax.nn.relu(jnp.max(use[n]) - 1.0) ** 2
              for n in NAMES)
    peak = jnp.stack([jnp.max(use[n]) for n in NAMES])
    return crit + PENALTY_WEIGHT * pen, (crit, peak)


_jitted_signals = jax.jit(_signals, static_argnames=("st", "q"))


def jitted_signals(u, d: Data, st: Static, q: int = 1):
    """The path (on ``Kmax`` harmonics, the last zero) and the nominal robot's signals of
    coordinates ``u`` (3, 2, K) on every ``q``-th sample (one compiled program per structure)."""
    u, mask = padded(u, d)
    return _jitted_signals(u, mask, d, st, q)


def plan_signals(u, d: Data, st: Static, q: int = 1):
    """`jitted_signals`'s path and signals (the same)."""
    return jitted_signals(u, d, st, q)


@functools.partial(jax.jit, static_argnames=("st", "q"))
def _scaled_max_usage(u, mask, cs, d: Data, st: Static, q: int = 1):
    path = path_of(u, d.scale, d.pose0, d.T, mask)
    pose, vel, acc = path.sample_basis((d.basis[0][::q], d.basis[1][::q]))
    dpose = pose - d.pose0

    def one(c):
        sig = signals_of_samples(d.t[::q], d.pose0 + c * dpose, c * vel, c * acc, d.p, st.model,
                                 d.sharp)
        use = usage(sig, d.bounds, d.footprint)
        return jnp.stack([jnp.max(use[n]) for n in NAMES])

    return jax.vmap(one)(cs)


def scaled_max_usage(u, cs, d: Data, st: Static, q: int = 1):
    """(G, len(NAMES)): the largest used / allowed of each limit over every ``q``-th sample of
    the plan ``c u`` (``u``: (3, 2, K)), for each factor ``c`` of ``cs`` (G,).

    The path is linear in ``u``, so the pose excursion, the velocity and the acceleration of
    ``c u`` are ``c`` times those of ``u``: one sampling of the path serves every factor.
    """
    u, mask = padded(u, d)
    return _scaled_max_usage(u, mask, jnp.asarray(cs, jnp.float64), d, st, q)


@functools.partial(jax.jit, static_argnames=("st",))
def _lbfgs(u0, mask, d: Data, st: Static, steps):
    import optax

    def f(u):
        val = loss(u, mask, d, st)[0]
        return jnp.where(jnp.isfinite(val), val, jnp.inf)

    opt = optax.lbfgs(memory_size=LBFGS_MEMORY)
    value_and_grad = optax.value_and_grad_from_state(f)

    def body(_, carry):
        u, state = carry
        val, g = value_and_grad(u, state=state)
        g = jnp.where(jnp.isfinite(g), g, 0.0) * mask
        upd, state = opt.update(g, state, u, value=val, grad=g, value_fn=f)
        return optax.apply_updates(u, upd * mask), state

    u, state = jax.lax.fori_loop(0, steps, body, (u0, opt.init(u0)))
    return u, loss(u, mask, d, st)


def lbfgs(u0, d: Data, st: Static, steps: int):
    """L-BFGS (optax, zoom line search) on `loss` from ``u0`` (3, 2, K), ``steps``
    iterations in one compiled loop (traced: one program for any count, any K up to the width).

    Returns:
        ``(u, value, crit, peak)``: the last iterate (3, 2, K), its penalised loss, its criterion
        and its largest usage of each limit on the optimisation grid.
    """
    K = np.shape(u0)[-1]
    up, mask = padded(u0, d)
    u, (val, (crit, peak)) = _lbfgs(up, mask, d, st, jnp.asarray(steps))
    return np.asarray(u)[..., :K], float(val), float(crit), np.asarray(peak)
