"""Closed-loop tracking: reference paths and a computed-torque controller from (3.28).

References (pytrees; numbers are traced leaves), each a smooth function of time giving the world
pose ``[x_S, y_S, beta]``, its velocity and acceleration (exact, by forward-mode AD), with the
distance along the path following the speed profile (4.1) of [HR2017] so the robot starts and
stops smoothly:

* :class:`Line`: the Section 5 path, a straight line at angle ``alpha``, constant ``beta``;
* :class:`Circle`: a circle through the origin; ``turn`` turns the platform with the path
  (``beta = beta0 + turn * angle travelled``), which is where the rolling model and the printed
  model differ (they agree while the platform does not rotate);
* :class:`FigureEight`: a lemniscate of Gerono ``x = a sin u``, ``y = (a/2) sin 2u``.

:class:`ComputedTorque` is the use the paper's inverse dynamics was written for:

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
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp

from mecanum_jax import ModelParams, inverse_dynamics, inverse_kinematics, world_to_body
from mecanum_jax.internal import ALPHA_SECTION5, BETA_SECTION5, C_PROFILE, T_H, T_R, V_UST, check_model
from mecanum_jax.internal import distance as _distance

from ._sincos import sincos

_PROFILE = ["v_ust", "c", "t_r", "t_h"]


def _pytree(cls=None, *, meta=()):
    def wrap(cls):
        cls = dataclasses.dataclass(frozen=True)(cls)
        data = [f.name for f in dataclasses.fields(cls) if f.name not in meta]
        return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=list(meta))

    return wrap if cls is None else wrap(cls)


class _Reference:
    """Mixin: ``kinematics(t) -> (pose, vel, acc)`` from ``pose(t)`` by forward-mode AD."""

    def distance(self, t):
        """Arc length travelled by time t: the integral of the profile (4.1)."""
        return _distance(t, self.v_ust, self.c, self.t_r, self.t_h)

    def __call__(self, t):
        return self.pose(t)

    def kinematics(self, t):
        """World pose, velocity and acceleration ``[x, y, beta]`` at time t."""
        t = jnp.asarray(t)
        one = jnp.ones_like(t)

        def vel(t):
            return jax.jvp(self.pose, (t,), (one,))

        pose, v = vel(t)
        a = jax.jvp(lambda t: vel(t)[1], (t,), (one,))[1]
        return pose, v, a


@_pytree
class Line(_Reference):
    """The Section 5 path (5.1): ``y = tan(alpha) x`` from the origin, constant ``beta``."""

    alpha: Any = ALPHA_SECTION5
    beta: Any = BETA_SECTION5
    v_ust: Any = V_UST
    c: Any = C_PROFILE
    t_r: Any = T_R
    t_h: Any = T_H

    def pose(self, t):
        s = self.distance(t)
        return jnp.stack([s * jnp.cos(self.alpha), s * jnp.sin(self.alpha), s * 0 + self.beta])


@_pytree
class Circle(_Reference):
    """A circle of ``radius`` starting at the origin heading along +x, turning left."""

    radius: Any = 1.0
    beta: Any = 0.0
    turn: Any = 0.0
    v_ust: Any = V_UST
    c: Any = C_PROFILE
    t_r: Any = T_R
    t_h: Any = T_H

    def pose(self, t):
        u = self.distance(t) / self.radius
        return jnp.stack([self.radius * jnp.sin(u), self.radius * (1.0 - jnp.cos(u)),
                          self.beta + self.turn * u])


@_pytree
class FigureEight(_Reference):
    """Lemniscate of Gerono ``x = a sin u, y = (a/2) sin 2u``, ``u = distance / a``."""

    size: Any = 1.0
    beta: Any = 0.0
    turn: Any = 0.0
    v_ust: Any = V_UST
    c: Any = C_PROFILE
    t_r: Any = T_R
    t_h: Any = T_H

    def pose(self, t):
        u = self.distance(t) / self.size
        return jnp.stack([self.size * jnp.sin(u), 0.5 * self.size * jnp.sin(2.0 * u),
                          self.beta + self.turn * u])


REFERENCES = {"line": Line, "circle": Circle, "eight": FigureEight}


def wrap_angle(d):
    """d wrapped to [-pi, pi] (multiply-adds only, so it vectorises)."""
    return d - (2.0 * math.pi) * jnp.round(d / (2.0 * math.pi))


def _body_reference(beta_r, vel_r, acc_r):
    """Body velocity and acceleration of a world-frame reference (3.31)-(3.32) and d/dt."""
    v = world_to_body(beta_r, vel_r)
    a = world_to_body(beta_r, acc_r)
    a = jnp.stack([a[0] + vel_r[2] * v[1], a[1] - vel_r[2] * v[0], a[2]])  # d/dt R(beta)^T
    return v, a


@functools.partial(_pytree, meta=("model", "feedback"))
class ComputedTorque:
    """Computed-torque tracking controller, ``tau(t, state)`` for :func:`simulate` / rollout.

    Attributes:
        p: the controller's model parameters (may differ from the robot's).
        reference: a reference path (:class:`Line`, :class:`Circle`, :class:`FigureEight` or
            any pytree with ``kinematics(t) -> (pose, vel, acc)``).
        kp: pose-error gain [1/s] (outer loop).
        kd: wheel-rate error gain [1/s] (inner loop).
        tau_max: motor torque limit [N m] (``inf``: none).
        model: the controller's model, 'paper' or 'rolling' (static).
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
        p = self.p
        pose_r, vel_r, acc_r = self.reference.kinematics(t)
        v_r, a_r = _body_reference(pose_r[2], vel_r, acc_r)
        ddphi_ff = inverse_kinematics(p, a_r)  # (2.9) differentiated
        if not self.feedback:
            tau = inverse_dynamics(p, inverse_kinematics(p, v_r), ddphi_ff, check_model(self.model))
        else:
            e = jnp.stack([pose_r[0] - state.x_S, pose_r[1] - state.y_S,
                           wrap_angle(pose_r[2] - state.beta)])
            w = vel_r + self.kp * e
            sn, cs = sincos(state.beta)  # vectorises over robots, unlike jnp.sin (_sincos)
            v_cmd = jnp.stack([w[0] * cs + w[1] * sn, -w[0] * sn + w[1] * cs, w[2]])  # (3.31)-(3.32)
            dphi_ref = inverse_kinematics(p, v_cmd)  # (2.9)
            ddphi = ddphi_ff + self.kd * (dphi_ref - state.dphi)
            tau = inverse_dynamics(p, state.dphi, ddphi, check_model(self.model))  # (3.28)
        return jnp.clip(tau, -self.tau_max, self.tau_max)


def reference_state(p: ModelParams, reference, t0=0.0, dtype=None):
    """The :class:`State` on the reference at ``t0`` (the set state of Section 5), phi = 0."""
    from mecanum_jax import State

    pose_r, vel_r, _ = reference.kinematics(jnp.asarray(t0, dtype))
    dphi = inverse_kinematics(p, world_to_body(pose_r[2], vel_r))  # (3.31)-(3.32), (2.9)
    return State(jnp.zeros_like(dphi), dphi, pose_r[0], pose_r[1], pose_r[2])
