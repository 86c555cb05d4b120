"""Kinematics of the four-wheeled mecanum robot, eqs. (2.5)-(2.18) and (3.31)-(3.32) of [HR2017].

Wheel order, used everywhere in the package: 1 front-left, 2 front-right, 3 rear-left,
4 rear-right (this is what the signs of (2.5)-(2.8) give with body x forward, y to the left,
yaw counter-clockwise positive). A positive wheel rate drives the robot forward.

Arrays of wheel quantities carry the wheel index on their *leading* axis, so a kernel written
for shape (4,) also works on (4, batch...) arrays by broadcasting (the structure-of-arrays
layout of the batched fast path). Body velocities are ``v_body = [v_Sxp, v_Syp, dbeta]``.

The columns of J are fixed vectors (the eigenvectors of M, see ``_mass_matrix``):
``J = [e1, e2, s e3] / k`` with ``e1 = [1,1,1,1]``, ``e2 = [-1,1,1,-1]``, ``e3 = [-1,1,-1,1]``;
the fourth, ``e4 = [1,1,-1,-1]``, spans the null space of ``J^T``.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from ._params import ModelParams, half_sum, rolling_radius
from ._types import Body, Scalar, Wheels

# Modal vectors: e1 forward, e2 sideways, e3 rotation, e4 the wheel motion that moves no platform.
E = ((1.0, 1.0, 1.0, 1.0), (-1.0, 1.0, 1.0, -1.0), (-1.0, 1.0, -1.0, 1.0), (1.0, 1.0, -1.0, -1.0))


def modal(x):
    """Project wheel quantities x (leading axis 4) on e1..e4: returns (u1, u2, u3, u4) = E^T x."""
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    return (x1 + x2 + x3 + x4, -x1 + x2 + x3 - x4, -x1 + x2 - x3 + x4, x1 + x2 - x3 - x4)


def from_modal(u1, u2, u3, u4):
    """Inverse of the unnormalised map: sum_i u_i e_i (leading axis 4)."""
    return jnp.stack([u1 - u2 - u3 + u4, u1 + u2 + u3 + u4, u1 + u2 - u3 - u4, u1 - u2 + u3 - u4])


def jacobian(p: ModelParams) -> Float[Array, "4 3 *batch"]:
    """The (4, 3) matrix J of eq. (2.11): dphi = J v_body.

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        J [1/m for the velocity columns, m/m for the yaw column], trailing batch axes if the
        geometry has them.

    Examples:
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> J = mj.jacobian(p)  # wheel rates = J @ body velocity
        >>> J.shape
        (4, 3)
        >>> bool(jnp.allclose(mj.jacobian_pinv(p) @ J, jnp.eye(3)))
        True
    """
    k = rolling_radius(p)
    s = half_sum(p)
    one = jnp.ones_like(k * s)
    return jnp.stack(
        [
            jnp.stack([one, -one, -s * one]),  # (2.5)
            jnp.stack([one, one, s * one]),  # (2.6)
            jnp.stack([one, one, -s * one]),  # (2.7)
            jnp.stack([one, -one, s * one]),  # (2.8)
        ]
    ) / k


def jacobian_pinv(p: ModelParams) -> Float[Array, "3 4 *batch"]:
    """The (3, 4) Moore-Penrose inverse J_od of eq. (2.14); J_od J = I3.

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        J_od, mapping wheel rates [rad/s] to body velocity ``[v_x, v_y, w]``.
    """
    k = rolling_radius(p)
    s = half_sum(p)
    one = jnp.ones_like(k * s)
    return (k / 4.0) * jnp.stack(
        [
            jnp.stack([one, one, one, one]),  # (2.16)
            jnp.stack([-one, one, one, -one]),  # (2.17)
            jnp.stack([-one, one, -one, one]) / s,  # (2.18)
        ]
    )


def inverse_kinematics(p: ModelParams, v_body: Body) -> Wheels:
    """Wheel rates from body velocity, eqs. (2.5)-(2.9).

    Args:
        p: parameters (only R, r, sx, sy are used).
        v_body: ``[v_Sxp, v_Syp, dbeta]``, leading axis 3 (trailing batch axes broadcast).

    Returns:
        dphi, leading axis 4, in wheel order 1 FL, 2 FR, 3 RL, 4 RR.
    """
    inv_k = 1.0 / rolling_radius(p)  # one division per robot, not one per wheel
    vx, vy = v_body[0] * inv_k, v_body[1] * inv_k
    ws = v_body[2] * (half_sum(p) * inv_k)
    return jnp.stack(
        [
            vx - vy - ws,  # (2.5)
            vx + vy + ws,  # (2.6)
            vx + vy - ws,  # (2.7)
            vx - vy + ws,  # (2.8)
        ]
    )


def forward_kinematics(p: ModelParams, dphi: Wheels) -> Body:
    """Body velocity from wheel rates, eqs. (2.15)-(2.18) (the least-squares fit, J_od dphi).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        dphi: wheel rates [rad/s], (4,) (or (4, batch...)).

    Returns:
        The body velocity ``[v_Sxp, v_Syp, dbeta]`` [m/s, m/s, rad/s].
    """
    k = rolling_radius(p)
    s = half_sum(p)
    u1, u2, u3, _ = modal(dphi)
    return jnp.stack([k / 4.0 * u1, k / 4.0 * u2, k / (4.0 * s) * u3])  # (2.16)-(2.18)


def _rotate(c: Scalar, sn: Scalar, v: Body) -> Body:
    """``[x c - y sn, x sn + y c, w]``: the planar part of ``v`` turned by the angle (c, sn)."""
    x, y, w = v[0], v[1], v[2]
    return jnp.stack([x * c - y * sn, x * sn + y * c, w])


def world_to_body(beta: Scalar, vel_world: Body) -> Body:
    """World velocity ``[dx_S, dy_S, dbeta]`` to body ``[v_Sxp, v_Syp, dbeta]``, (3.31)-(3.32).

    Args:
        beta: heading of the platform [rad].
        vel_world: world velocity ``[dx_S, dy_S, dbeta]`` [m/s, m/s, rad/s].

    Returns:
        The body velocity ``[v_Sxp, v_Syp, dbeta]`` [m/s, m/s, rad/s].
    """
    return _rotate(jnp.cos(beta), -jnp.sin(beta), vel_world)  # (3.31), (3.32): turned by -beta


def body_to_world(beta: Scalar, v_body: Body) -> Body:
    """Inverse rotation of [`world_to_body`][mecanum_jax.world_to_body]: body ``[v_Sxp, v_Syp, dbeta]`` to world.

    Any planar vector in body coordinates (a point of the platform, relative to S) is turned
    into world coordinates the same way; the third component passes unchanged.

    Args:
        beta: heading of the platform [rad].
        v_body: body velocity ``[v_Sxp, v_Syp, dbeta]`` [m/s, m/s, rad/s] (or any body vector).

    Returns:
        The world velocity ``[dx_S, dy_S, dbeta]``, in the units of ``v_body``.
    """
    return _rotate(jnp.cos(beta), jnp.sin(beta), v_body)
