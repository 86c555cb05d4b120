"""The paper's own check (Section 5 of [HR2017]): inverse then forward dynamics along a line.

Along the straight line at angle alpha with constant beta (5.1), with the speed profile (4.1):
inverse kinematics (2.9) and the set wheel accelerations give the torques by inverse dynamics
(3.28); integrating the forward dynamics with those torques, in wheel space (3.29) and in the
platform form (3.48)-(3.50), must return the set path. The paper reports errors "of order
1e-5 m"; in float64 with RK4 at dt = 1e-3 the errors are of order 1e-12 m.

The profile (4.1) is not exactly zero at t = 0 (about 2.3e-5 m/s with the defaults), so
starting from rest, as the paper's initial values say, leaves an offset of order 1e-6 m that no
step size removes; ``from_rest=True`` shows it.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike, DTypeLike

from ._checks import check_finite, check_positive
from ._dynamics import inverse_dynamics
from ._errors import OptionError
from ._friction import Smoothing
from ._params import ModelParams
from ._section5 import MAX_STEPS as MAX_STEPS  # duration / dt at most
from ._simulate import simulate, simulate_platform
from ._state import State, Trajectory
from ._trajectories import (
    ALPHA_SECTION5,
    BETA_SECTION5,
    C_PROFILE,
    DURATION,
    T_H,
    T_R,
    V_UST,
    PathPoint,
    path_wheel_kinematics,
    section5_path,
)


@dataclasses.dataclass(frozen=True)
class PathSpec:
    """The Section 5 path and profile constants of [HR2017], (4.1) and (5.1).

    Attributes:
        alpha: angle of the straight path ``y = tan(alpha) x`` [rad] (default pi/6).
        beta: the platform's constant heading [rad] (default -pi/4).
        v_ust: steady speed of S [m/s] (default 0.5; the paper omits it).
        c: steepness of the speed profile's ramps [1/s] (default 5).
        t_r: time of the speed-up ramp [s] (default 2).
        t_h: time of the braking ramp [s] (default 8).
        duration: length of the run [s] (default 10).
    """

    alpha: float = ALPHA_SECTION5
    beta: float = BETA_SECTION5
    v_ust: float = V_UST
    c: float = C_PROFILE
    t_r: float = T_R
    t_h: float = T_H
    duration: float = DURATION

    def point(self, t: ArrayLike) -> PathPoint:
        return section5_path(t, self.alpha, self.beta, self.v_ust, self.c, self.t_r, self.t_h)




def check_section5(spec: PathSpec, dt: float, name: Callable[[str], str] | None = None) -> int:
    """Check the path constants and the step of a Section 5 check; return the number of steps.

    Args:
        spec: the path and profile constants.
        dt: the integrator step [s].
        name: how messages name a field of ``spec`` or ``"dt"`` (default ``spec.alpha``,
            ``dt``; the ``paper`` command passes its flags, ``--alpha``, ``--dt``).

    Raises:
        OptionError: ``dt``, ``v_ust``, ``c`` or ``duration`` not finite and > 0, an angle or
            time not finite, ``t_h <= t_r`` (braking must follow acceleration), or ``duration``
            not between ``dt`` and ``MAX_STEPS`` steps.
    """
    name = name or (lambda f: f if f == "dt" else f"spec.{f}")
    check_positive(name("dt"), dt)
    for f in ("v_ust", "c", "duration"):
        check_positive(name(f), getattr(spec, f))
    for f in ("alpha", "beta", "t_r", "t_h"):
        check_finite(name(f), getattr(spec, f))
    if not spec.t_h > spec.t_r:
        raise OptionError(name("t_h"), spec.t_h, f"must be > {name('t_r')} ({spec.t_r:g} s): braking follows "
                          "acceleration")
    if not dt <= spec.duration <= dt * MAX_STEPS:
        raise OptionError(name("duration"), spec.duration, f"must be between {name('dt')} ({dt:g} s) and "
                          f"{MAX_STEPS:,} steps of it ({dt * MAX_STEPS:g} s)")
    return max(int(round(spec.duration / dt)), 1)


@dataclasses.dataclass
class CheckResult:
    """Set path, the two forward-dynamics solutions and their maximum errors."""

    t: Any
    set_pose: Any  # (T, 3) x_S, y_S, beta
    set_vel: Any  # (T, 3)
    dphi: Any  # (T, 4) set wheel rates
    ddphi: Any  # (T, 4) set wheel accelerations
    tau: Any  # (T, 4) torques from inverse dynamics (3.28)
    wheel: Trajectory  # forward dynamics in wheel space (3.29)
    platform: Trajectory  # forward dynamics in the platform form (3.48)-(3.50)
    errors: dict[str, dict[str, float]]  # form -> quantity -> max |error|


@functools.partial(jax.tree_util.register_dataclass, data_fields=["p", "smoothing"], meta_fields=["spec", "model"])
@dataclasses.dataclass(frozen=True)
class _Section5Torque:
    """The torque of the Section 5 check, ``tau(t, state)``: inverse dynamics (3.28) along the set
    path. A pytree with the parameters and the smoothing (a name or a number, which
    [`simulate`][mecanum_jax.simulate] keeps static, or an array) as leaves and the (hashable) path as static data:
    [`simulate`][mecanum_jax.simulate] compiles it once for every parameter set and start on one path (a closure
    would be a new static argument, so a new compilation, at every call)."""

    p: ModelParams
    spec: PathSpec
    model: str = "paper"
    smoothing: Smoothing = "paper"

    def __call__(self, t: Any, state: Any = None) -> Any:
        dphi, ddphi = path_wheel_kinematics(self.p, self.spec.point(t))
        return inverse_dynamics(self.p, dphi, ddphi, self.model, self.smoothing)  # (3.28)


def section5_torque(p: ModelParams, spec: PathSpec, model: str = "paper",
                    smoothing: Smoothing = "paper") -> _Section5Torque:
    """The torque of the Section 5 check as a function of time, ``tau(t, state)``."""
    return _Section5Torque(p, spec, model, smoothing)


def section5_check(
    p: ModelParams, spec: PathSpec = PathSpec(), dt: float = 1e-3, integrator: str = "rk4",
    dtype: DTypeLike | None = None, from_rest: bool = False, hold: str | None = None,
    smoothing: Smoothing = "paper",
) -> CheckResult:
    """Run the paper's check.

    Args:
        p: parameters (the paper's: ``ModelParams.paper()``).
        spec: path and profile constants.
        dt: integrator step [s].
        integrator: 'rk4', 'heun' or 'euler'.
        dtype: float dtype of the run (default: JAX's default float).
        from_rest: start at rest, as the paper states, instead of the set state at t = 0.
        hold: None to give the torque as a function of time (evaluated at every stage); 'zoh' or
            'linear' to sample it at dt and hold it (cannot reach the function's accuracy).
        smoothing: sgn approximation in both inverse and forward dynamics.

    Raises:
        OptionError: a constant of ``spec`` or ``dt`` out of range (`check_section5`), or a
            bad option or parameter (as [`simulate`][mecanum_jax.simulate]).
    """
    n = check_section5(spec, dt)
    dtype = dtype or jnp.zeros(()).dtype
    p = p.astype(dtype)
    t = jnp.arange(n + 1, dtype=dtype) * jnp.asarray(dt, dtype)
    pt = jax.vmap(spec.point)(t)
    dphi, ddphi = jax.vmap(lambda q: path_wheel_kinematics(p, q))(pt)
    tau_fn = section5_torque(p, spec, smoothing=smoothing)
    taus = jax.vmap(tau_fn)(t)
    start = jnp.zeros(4, dtype) if from_rest else dphi[0]
    state0 = State(jnp.zeros(4, dtype), start, pt.pose[0, 0], pt.pose[0, 1], pt.pose[0, 2])
    tau = tau_fn if hold is None else taus
    kw = dict(integrator=integrator, smoothing=smoothing, hold=hold or "zoh")
    wheel = simulate(p, state0, tau, jnp.asarray(dt, dtype), n, **kw)
    platform = simulate_platform(p, state0, tau, jnp.asarray(dt, dtype), n, **kw)
    errors = {name: _errors(tr, pt) for name, tr in (("wheel", wheel), ("platform", platform))}
    return CheckResult(t, pt.pose, pt.vel, dphi, ddphi, taus, wheel, platform, errors)


def _errors(tr: Trajectory, pt) -> dict[str, float]:
    sim_pose = jnp.stack([tr.x_S, tr.y_S, tr.beta], axis=-1)
    e_pose = jnp.max(jnp.abs(sim_pose - pt.pose), axis=0)
    e_vel = jnp.max(jnp.abs(tr.v_world - pt.vel), axis=0)
    names = ("x_S", "y_S", "beta", "dx_S", "dy_S", "dbeta")
    return {k: float(v) for k, v in zip(names, [*e_pose, *e_vel], strict=True)}
