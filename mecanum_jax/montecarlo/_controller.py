"""A computed-torque tracking controller from the inverse dynamics (3.28) of [HR2017].

[`ComputedTorque`][mecanum_jax.montecarlo.ComputedTorque] is the use the paper's inverse dynamics was written for:

1. outer loop on the pose error ``e = pose_ref - pose`` (world frame): commanded world velocity
   ``v_cmd = vel_ref + kp e``, wheel-rate reference ``dphi_ref = J R(beta)^T v_cmd`` by
   (3.31)-(3.32) and (2.9);
2. feed-forward wheel accelerations from the reference acceleration in the body frame
   (``d/dt R^T v = R^T a + dbeta [v_y, -v_x]``), mapped by (2.9);
3. PD on the wheel rates and the computed torque of the *controller's* model,
   ``tau = inverse_dynamics(p_hat, dphi, ddphi_ff + kd (dphi_ref - dphi))`` ((3.28) for the
   printed model), clipped to the motor limit ``tau_max``.

With ``feedback=False`` it is the open-loop feed-forward ``inverse_dynamics(p_hat, dphi_r,
ddphi_r)`` along the reference (what Section 5 integrates).

The controller splits into the part that depends on time only
([`ComputedTorque.time_table`][mecanum_jax.montecarlo.ComputedTorque.time_table]: the reference and its body-frame
derivatives, the same for every robot) and the part that depends on the robot's state
([`ComputedTorque.from_table`][mecanum_jax.montecarlo.ComputedTorque.from_table]). ``rollout`` tabulates the first once
for every stage time before the time loop, so the reference is not evaluated per robot.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Protocol, runtime_checkable

import jax.numpy as jnp

from mecanum_jax import ModelParams, inverse_dynamics, inverse_kinematics, world_to_body

from ._reference import pytree, wrap_angle
from ._sincos import sincos, to_body


@runtime_checkable
class TimeSplit(Protocol):
    """A function of time and state split into a time-only part and a state part.

    ``f(t, *args) == f.from_table(f.time_table(t), *args)`` (a torque ``tau(t, state)``, a
    summary ``fn(t, state, tau)``); ``time_table(t)`` returns a pytree of arrays that depends
    on ``t`` and the function's own leaves only, so it is the same for every robot.
    ``from_table`` must also work on a whole batch by broadcasting, as the core's kernels do:
    ``rollout`` calls it once with the state in its internal layout (wheel leaves (4, n),
    scalars (n,)) and each row leaf given a trailing axis of 1 (``(3,)`` becomes ``(3, 1)``).
    """

    def time_table(self, t): ...

    def from_table(self, row, *args): ...


def _body_reference(beta_r, vel_r, acc_r):
    """Body velocity and acceleration of a world-frame reference (3.31)-(3.32) and d/dt."""
    v = world_to_body(beta_r, vel_r)
    a = world_to_body(beta_r, acc_r)
    a = jnp.stack([a[0] + vel_r[2] * v[1], a[1] - vel_r[2] * v[0], a[2]])  # d/dt R(beta)^T
    return v, a


@functools.partial(pytree, meta=("model", "feedback"))
class ComputedTorque:
    """Computed-torque tracking controller, ``tau(t, state)`` for [`simulate`][mecanum_jax.simulate] / rollout.

    Attributes:
        p: the controller's model parameters (may differ from the robot's).
        reference: a reference path ([`Line`][mecanum_jax.montecarlo.Line], [`Circle`][mecanum_jax.montecarlo.Circle],
            [`FigureEight`][mecanum_jax.montecarlo.FigureEight] or any pytree with
            ``kinematics(t) -> (pose, vel, acc)``).
        kp: pose-error gain [1/s] (outer loop).
        kd: wheel-rate error gain [1/s] (inner loop).
        tau_max: motor torque limit [N m] (``inf``: none).
        model: the controller's model, 'paper' or 'rolling' (a name in ``mecanum_jax.MODELS``;
            static).
        feedback: ``False`` gives the open-loop feed-forward torques (static).
    """

    p: ModelParams
    reference: Any
    kp: Any = 5.0
    kd: Any = 50.0
    tau_max: Any = math.inf
    model: str = "paper"
    feedback: bool = True

    def __call__(self, t, state):
        """Wheel torques [N m], (4,), for one robot at time t."""
        return self.from_table(self.time_table(t), state)

    def time_table(self, t):
        """What depends on time only: reference pose and world velocity, body velocity and
        acceleration (3.31)-(3.32), each (3,)."""
        pose_r, vel_r, acc_r = self.reference.kinematics(t)
        v_r, a_r = _body_reference(pose_r[2], vel_r, acc_r)
        return pose_r, vel_r, v_r, a_r

    def from_table(self, row, state):
        """Wheel torques [N m], (4,), from a [`time_table`][mecanum_jax.montecarlo.ComputedTorque.time_table] row and
        one robot's state (or
        (4, n) for a batch in the layout of [`TimeSplit`][mecanum_jax.montecarlo.TimeSplit])."""
        p = self.p
        pose_r, vel_r, v_r, a_r = row
        ddphi_ff = inverse_kinematics(p, a_r)  # (2.9) differentiated
        if not self.feedback:
            tau = inverse_dynamics(p, inverse_kinematics(p, v_r), ddphi_ff, self.model)
        else:
            e = jnp.stack([pose_r[0] - state.x_S, pose_r[1] - state.y_S,
                           wrap_angle(pose_r[2] - state.beta)])
            w = vel_r + self.kp * e
            vx, vy = to_body(sincos(state.beta), w)  # (3.31)-(3.32); sincos vectorises
            dphi_ref = inverse_kinematics(p, jnp.stack([vx, vy, w[2]]))  # (2.9)
            ddphi = ddphi_ff + self.kd * (dphi_ref - state.dphi)
            tau = inverse_dynamics(p, state.dphi, ddphi, self.model)  # (3.28)
        return jnp.clip(tau, -self.tau_max, self.tau_max)


def reference_state(p: ModelParams, reference, t0=0.0, dtype=None):
    """The [`State`][mecanum_jax.State] on the reference at ``t0`` (the set state of Section 5), phi = 0.

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        reference: the path ([`Line`][mecanum_jax.montecarlo.Line], [`Circle`][mecanum_jax.montecarlo.Circle],
            [`FigureEight`][mecanum_jax.montecarlo.FigureEight], ...).
        t0: time on the reference [s].
        dtype: float dtype of the state (default: JAX's default float).

    Returns:
        A [`State`][mecanum_jax.State] with the reference's pose and velocity at ``t0``.
    """
    from mecanum_jax import State

    pose_r, vel_r, _ = reference.kinematics(jnp.asarray(t0, dtype))
    dphi = inverse_kinematics(p, world_to_body(pose_r[2], vel_r))  # (3.31)-(3.32), (2.9)
    return State(jnp.zeros_like(dphi), dphi, pose_r[0], pose_r[1], pose_r[2])
