"""The platform's equations in the body frame, (3.48)-(3.50) of [HR2017], shared by the models.

``k (m_e dv_x) = e1.Q``, ``k (m_e dv_y) = e2.Q`` and ``(k / s) I_e dw = e3.Q``, with
``k = R + r``, ``s = sx + sy``; the rolling model adds its Coriolis terms to the forces.
"""

from __future__ import annotations

import jax.numpy as jnp

from .._kinematics import modal
from .._params import ModelParams, effective_inertia, effective_mass, half_sum, rolling_radius
from .._types import Body, Wheels


def body_forces(p: ModelParams, Q: Wheels):
    """The right sides of (3.48)-(3.50) in the body frame from the generalised forces Q.

    Args:
        p: lumped parameters and geometry (``ModelParams``).
        Q: generalised wheel forces ``tau - N f sgn(dphi)`` [N m], leading axis 4.

    Returns:
        ``(F_x, F_y, M_z)``: forces [N] and moment [N m] on the platform.
    """
    inv_k = 1.0 / rolling_radius(p)  # reciprocals: a division inside a fusion runs per element
    u1, u2, u3, _ = modal(Q)
    fx = u1 * inv_k  # (3.48) right side
    fy = u2 * inv_k  # (3.49) right side, sign of (3.41)
    mz = u3 * (half_sum(p) * inv_k)  # (3.50) right side
    return fx, fy, mz


def body_accelerations(p: ModelParams, fx, fy, mz) -> Body:
    """``[dv_x, dv_y, dw]`` [m/s^2, m/s^2, rad/s^2] from the forces [N] and moment [N m]."""
    inv_me = 1.0 / effective_mass(p)
    return jnp.stack([fx * inv_me, fy * inv_me, mz * (1.0 / effective_inertia(p))])
