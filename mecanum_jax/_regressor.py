"""The dynamics written linear in theta = (A, B, C, N f): ``Y(dphi, ddphi) theta = S tau``.

Printed model, wheel space (3.28): with ``M = A M_A + B M_B + C I``,
``M_A = (e1 e1^T + e2 e2^T)/2`` and ``M_B = e3 e3^T`` (read off (3.27)),
``Y = [M_A ddphi, M_B ddphi, ddphi, sgn(dphi)]`` (4 x 4) and ``S = I``.

Rolling model, body space (``_dynamics`` docstring), each equation multiplied by k (or k/s):
  ``A (8/k)(a_x - w v_y) + C (4/k) a_x + Nf (e1.sgn) = e1.tau``
  ``A (8/k)(a_y + w v_x) + C (4/k) a_y + Nf (e2.sgn) = e2.tau``
  ``B (16 s/k) dw + C (4 s/k) dw + Nf (e3.sgn) = e3.tau``
so ``Y`` is 3 x 4 and ``S = [e1; e2; e3]`` (the e4 component of tau does not enter).
Viscous friction ``b`` is not part of theta.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._dynamics import check_model
from ._friction import Smoothing, sgn
from ._kinematics import E, forward_kinematics, from_modal, modal
from ._params import ModelParams, half_sum, rolling_radius
from ._types import Wheels

THETA_NAMES = ("A", "B", "C", "Nf")
"""Names of the regressor's parameter vector theta = (A, B, C, N f), in order [kg m^2, kg m^2, kg m^2, N m]."""


def regressor(
    p: ModelParams, dphi: Wheels, ddphi: Wheels, model: str = "paper", smoothing: Smoothing = "paper"
):
    """Regressor Y and selection S with ``Y @ theta == S @ inverse_dynamics(...)``.

    Args:
        p: only the geometry (R, r, sx, sy) is used.
        dphi: wheel rates [rad/s], shape (4,).
        ddphi: wheel accelerations [rad/s^2], shape (4,).
        model: 'paper' (wheel space, 4 equations) or 'rolling' (body space, 3 equations).
        smoothing: approximation of sgn used in the friction column.

    Returns:
        ``(Y, S)``: Y of shape (4, 4) or (3, 4), columns for theta = (A, B, C, N f); S of shape
        (4, 4) or (3, 4), applied to the measured torques.
    """
    sg = sgn(dphi, smoothing)
    if check_model(model) == "paper":
        u1, u2, u3, _ = modal(ddphi)
        ya = from_modal(u1 / 2.0, u2 / 2.0, 0.0 * u1, 0.0 * u1)  # M_A ddphi
        yb = from_modal(0.0 * u1, 0.0 * u1, u3, 0.0 * u1)  # M_B ddphi
        Y = jnp.stack([ya, yb, ddphi, sg], axis=-1)  # (3.28)
        return Y, jnp.eye(4, dtype=Y.dtype)
    k = rolling_radius(p)
    s = half_sum(p)
    v = forward_kinematics(p, dphi)
    a = forward_kinematics(p, ddphi)
    g1, g2, g3, _ = modal(sg)
    zero = 0.0 * a[0]
    Y = jnp.stack(
        [
            jnp.stack([8.0 / k * (a[0] - v[2] * v[1]), zero, 4.0 / k * a[0], g1]),
            jnp.stack([8.0 / k * (a[1] + v[2] * v[0]), zero, 4.0 / k * a[1], g2]),
            jnp.stack([zero, 16.0 * s / k * a[2], 4.0 * s / k * a[2], g3]),
        ]
    )
    return Y, jnp.asarray(E[:3], dtype=Y.dtype)


def theta_of(p: ModelParams):
    """theta = (A, B, C, N f) of a parameter set (f must be scalar).

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).

    Returns:
        A (4,) array [kg m^2, kg m^2, kg m^2, N m], in the order of :data:`THETA_NAMES`.
    """
    from ._params import normal_force

    return jnp.stack([p.A, p.B, p.C, normal_force(p) * p.f])
