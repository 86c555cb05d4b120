"""The printed model of [HR2017] (``"paper"``), in wheel space.

* inverse dynamics (3.28) ``tau = M ddphi + N f sgn(dphi)``;
* forward dynamics (3.29) ``ddphi = M^-1 (tau - N f sgn(dphi))``;
* body-frame platform form (3.48)-(3.50) (friction signs of (3.41); (3.37) is misprinted);
* kinetic energy (3.13) ``dphi^T M dphi / 2``, all four modes;
* regressor of (3.28): with ``M = A M_A + B M_B + C I``, ``M_A = (e1 e1^T + e2 e2^T)/2`` and
  ``M_B = e3 e3^T`` (read off (3.27)), ``Y = [M_A ddphi, M_B ddphi, ddphi, sgn(dphi)]``
  (4 x 4) and ``S = I``.

The paper's Lagrange equations in the wheel angles treat the non-holonomic rolling constraints
as holonomic: the model has four degrees of freedom, the fourth a free mode
``e4 = [1, 1, -1, -1]`` of inertia C, and lacks the rolling model's ``m_pc w v`` terms.
"""

from __future__ import annotations

import jax.numpy as jnp

from .._friction import FRICTION_TERMS, Smoothing, friction_torque
from .._kinematics import from_modal, modal
from .._mass_matrix import apply_mass_matrix, eigenvalues, solve_mass_matrix
from .._params import ModelParams
from .._types import Body, Scalar, Wheels
from ._base import Model
from ._body import body_accelerations, body_forces


class PaperModel(Model):
    """The printed model of [HR2017]: four degrees of freedom, (3.28)-(3.29).

    Example:
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> mj.MODELS["paper"].forward_dynamics(p, jnp.zeros(4), jnp.ones(4)).shape
        (4,)
    """

    name = "paper"
    n_dof = 4
    coriolis = False
    corrected_by = "rolling"  # the Coriolis terms its Lagrange equations lose

    def forward_dynamics(self, p: ModelParams, dphi: Wheels, tau: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """Eq. (3.29) ``ddphi = M^-1 (tau - N f sgn(dphi))``, M^-1 applied through its fixed
        eigenvectors (arguments as [`Model.forward_dynamics`][mecanum_jax.Model.forward_dynamics])."""
        Q = tau - friction_torque(p, dphi, smoothing)  # (3.20)-(3.23)
        return solve_mass_matrix(p, Q)  # (3.29), equal to (3.30) applied to Q

    def inverse_dynamics(self, p: ModelParams, dphi: Wheels, ddphi: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """Eq. (3.28) ``tau = M ddphi + N f sgn(dphi)`` (arguments as
        [`Model.inverse_dynamics`][mecanum_jax.Model.inverse_dynamics])."""
        fric = friction_torque(p, dphi, smoothing)
        return apply_mass_matrix(p, ddphi) + fric  # (3.28)

    def body_acceleration(self, p: ModelParams, v_body: Body, Q: Wheels) -> Body:
        """(3.48)-(3.50) read in the body frame, ``J_od M^-1 Q``; ``v_body`` does not enter."""
        return body_accelerations(p, *body_forces(p, Q))

    def kinetic_energy(self, p: ModelParams, dphi: Wheels) -> Scalar:
        """(3.13) ``dphi^T M dphi / 2`` [J], the e4 mode included."""
        l1, l2, l3, l4 = eigenvalues(p)
        u1, u2, u3, u4 = modal(dphi)
        T = (l1 * u1**2 + l2 * u2**2 + l3 * u3**2) / 8.0
        return T + l4 * u4**2 / 8.0

    def regressor(self, p: ModelParams, dphi: Wheels, ddphi: Wheels, smoothing: Smoothing = "paper"):
        """``Y`` (4, 4) of (3.28) (module docstring) and ``S = I``."""
        u1, u2, u3, _ = modal(ddphi)
        ya = from_modal(u1 / 2.0, u2 / 2.0, 0.0 * u1, 0.0 * u1)  # M_A ddphi
        yb = from_modal(0.0 * u1, 0.0 * u1, u3, 0.0 * u1)  # M_B ddphi
        friction = [t.shape(dphi, smoothing) for t in FRICTION_TERMS]
        Y = jnp.stack([ya, yb, ddphi, *friction], axis=-1)  # (3.28)
        return Y, jnp.eye(4, dtype=Y.dtype)

    def project_rates(self, p: ModelParams, dphi: Wheels) -> Wheels:
        """``dphi`` itself: every wheel rate is a state of the printed model."""
        return dphi

    def state_coordinates(self, dphi):
        return dphi  # all four rates are states

    def rates_of_state(self, x):
        return x
