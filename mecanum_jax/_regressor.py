"""The dynamics written linear in theta = (A, B, C, N f): ``Y(dphi, ddphi) theta = S tau``.

Printed model, wheel space (3.28): with ``M = A M_A + B M_B + C I``,
``M_A = (e1 e1^T + e2 e2^T)/2`` and ``M_B = e3 e3^T`` (read off (3.27)),
``Y = [M_A ddphi, M_B ddphi, ddphi, sgn(dphi)]`` (4 x 4) and ``S = I``.

Rolling model, body space (``_models/_rolling.py``), each equation multiplied by k (or k/s):
  ``A (8/k)(a_x - w v_y) + C (4/k) a_x + Nf (e1.sgn) = e1.tau``
  ``A (8/k)(a_y + w v_x) + C (4/k) a_y + Nf (e2.sgn) = e2.tau``
  ``B (16 s/k) dw + C (4 s/k) dw + Nf (e3.sgn) = e3.tau``
so ``Y`` is 3 x 4 and ``S = [e1; e2; e3]`` (the e4 component of tau does not enter).
Viscous friction ``b`` is not part of theta. Each model computes its own Y and S
(``Model.regressor``); [`regressor`][mecanum_jax.regressor] picks the model.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._friction import FRICTION_TERMS, Smoothing
from ._models import Model, model_of
from ._params import ModelParams, normal_force
from ._types import Wheels

THETA_NAMES = ("A", "B", "C", *(t.key for t in FRICTION_TERMS))
"""Names of the regressor's parameter vector theta = (A, B, C, N f), in order [kg m^2, kg m^2, kg m^2, N m]."""


def regressor(
    p: ModelParams, dphi: Wheels, ddphi: Wheels, model: str | Model = "paper", smoothing: Smoothing = "paper"
):
    """Regressor Y and selection S with ``Y @ theta == S @ inverse_dynamics(...)``.

    Args:
        p: only the geometry (R, r, sx, sy) is used.
        dphi: wheel rates [rad/s], shape (4,).
        ddphi: wheel accelerations [rad/s^2], shape (4,).
        model: 'paper' (wheel space, 4 equations) or 'rolling' (body space, 3 equations), a name
            in [`MODELS`][mecanum_jax.MODELS] or a [`Model`][mecanum_jax.Model].
        smoothing: approximation of sgn used in the friction column.

    Returns:
        ``(Y, S)``: Y of shape (4, 4) or (3, 4), columns for theta = (A, B, C, N f); S of shape
        (4, 4) or (3, 4), applied to the measured torques.
    """
    return model_of(model).regressor(p, dphi, ddphi, smoothing)


def theta_of(p: ModelParams):
    """theta = (A, B, C, N f) of a parameter set (f must be scalar).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        A (4,) array [kg m^2, kg m^2, kg m^2, N m], in the order of [`THETA_NAMES`][mecanum_jax.THETA_NAMES].
    """
    N = normal_force(p)
    return jnp.stack([p.A, p.B, p.C, *(N * getattr(p, t.field) for t in FRICTION_TERMS)])
