"""What the nominal robot does along a path: body velocities, wheel rates and torques.

A pure function of one path sampled on a time grid (JAX, differentiable in the path):

* body velocity ``v = R(yaw)^T [dx, dy, dyaw]`` (3.31)-(3.32) and its derivative
  ``d/dt R^T v_w = R^T a_w + dyaw [v_y, -v_x]``;
* wheel rates and accelerations by the inverse kinematics ``dphi = J v`` (2.9)-(2.11);
* the torques the nominal robot needs: the inverse dynamics with friction, (3.28)
  ``tau = M ddphi + N f sgn(dphi)`` for the printed model, the minimum-norm torques of the
  rolling model (``mecanum_jax.inverse_dynamics``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

import mecanum_jax as mj


class Signals(NamedTuple):
    """A plan's signals on its time grid (N samples).

    Attributes:
        t: (N,) time [s].
        pose: (N, 3) world x, y [m], yaw [rad].
        vel: (N, 3) its derivative.
        acc: (N, 3) its second derivative.
        v_body: (N, 3) body-frame v_x, v_y [m/s], w_z [rad/s].
        a_body: (N, 3) its derivative.
        dphi: (N, 4) wheel rates [rad/s].
        ddphi: (N, 4) wheel accelerations [rad/s^2].
        tau: (N, 4) wheel torques [N m] of the nominal robot.
    """

    t: jax.Array
    pose: jax.Array
    vel: jax.Array
    acc: jax.Array
    v_body: jax.Array
    a_body: jax.Array
    dphi: jax.Array
    ddphi: jax.Array
    tau: jax.Array


def signals(path, p: mj.ModelParams, t, model: str, smoothing) -> Signals:
    """The nominal robot's motion and torques along ``path`` at the instants ``t`` (module
    docstring).

    Args:
        path: a `FourierPath`.
        p: the nominal parameters.
        t: (N,) instants [s].
        model: 'paper' or 'rolling'.
        smoothing: the friction sgn approximation.
    """
    return signals_of_samples(t, *path.sample(t), p, model, smoothing)


def signals_of_samples(t, pose, vel, acc, p: mj.ModelParams, model: str, smoothing) -> Signals:
    """`signals` from the path's samples: pose, velocity and acceleration, each (N, 3)."""

    def one(pose, vel, acc):
        yaw = pose[2]
        v = mj.world_to_body(yaw, vel)  # (3.31)-(3.32)
        a = mj.world_to_body(yaw, acc)
        a = jnp.stack([a[0] + vel[2] * v[1], a[1] - vel[2] * v[0], a[2]])  # d/dt R(yaw)^T
        dphi = mj.inverse_kinematics(p, v)  # (2.9)
        ddphi = mj.inverse_kinematics(p, a)
        tau = mj.inverse_dynamics(p, dphi, ddphi, model, smoothing)  # (3.28) with friction
        return v, a, dphi, ddphi, tau

    v, a, dphi, ddphi, tau = jax.vmap(one)(pose, vel, acc)
    return Signals(t, pose, vel, acc, v, a, dphi, ddphi, tau)
