"""Reference paths for tracking: smooth world poses of time and their exact derivatives.

References are pytrees (numbers are traced leaves), each a smooth function of time giving the
world pose ``[x_S, y_S, beta]``; `kinematics` adds its velocity and acceleration by
forward-mode AD. The distance along the path follows the speed profile (4.1) of [HR2017], so
the robot starts and stops smoothly:

* [`Line`][mecanum_jax.montecarlo.Line]: the Section 5 path (5.1), a straight line at angle ``alpha``, constant
``beta``;
* [`Circle`][mecanum_jax.montecarlo.Circle]: a circle through the origin; ``turn`` turns the platform with the path
  (``beta = beta0 + turn * angle travelled``), which is where the rolling model and the printed
  model differ (they agree while the platform does not rotate);
* [`FigureEight`][mecanum_jax.montecarlo.FigureEight]: a lemniscate of Gerono ``x = a sin u``, ``y = (a/2) sin 2u``.

[`wrap_angle`][mecanum_jax.montecarlo.wrap_angle] is the one angle wrap of the package.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp

from mecanum_jax.internal import ALPHA_SECTION5, BETA_SECTION5, C_PROFILE, T_H, T_R, V_UST
from mecanum_jax.internal import distance as _distance


def pytree(cls=None, *, meta=()):
    """A frozen dataclass registered as a pytree whose fields are leaves, except ``meta``."""

    def wrap(cls):
        cls = dataclasses.dataclass(frozen=True)(cls)
        data = [f.name for f in dataclasses.fields(cls) if f.name not in meta]
        return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=list(meta))

    return wrap if cls is None else wrap(cls)


def wrap_angle(d):
    """``d`` wrapped to [-pi, pi] (multiply-adds only, so it vectorises).

    Args:
        d: angles [rad], any shape.

    Returns:
        The angles wrapped to the interval from -pi to pi, in rad.
    """
    return d - (2.0 * math.pi) * jnp.round(d / (2.0 * math.pi))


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


@pytree
class Line(_Reference):
    """The Section 5 path (5.1): ``y = tan(alpha) x`` from the origin, constant ``beta``.

    Called as ``ref(t) -> [x, y, beta]`` [m, m, rad]; speed along it by the profile (4.1).

    Attributes:
        alpha: angle of the line [rad].
        beta: the platform's constant heading [rad].
        v_ust: steady speed along the path [m/s], profile (4.1).
        c: steepness of the profile's ramps [1/s].
        t_r: time of the speed-up ramp [s].
        t_h: time of the braking ramp [s].
    """

    alpha: Any = ALPHA_SECTION5
    beta: Any = BETA_SECTION5
    v_ust: Any = V_UST
    c: Any = C_PROFILE
    t_r: Any = T_R
    t_h: Any = T_H

    def pose(self, t):
        s = self.distance(t)
        return jnp.stack([s * jnp.cos(self.alpha), s * jnp.sin(self.alpha), s * 0 + self.beta])


@pytree
class Circle(_Reference):
    """A circle of ``radius`` starting at the origin heading along +x, turning left.

    Called as ``ref(t) -> [x, y, beta]`` [m, m, rad]; speed along it by the profile (4.1).

    Attributes:
        radius: radius of the circle [m].
        beta: the platform's heading at the start [rad].
        turn: heading turned per radian of arc [rad/rad] (0: the heading stays ``beta``).
        v_ust: steady speed along the path [m/s], profile (4.1).
        c: steepness of the profile's ramps [1/s].
        t_r: time of the speed-up ramp [s].
        t_h: time of the braking ramp [s].
    """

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


@pytree
class FigureEight(_Reference):
    """Lemniscate of Gerono ``x = a sin u, y = (a/2) sin 2u``, ``u = distance / a``.

    Called as ``ref(t) -> [x, y, beta]`` [m, m, rad]; speed along it by the profile (4.1).

    Attributes:
        size: the half-width a of the figure [m].
        beta: the platform's heading at the start [rad].
        turn: heading turned per radian of the parameter u [rad/rad] (0: the heading stays ``beta``).
        v_ust: steady speed along the path [m/s], profile (4.1).
        c: steepness of the profile's ramps [1/s].
        t_r: time of the speed-up ramp [s].
        t_h: time of the braking ramp [s].
    """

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
"""The reference paths by their command-line names (``--path line|circle|eight``)."""
