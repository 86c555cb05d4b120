"""Forward and inverse dynamics of both models, wheel space and world frame.

Printed model ("paper"), [HR2017]:
  inverse dynamics (3.28) ``tau = M ddphi + N f sgn(dphi)``,
  forward dynamics (3.29) ``ddphi = M^-1 (tau - N f sgn(dphi))``,
  world-frame platform form (3.48)-(3.50) (friction signs of (3.41); (3.37) is misprinted).

Corrected rolling-without-slip model ("rolling"), derived here (Lagrange-d'Alembert). With
``k = R + r``, ``s = sx + sy``, body velocity ``v = [v_x, v_y, w]`` and ``dphi = J v`` (2.9):

1. Each wheel spins about its axle: ``I_k ddphi = Q + lam``, where ``Q = tau - N f sgn(dphi)``
   (3.20)-(3.23) and ``lam`` are the torques the ground's constraint forces put on the wheels.
2. The ground does no work on the ideal rolling contacts, so the constraint wrench on the
   platform is ``-J^T lam`` (virtual power ``lam . J v - (J^T lam) . v = 0``).
3. Newton-Euler for the platform (with the wheels' mass, m_pc, I_pc) in the rotating body frame:
   ``m_pc (dv_x - w v_y) = F_x``, ``m_pc (dv_y + w v_x) = F_y``, ``I_pc dw = M_z`` with
   ``[F_x, F_y, M_z] = -J^T lam = -J^T (I_k J dv - Q)``.
4. ``J^T J = diag(4/k^2, 4/k^2, 4 s^2/k^2)`` and ``J^T Q = (1/k) [e1.Q, e2.Q, s e3.Q]`` give

   ``m_e dv_x - m_pc w v_y = (e1.Q) / k``,
   ``m_e dv_y + m_pc w v_x = (e2.Q) / k``,
   ``I_e dw = s (e3.Q) / k``,

   with ``m_e = 4 (2A+C)/k^2``, ``I_e = 4 s^2 (4B+C)/k^2`` and ``m_pc = 8A/k^2``.

The printed model is the same without the ``m_pc w v`` terms (the paper's Lagrange equations in
the wheel angles treat non-holonomic constraints as holonomic and lose them), plus a free fourth
mode ``e4 = [1,1,-1,-1]`` of inertia C. The torque combination ``e4 . tau`` does no work on the
rolling model's platform: the ground takes it, so the rolling inverse dynamics is defined up to
any multiple of ``e4``; it returns the minimum-norm torques. Since the Coriolis terms do no work
(``v_x (-w v_y) + v_y (w v_x) = 0``), the rolling model's energy changes by ``dphi . Q`` only.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._checks import check_choice
from ._friction import Smoothing, friction_torque
from ._kinematics import (
    body_to_world,
    forward_kinematics,
    from_modal,
    inverse_kinematics,
    modal,
    world_to_body,
)
from ._mass_matrix import apply_mass_matrix, eigenvalues, solve_mass_matrix
from ._params import (
    ModelParams,
    effective_inertia,
    effective_mass,
    half_sum,
    platform_mass,
    rolling_radius,
)
from ._types import Body, Scalar, Wheels

MODELS = ("paper", "rolling")

NULL_TORQUE = (1.0, 1.0, -1.0, -1.0)  # e4: moves no platform in the rolling model
"""The torque direction e4 = [1, 1, -1, -1] (per wheel, dimensionless).

In the rolling model it moves no platform, so any multiple of it may be added to a torque."""


def check_model(model: str) -> str:
    """Raise ``OptionError`` (a ``ValueError``) unless ``model`` is 'paper' or 'rolling'."""
    return check_choice("model", model, MODELS)


def body_acceleration(p: ModelParams, v_body: Body, Q: Wheels, model: str = "paper") -> Body:
    """Body-frame acceleration ``d/dt [v_x, v_y, w]`` from generalised forces Q.

    ``model="paper"``: (3.48)-(3.50) read in the body frame, ``J_od M^-1 Q``.
    ``model="rolling"``: adds the terms ``+m_pc w v_y`` and ``-m_pc w v_x`` (module docstring).

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).
        v_body: body velocity ``[v_x, v_y, w]`` [m/s, m/s, rad/s].
        Q: generalised wheel forces, torque minus friction ``tau - N f sgn(dphi)`` [N m], (4,).
        model: 'paper' or 'rolling'.

    Returns:
        ``[dv_x, dv_y, dw]`` [m/s^2, m/s^2, rad/s^2].
    """
    check_model(model)
    inv_k = 1.0 / rolling_radius(p)  # reciprocals: a division inside a fusion runs per element
    u1, u2, u3, _ = modal(Q)
    fx = u1 * inv_k  # (3.48) right side
    fy = u2 * inv_k  # (3.49) right side, sign of (3.41)
    mz = u3 * (half_sum(p) * inv_k)  # (3.50) right side
    if model == "rolling":
        m_pc = platform_mass(p)
        vx, vy, w = v_body[0], v_body[1], v_body[2]
        fx = fx + m_pc * w * vy
        fy = fy - m_pc * w * vx
    inv_me = 1.0 / effective_mass(p)
    return jnp.stack([fx * inv_me, fy * inv_me, mz * (1.0 / effective_inertia(p))])


def forward_dynamics(
    p: ModelParams, dphi: Wheels, tau: Wheels, model: str = "paper", smoothing: Smoothing = "paper"
) -> Wheels:
    """Wheel accelerations from wheel rates and torques.

    ``model="paper"``: eq. (3.29) ``ddphi = M^-1 (tau - N f sgn(dphi))``, with M^-1 applied
    through its fixed eigenvectors. ``model="rolling"``: ``ddphi = J dv/dt`` of the corrected
    model; ``dphi`` should lie in the range of J (``e4 . dphi = 0``), its e4 part is ignored by
    the kinematics but still enters the friction.

    Args:
        p: parameters.
        dphi: wheel rates [rad/s], leading axis 4 (1 FL, 2 FR, 3 RL, 4 RR).
        tau: wheel torques [N m], leading axis 4.
        model: 'paper' or 'rolling'.
        smoothing: approximation of sgn, see ``friction_torque``.

    Returns:
        ddphi [rad/s^2], leading axis 4.
    """
    Q = tau - friction_torque(p, dphi, smoothing)  # (3.20)-(3.23)
    if check_model(model) == "paper":
        return solve_mass_matrix(p, Q)  # (3.29), equal to (3.30) applied to Q
    a = body_acceleration(p, forward_kinematics(p, dphi), Q, "rolling")
    return inverse_kinematics(p, a)  # ddphi = J dv/dt


def inverse_dynamics(
    p: ModelParams, dphi: Wheels, ddphi: Wheels, model: str = "paper", smoothing: Smoothing = "paper"
) -> Wheels:
    """Wheel torques that produce ``ddphi`` at rates ``dphi``.

    ``model="paper"``: eq. (3.28) ``tau = M ddphi + N f sgn(dphi)``.
    ``model="rolling"``: the minimum-norm torques of the corrected model. Any multiple of
    ``e4 = [1, 1, -1, -1]`` (``NULL_TORQUE``) may be added: the ground takes it and nothing
    moves differently. ``dphi`` and ``ddphi`` are read through ``J_od`` (their e4 parts are
    ignored).

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).
        dphi: wheel rates [rad/s], (4,) in wheel order 1 FL, 2 FR, 3 RL, 4 RR.
        ddphi: wheel accelerations [rad/s^2], (4,).
        model: 'paper' or 'rolling'.
        smoothing: approximation of sgn in the friction (:func:`friction_torque`): 'paper',
            'sign' or a sharpness [s/rad].

    Returns:
        The wheel torques tau [N m], (4,).
    """
    fric = friction_torque(p, dphi, smoothing)
    if check_model(model) == "paper":
        return apply_mass_matrix(p, ddphi) + fric  # (3.28)
    k = rolling_radius(p)
    s = half_sum(p)
    v = forward_kinematics(p, dphi)
    a = forward_kinematics(p, ddphi)
    m_e, m_pc = effective_mass(p), platform_mass(p)
    u1 = k * (m_e * a[0] - m_pc * v[2] * v[1])
    u2 = k * (m_e * a[1] + m_pc * v[2] * v[0])
    u3 = k / s * effective_inertia(p) * a[2]
    f1, f2, f3, _ = modal(fric)
    # Q in range(J) plus friction, with the e4 component removed: the minimum-norm solution.
    return from_modal((u1 + f1) / 4.0, (u2 + f2) / 4.0, (u3 + f3) / 4.0, 0.0 * u1)


def platform_dynamics(
    p: ModelParams, beta: Scalar, vel_world: Body, tau: Wheels, model: str = "paper", smoothing: Smoothing = "paper"
) -> Body:
    """World-frame accelerations ``[ddx_S, ddy_S, ddbeta]``, eqs. (3.48)-(3.50).

    Wheel rates for the friction follow from (3.31)-(3.32) and (2.9).

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).
        beta: heading of the platform [rad].
        vel_world: world velocity ``[dx_S, dy_S, dbeta]`` [m/s, m/s, rad/s].
        tau: wheel torques [N m], (4,).
        model: 'paper' or 'rolling'.
        smoothing: approximation of sgn in the friction (:func:`friction_torque`).

    Returns:
        ``[ddx_S, ddy_S, ddbeta]`` [m/s^2, m/s^2, rad/s^2].

    Note:
        The friction signs are those of (3.41); the bracket of the printed (3.37) has them
        wrong. ``N_i = G_r / 4`` (3.47) throughout; ``f`` may still be per wheel.
    """
    return platform_rates(p, beta, vel_world, tau, model, smoothing)[0]


def platform_rates(p: ModelParams, beta, vel_world, tau, model: str, smoothing: Smoothing):
    """World acceleration, body acceleration and wheel rates of the platform form."""
    v = world_to_body(beta, vel_world)  # (3.31)-(3.32)
    dphi = inverse_kinematics(p, v)  # (2.9)
    Q = tau - friction_torque(p, dphi, smoothing)
    a = body_acceleration(p, v, Q, model)  # (3.48)-(3.50) solved for the body-frame terms
    # d/dt of the world velocity R(beta) v: R(beta) dv/dt + dbeta [-dy_S, dx_S].
    acc = body_to_world(beta, a)
    acc = jnp.stack([acc[0] - vel_world[2] * vel_world[1], acc[1] + vel_world[2] * vel_world[0], acc[2]])
    return acc, a, dphi


def kinetic_energy(p: ModelParams, dphi: Wheels, model: str = "paper") -> Scalar:
    """Kinetic energy: (3.13) ``dphi^T M dphi / 2``; the rolling model drops the e4 mode.

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).
        dphi: wheel rates [rad/s], (4,).
        model: 'paper' or 'rolling'.

    Returns:
        The kinetic energy [J].
    """
    l1, l2, l3, l4 = eigenvalues(p)
    u1, u2, u3, u4 = modal(dphi)
    T = (l1 * u1**2 + l2 * u2**2 + l3 * u3**2) / 8.0
    if check_model(model) == "paper":
        T = T + l4 * u4**2 / 8.0
    return T


def power(p: ModelParams, dphi: Wheels, tau: Wheels, smoothing: Smoothing = "paper") -> Scalar:
    """Power of the torques minus friction, ``dphi . Q`` (rate of change of kinetic energy).

    Args:
        p: lumped parameters and geometry (:class:`ModelParams`).
        dphi: wheel rates [rad/s], (4,).
        tau: wheel torques [N m], (4,).
        smoothing: approximation of sgn in the friction (:func:`friction_torque`).

    Returns:
        The power [W].
    """
    Q = tau - friction_torque(p, dphi, smoothing)
    return jnp.sum(dphi * Q, axis=0)
