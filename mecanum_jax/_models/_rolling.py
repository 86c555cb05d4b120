"""The corrected rolling-without-slip model (``"rolling"``), derived here (Lagrange-d'Alembert).

With ``k = R + r``, ``s = sx + sy``, body velocity ``v = [v_x, v_y, w]`` and ``dphi = J v`` (2.9):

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

The printed model (``_paper``) is the same without the ``m_pc w v`` terms (the paper's Lagrange
equations in the wheel angles treat non-holonomic constraints as holonomic and lose them), plus
a free fourth mode ``e4 = [1,1,-1,-1]`` of inertia C. The torque combination ``e4 . tau`` does
no work on the rolling model's platform: the ground takes it, so the rolling inverse dynamics is
defined up to any multiple of ``e4``; it returns the minimum-norm torques. Since the Coriolis
terms do no work (``v_x (-w v_y) + v_y (w v_x) = 0``), the rolling model's energy changes by
``dphi . Q`` only.

Regressor, body space, each equation of 4. multiplied by k (or k/s):
  ``A (8/k)(a_x - w v_y) + C (4/k) a_x + Nf (e1.sgn) = e1.tau``
  ``A (8/k)(a_y + w v_x) + C (4/k) a_y + Nf (e2.sgn) = e2.tau``
  ``B (16 s/k) dw + C (4 s/k) dw + Nf (e3.sgn) = e3.tau``
so ``Y`` is 3 x 4 and ``S = [e1; e2; e3]`` (the e4 component of tau does not enter).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._friction import FRICTION_TERMS, Smoothing, friction_torque
from .._kinematics import E, forward_kinematics, from_modal, inverse_kinematics, modal
from .._mass_matrix import eigenvalues
from .._params import ModelParams, effective_inertia, effective_mass, half_sum, platform_mass, rolling_radius
from .._types import Body, Scalar, Wheels
from ._base import Model
from ._body import body_accelerations, body_forces


class RollingModel(Model):
    """The rolling-without-slip model: three degrees of freedom, the rates in the range of J.

    Note:
        Not the printed model: [HR2017]'s equations lack the Coriolis terms ``m_pc w v`` and
        have a fourth, free mode e4 (module docstring).

    Example:
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> m = mj.MODELS["rolling"]
        >>> dphi = m.project_rates(mj.ModelParams.paper(), jnp.array([1.0, 1.0, -1.0, -1.0]))  # e4: no motion
        >>> bool(jnp.allclose(dphi, 0.0))
        True
    """

    name = "rolling"
    n_dof = 3
    coriolis = True

    def forward_dynamics(self, p: ModelParams, dphi: Wheels, tau: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """``ddphi = J dv/dt`` of the corrected model (arguments as
        [`Model.forward_dynamics`][mecanum_jax.Model.forward_dynamics]).

        ``dphi`` should lie in the range of J (``e4 . dphi = 0``): its e4 part is ignored by the
        kinematics but still enters the friction.
        """
        Q = tau - friction_torque(p, dphi, smoothing)  # (3.20)-(3.23)
        a = self.body_acceleration(p, forward_kinematics(p, dphi), Q)
        return inverse_kinematics(p, a)  # ddphi = J dv/dt

    def inverse_dynamics(self, p: ModelParams, dphi: Wheels, ddphi: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """The minimum-norm torques of the corrected model (arguments as
        [`Model.inverse_dynamics`][mecanum_jax.Model.inverse_dynamics]).

        Any multiple of ``e4 = [1, 1, -1, -1]`` (``NULL_TORQUE``) may be added: the ground
        takes it and nothing moves differently. ``dphi`` and ``ddphi`` are read through
        ``J_od`` (their e4 parts are ignored).
        """
        fric = friction_torque(p, dphi, smoothing)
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

    def body_acceleration(self, p: ModelParams, v_body: Body, Q: Wheels) -> Body:
        """(3.48)-(3.50) in the body frame plus the terms ``+m_pc w v_y`` and ``-m_pc w v_x``
        (module docstring, step 4)."""
        fx, fy, mz = body_forces(p, Q)
        m_pc = platform_mass(p)
        vx, vy, w = v_body[0], v_body[1], v_body[2]
        fx = fx + m_pc * w * vy
        fy = fy - m_pc * w * vx
        return body_accelerations(p, fx, fy, mz)

    def kinetic_energy(self, p: ModelParams, dphi: Wheels) -> Scalar:
        """(3.13) without the e4 mode [J]: the rolling platform has no such motion."""
        l1, l2, l3, _ = eigenvalues(p)
        u1, u2, u3, _ = modal(dphi)
        return (l1 * u1**2 + l2 * u2**2 + l3 * u3**2) / 8.0

    def regressor(self, p: ModelParams, dphi: Wheels, ddphi: Wheels, smoothing: Smoothing = "paper"):
        """``Y`` (3, 4) of the body-space equations (module docstring) and ``S = [e1; e2; e3]``."""
        k = rolling_radius(p)
        s = half_sum(p)
        v = forward_kinematics(p, dphi)
        a = forward_kinematics(p, ddphi)
        g = [modal(t.shape(dphi, smoothing))[:3] for t in FRICTION_TERMS]  # e1, e2, e3 parts
        zero = 0.0 * a[0]
        Y = jnp.stack(
            [
                jnp.stack([8.0 / k * (a[0] - v[2] * v[1]), zero, 4.0 / k * a[0], *(gi[0] for gi in g)]),
                jnp.stack([8.0 / k * (a[1] + v[2] * v[0]), zero, 4.0 / k * a[1], *(gi[1] for gi in g)]),
                jnp.stack([zero, 16.0 * s / k * a[2], 4.0 * s / k * a[2], *(gi[2] for gi in g)]),
            ]
        )
        return Y, jnp.asarray(E[:3], dtype=Y.dtype)

    def project_rates(self, p: ModelParams, dphi: Wheels) -> Wheels:
        """``J J_od dphi``: the rates in the range of J (2.11), the e4 part removed."""
        return inverse_kinematics(p, forward_kinematics(p, dphi))

    def state_coordinates(self, dphi):
        # the modal rates u1, u2, u3 of modal() (the e4 part is not a state), last axis
        xp = np if isinstance(dphi, np.ndarray) else jnp
        d = dphi
        return xp.stack([d[..., 0] + d[..., 1] + d[..., 2] + d[..., 3],
                         -d[..., 0] + d[..., 1] + d[..., 2] - d[..., 3],
                         -d[..., 0] + d[..., 1] - d[..., 2] + d[..., 3]], axis=-1)

    def rates_of_state(self, x):
        # from_modal(u1, u2, u3, 0) / 4 on the last axis: rates in range(J)
        xp = np if isinstance(x, np.ndarray) else jnp
        u1, u2, u3 = x[..., 0], x[..., 1], x[..., 2]
        u4 = 0.0 * u1
        return xp.stack([u1 - u2 - u3 + u4, u1 + u2 + u3 + u4, u1 + u2 - u3 - u4, u1 - u2 + u3 - u4], axis=-1) / 4.0
