"""Fixed-step integration in ``lax.scan``: ``vector_field``, ``step``, ``simulate``,
``simulate_platform``.

Integrators (``_runge_kutta``): ``"rk4"`` (classical, 4th order), ``"heun"`` (2nd order),
``"euler"`` (1st order). The model (``_models``) gives the dynamics and the start: ``simulate``
starts from ``Model.project_rates`` of the given rates.

Torque input, ``tau``:

* a callable ``tau(t, state)`` (or ``tau(t, state, tau_args)``), evaluated at every integrator
  stage: a controller can be closed around the robot, and a smooth torque keeps RK4's 4th order;
* an array of samples of shape (n_samples, 4) at period ``sample_dt`` (default ``dt``), sample
  ``j`` applying from ``t0 + j sample_dt``, with ``hold="zoh"`` (each sample held until the next,
  as a motor controller applies a command: exactly what a log records) or ``hold="linear"``;
* a constant (4,) array.

Accuracy of a hold: a zero-order hold of a smoothly varying torque is a different input, off by
``O(sample_dt)``, so against the smooth torque the error of any integrator is first order in the
sample period; a linear hold is second order (the README gives the figures on the Section 5
path, which ``tests/test_simulate.py::test_hold_accuracy_on_section5_path`` checks). Integrating
a held input is itself exact to the integrator's order when the steps do not straddle a sample
edge (choose ``sample_dt`` a multiple of ``dt``).

Callables and other non-array leaves of ``tau`` are static for ``jax.jit``: define the torque
function once and reuse it; a new lambda per call compiles anew.

Checks: ``step``, ``simulate`` and ``simulate_platform`` check their arguments where Python
values enter (``OptionError``, one line naming the argument and its allowed range): the options,
every shape, and every concrete number (``dt`` > 0, parameters > 0, finite state and torques,
samples that cover the steps asked for). Traced values (under ``jit``, ``vmap``, ``grad``) pass
unchecked: shapes are still checked at trace time, values are the tracer's owner's business.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from jax import lax
from jax.typing import ArrayLike

from ._checks import check_finite, check_shape
from ._dynamics import platform_rates
from ._friction import Smoothing, split_smoothing
from ._kinematics import body_to_world, forward_kinematics, inverse_kinematics, world_to_body
from ._models import Model, model_of
from ._params import ModelParams
from ._pytree_split import combine, partition
from ._runge_kutta import explicit_step
from ._simulate_args import HOLDS as HOLDS
from ._simulate_args import INTEGRATORS as INTEGRATORS
from ._simulate_args import check_call, check_options, check_time, prepare
from ._state import State, Trajectory

Torque = Any  # a callable tau(t, state[, tau_args]), an (n_samples, 4) or a (4,) array [N m]
"""The torque input of [`simulate`][mecanum_jax.simulate] [N m]: a callable ``tau(t, state)`` (or
``tau(t, state, tau_args)``) giving the four wheel torques at each integrator stage, an ``(n_samples, 4)`` array of
samples (held or interpolated, ``hold``), or a constant ``(4,)`` array."""

_ZOH_NUDGE = 1e-3  # fraction of a step: stages at a step's end see the held value of that step


def _torque_source(tau, tau_args, hold, sample_dt, dt, t0, dtype):
    """A function (n, c, y) -> tau at the stage time t0 + (n + c) dt."""
    if callable(tau):
        if tau_args is None:
            return lambda n, c, y: tau(t0 + (n.astype(dtype) + c) * dt, y)
        return lambda n, c, y: tau(t0 + (n.astype(dtype) + c) * dt, y, tau_args)
    tau = jnp.asarray(tau)
    if tau.ndim == 1:
        return lambda n, c, y: tau
    ns = tau.shape[0]
    ratio = dt / sample_dt
    if hold == "zoh":

        def zoh(n, c, y):
            u = (n.astype(dtype) + c + (0.5 - c) * _ZOH_NUDGE) * ratio
            return tau[jnp.clip(jnp.floor(u).astype(jnp.int32), 0, ns - 1)]

        return zoh

    def linear(n, c, y):
        u = (n.astype(dtype) + c) * ratio
        i = jnp.clip(jnp.floor(u).astype(jnp.int32), 0, max(ns - 2, 0))
        w = jnp.clip(u - i.astype(dtype), 0.0, 1.0)
        return (1.0 - w) * tau[i] + w * tau[jnp.minimum(i + 1, ns - 1)]

    return linear


def _wheel_rates(p, y: State, tau, model: Model, smoothing):
    ddphi = model.forward_dynamics(p, y.dphi, tau, smoothing)  # (3.29) or the rolling model
    vw = body_to_world(y.beta, forward_kinematics(p, y.dphi))  # (2.15), (3.31)-(3.32)
    return State(y.dphi, ddphi, vw[0], vw[1], vw[2]), ddphi


def _wheel_stages(p, source, model: Model, smoothing):
    """The stage function ``(y, n, c) -> (dy/dt, (ddphi, tau))`` of the wheel-space model."""

    def wheel_stage(y, n, c):
        tau_nc = source(n, c, y)
        dy, ddphi = _wheel_rates(p, y, tau_nc, model, smoothing)
        return dy, (ddphi, tau_nc)

    return wheel_stage


def vector_field(
    t: ArrayLike, y: State, args: tuple[ModelParams, Any], *, model: str | Model = "paper",
    smoothing: Smoothing = "paper",
) -> State:
    """Right-hand side ``dy/dt`` of the wheel-space model, in the form diffrax takes.

    Args:
        t: time [s].
        y: a [`State`][mecanum_jax.State].
        args: ``(p, tau)`` with ``p`` a [`ModelParams`][mecanum_jax.ModelParams] and ``tau`` a (4,) torque array [N m]
            or a callable ``tau(t, y)``.
        model: 'paper' or 'rolling', or a [`Model`][mecanum_jax.Model] (keyword; bind it with ``functools.partial``).
        smoothing: sgn approximation of the friction ([`friction_torque`][mecanum_jax.friction_torque]; keyword).

    Returns:
        A [`State`][mecanum_jax.State] of rates (``phi`` slot holds dphi, ``dphi`` slot holds ddphi, ...).

    Example:
        ``diffrax.ODETerm(functools.partial(vector_field, model="rolling"))``.
    """
    p, tau = args
    tau_t = tau(t, y) if callable(tau) else tau
    return _wheel_rates(p, y, tau_t, model_of(model), smoothing)[0]


def _resolve_dtype(state0) -> Any:
    return jnp.result_type(*jax.tree.leaves(state0))


def step(
    p: ModelParams, state: State, t: ArrayLike, dt: ArrayLike, tau: Torque, *, model: str | Model = "paper",
    integrator: str = "rk4", smoothing: Smoothing = "paper", tau_args: Any = None,
) -> State:
    """One integrator step of the wheel-space model from time t (pure; jit or vmap it).

    ``jax.jacfwd`` of this function with respect to ``state`` linearises the dynamics (LQR, MPC).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        state: the [`State`][mecanum_jax.State] at time ``t``.
        t: time at the start of the step [s].
        dt: step [s].
        tau: a (4,) torque array [N m] held over the step, or a callable
            ``tau(t, state[, tau_args])`` evaluated at every stage.
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS]), or a [`Model`][mecanum_jax.Model].
        integrator: 'rk4', 'heun' or 'euler'.
        smoothing: sgn approximation of the friction ([`friction_torque`][mecanum_jax.friction_torque]).
        tau_args: pytree passed as the third argument of a callable ``tau``.

    Returns:
        The [`State`][mecanum_jax.State] at ``t + dt``.

    Raises:
        OptionError: a bad option, shape or concrete value (``dt`` <= 0 or NaN, a parameter out
            of range, a non-finite state or torque); traced values are not checked.

    Examples:
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> s0 = mj.State.from_body(p, jnp.array([0.3, 0.0, 0.0]))
        >>> s1 = mj.step(p, s0, 0.0, 1e-3, jnp.full(4, 0.02))  # the state 1 ms later
        >>> s1.dphi.shape
        (4,)
    """
    check_options(model, integrator, "zoh")
    check_call(p, state, smoothing, "state")
    check_time("dt", dt, positive=True)
    check_time("t", t)
    if not callable(tau):
        check_finite("tau", check_shape("tau", tau, (4,)))
    dtype = _resolve_dtype(state)
    source = _torque_source(tau, tau_args, "zoh", dt, dt, t, dtype)
    stage = _wheel_stages(p, source, model_of(model), smoothing)
    return explicit_step(stage, state, jnp.zeros((), jnp.int32), dt, integrator)[0]


def _integrate(rates, y0, n_steps, dt, integrator, save_every, remat):
    """Scan the step; returns saved states (time leading, n_steps/save_every + 1) and aux."""

    def one(y, n):
        return explicit_step(rates, y, n, dt, integrator)

    if remat:
        one = jax.checkpoint(one)

    def block(carry, _):
        y, n = carry
        if save_every == 1:
            y1, aux = one(y, n)
            return (y1, n + 1), (y, aux)
        # the block's save_every steps in one loop, whose body is the step's only copy in the
        # program (a first step outside the loop, for its aux, doubled the code to compile); the
        # aux of the saved instant (the first step's) is kept by a select
        aux0 = jax.tree.map(lambda a: jnp.zeros(a.shape, a.dtype), jax.eval_shape(lambda: one(y, n)[1]))

        def inner(c, i):
            y_, n_, a = c
            y_next, aux_ = one(y_, n_)
            a = jax.tree.map(lambda new, old: jnp.where(i == 0, new, old), aux_, a)
            return (y_next, n_ + 1, a), None

        (y1, n1, aux), _ = lax.scan(inner, (y, n, aux0), jnp.arange(save_every))
        return (y1, n1), (y, aux)

    if remat and save_every > 1:
        block = jax.checkpoint(block)
    n0 = jnp.zeros((), jnp.int32)
    (y_end, n_end), (ys, auxs) = lax.scan(block, (y0, n0), None, length=n_steps // save_every)
    _, aux_end = rates(y_end, n_end, 0.0)
    cat = lambda a, b: jnp.concatenate([a, b[None]], axis=0)  # noqa: E731
    return jax.tree.map(cat, ys, y_end), jax.tree.map(cat, auxs, aux_end)


def simulate(
    p: ModelParams, state0: State, tau: Torque, dt: ArrayLike, n_steps: int | None = None, *,
    model: str | Model = "paper", integrator: str = "rk4", smoothing: Smoothing = "paper", hold: str = "zoh",
    sample_dt: ArrayLike | None = None, save_every: int = 1, remat: bool = False, tau_args: Any = None,
    t0: ArrayLike = 0.0,
) -> Trajectory:
    """Integrate the wheel-space dynamics (3.29) (or the rolling model) with the pose of S.

    Args:
        p: parameters (pytree; vmap over it for many robots).
        state0: initial [`State`][mecanum_jax.State]. Its dphi is projected onto the model's rates
            (``Model.project_rates``): for ``model="rolling"`` onto the range of J (the rolling
            model has three degrees of freedom).
        tau: torque input [N m]: a callable ``tau(t, state)`` (or ``tau(t, state, tau_args)``)
            evaluated at every integrator stage (a controller closed around the robot); an
            array of samples (n_samples, 4) at period ``sample_dt``, sample j applying from
            ``t0 + j sample_dt`` and held as ``hold`` says; or a constant (4,) array. A
            callable is static for ``jax.jit``: define it once and reuse it.
        dt: integrator step [s].
        n_steps: number of steps (default for samples: their span divided by dt).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS]), or a [`Model`][mecanum_jax.Model].
        integrator: 'rk4', 'heun' or 'euler'.
        smoothing: sgn approximation (``friction_torque``); a number is traced, so changing it
            does not recompile.
        hold: 'zoh' or 'linear' for sampled torques.
        sample_dt: sample period of ``tau`` samples (default dt).
        save_every: save every k-th step (k must divide n_steps).
        remat: ``jax.checkpoint`` each step (and each block of ``save_every`` steps), so a
            reverse-mode gradient stores only the saved states, not every stage.
        tau_args: pytree passed as the third argument of a callable ``tau`` (vmap over it).
        t0: start time [s].

    Returns:
        A [`Trajectory`][mecanum_jax.Trajectory] with ``n_steps // save_every + 1`` instants, the first at t0.

    Raises:
        OptionError: a bad option or shape, or a concrete value out of range: ``dt`` or
            ``sample_dt`` not finite and > 0, ``n_steps`` not a whole number >= 1 or more steps
            than the torque samples cover, a parameter of ``p`` out of range (A, B, C > 0, ...),
            a non-finite state or torque (checked before tracing; traced values pass).

    Examples:
        One robot, constant torques, 1 s at 1 ms (every 100th step saved):

        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> s0 = mj.State.from_body(p, jnp.array([0.3, 0.0, 0.0]))  # 0.3 m/s forward
        >>> traj = mj.simulate(p, s0, jnp.full(4, 0.02), 1e-3, 1000, save_every=100)
        >>> traj.t.shape, traj.dphi.shape
        ((11,), (11, 4))
    """
    return _run(_simulate_jit, p, state0, tau, dt, n_steps, model, integrator, smoothing, hold, sample_dt,
                save_every, remat, tau_args, t0)


def _run(jitted, p, state0, tau, dt, n_steps, model, integrator, smoothing, hold, sample_dt, save_every, remat,
         tau_args, t0):
    """Check at the Python boundary, split static from traced, call the jitted integrator."""
    check_options(model, integrator, hold)
    check_call(p, state0, smoothing, "state0")
    check_time("t0", t0)
    n_steps, sample_dt = prepare(tau, dt, n_steps, hold, sample_dt, save_every)
    kind, sharp = split_smoothing(smoothing)
    dyn, static = partition((tau, tau_args))
    return jitted(
        p, state0, dyn, dt, sample_dt, t0, sharp,
        static=static, n_steps=n_steps, model=model_of(model), integrator=integrator, kind=kind,
        hold=hold, save_every=save_every, remat=remat,
    )


_STATIC = ("static", "n_steps", "model", "integrator", "kind", "hold", "save_every", "remat")


def _smoothing_of(kind, sharp):
    return "sign" if kind == "sign" else sharp


def _simulate_jit_impl(p, state0, dyn, dt, sample_dt, t0, sharp, *, static, n_steps, model,
                  integrator, kind, hold, save_every, remat):
    tau, tau_args = combine(dyn, static)
    smoothing = _smoothing_of(kind, sharp)
    dtype = _resolve_dtype(state0)
    # the model's own rates (the rolling model's in the range of J: three degrees of freedom)
    state0 = State(state0.phi, model.project_rates(p, state0.dphi), state0.x_S, state0.y_S, state0.beta)
    source = _torque_source(tau, tau_args, hold, sample_dt, dt, t0, dtype)
    stage = _wheel_stages(p, source, model, smoothing)
    ys, (ddphi, taus) = _integrate(stage, state0, n_steps, dt, integrator, save_every, remat)
    n_saved = n_steps // save_every + 1
    t = t0 + dt * (save_every * jnp.arange(n_saved)).astype(dtype)
    return _trajectory(p, t, ys, ddphi, taus)


_simulate_jit = jax.jit(_simulate_jit_impl, static_argnames=_STATIC)


def _trajectory(p, t, ys: State, ddphi, taus) -> Trajectory:
    def velocities(dphi, beta):
        v = forward_kinematics(p, dphi)
        return v, body_to_world(beta, v)

    v_body, v_world = jax.vmap(velocities)(ys.dphi, ys.beta)
    return Trajectory(t=t, phi=ys.phi, dphi=ys.dphi, ddphi=ddphi, tau=taus, x_S=ys.x_S,
                      y_S=ys.y_S, beta=ys.beta, v_body=v_body, v_world=v_world)


def simulate_platform(
    p: ModelParams, state0: State, tau: Torque, dt: ArrayLike, n_steps: int | None = None, *,
    model: str | Model = "paper", integrator: str = "rk4", smoothing: Smoothing = "paper", hold: str = "zoh",
    sample_dt: ArrayLike | None = None, save_every: int = 1, remat: bool = False, tau_args: Any = None,
    t0: ArrayLike = 0.0,
) -> Trajectory:
    """Integrate the world-frame platform form (3.48)-(3.50): pose and world velocity of S.

    The wheel rates follow from inverse kinematics (3.31)-(3.32), (2.9) and the wheel angles
    are integrated from them; this form has three degrees of freedom (no e4 mode). Torque
    callables receive the equivalent wheel-space [`State`][mecanum_jax.State].

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        state0: initial [`State`][mecanum_jax.State]; its ``dphi`` gives the initial velocity through (2.15).
        tau: torque input [N m], as for [`simulate`][mecanum_jax.simulate].
        dt: integrator step [s].
        n_steps: number of steps (default for samples: their span divided by dt).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS]), or a [`Model`][mecanum_jax.Model].
        integrator: 'rk4', 'heun' or 'euler'.
        smoothing: sgn approximation of the friction ([`friction_torque`][mecanum_jax.friction_torque]).
        hold: 'zoh' or 'linear' for sampled torques.
        sample_dt: sample period of ``tau`` samples [s] (default dt).
        save_every: save every k-th step (k must divide n_steps).
        remat: ``jax.checkpoint`` each step, for reverse-mode gradients of long rollouts.
        tau_args: pytree passed as the third argument of a callable ``tau``.
        t0: start time [s].

    Returns:
        A [`Trajectory`][mecanum_jax.Trajectory] with ``n_steps // save_every + 1`` instants, the first at t0.

    Raises:
        OptionError: as [`simulate`][mecanum_jax.simulate].
    """
    return _run(_platform_jit, p, state0, tau, dt, n_steps, model, integrator, smoothing, hold, sample_dt,
                save_every, remat, tau_args, t0)


def _platform_jit_impl(p, state0, dyn, dt, sample_dt, t0, sharp, *, static, n_steps, model,
                       integrator, kind, hold, save_every, remat):
    tau, tau_args = combine(dyn, static)
    smoothing = _smoothing_of(kind, sharp)
    dtype = _resolve_dtype(state0)
    source = _torque_source(tau, tau_args, hold, sample_dt, dt, t0, dtype)
    pose0 = jnp.stack([state0.x_S, state0.y_S, state0.beta])
    vel0 = body_to_world(state0.beta, forward_kinematics(p, state0.dphi))
    y0 = (pose0, vel0, state0.phi)

    def platform_stage(y, n, c):
        pose, vel, phi = y
        dphi = inverse_kinematics(p, world_to_body(pose[2], vel))
        tau_nc = source(n, c, State(phi, dphi, pose[0], pose[1], pose[2]))
        acc, a_body, dphi = platform_rates(p, pose[2], vel, tau_nc, model, smoothing)
        return (vel, acc, dphi), (inverse_kinematics(p, a_body), tau_nc)

    (poses, vels, phis), (ddphi, taus) = _integrate(
        platform_stage, y0, n_steps, dt, integrator, save_every, remat
    )
    dphis = jax.vmap(lambda b, v: inverse_kinematics(p, world_to_body(b, v)))(poses[:, 2], vels)
    ys = State(phis, dphis, poses[:, 0], poses[:, 1], poses[:, 2])
    n_saved = n_steps // save_every + 1
    t = t0 + dt * (save_every * jnp.arange(n_saved)).astype(dtype)
    return _trajectory(p, t, ys, ddphi, taus)


_platform_jit = jax.jit(_platform_jit_impl, static_argnames=_STATIC)
