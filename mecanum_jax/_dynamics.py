"""Forward and inverse dynamics, body acceleration and energy of a model, and the world-frame
platform form (3.48)-(3.50) of [HR2017].

The models are objects (``_models``): the printed model ``"paper"`` ((3.28), (3.29)) and the
corrected rolling-without-slip model ``"rolling"`` (derived in ``_models/_rolling.py``). Each
function here takes a model by name or as a [`Model`][mecanum_jax.Model] and calls its method
while tracing, so a compiled program holds only that model's equations.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._friction import Smoothing, friction_torque
from ._kinematics import body_to_world, inverse_kinematics, world_to_body
from ._models import Model, model_of
from ._params import ModelParams
from ._types import Body, Scalar, Wheels

NULL_TORQUE = (1.0, 1.0, -1.0, -1.0)  # e4: moves no platform in the rolling model
"""The torque direction e4 = [1, 1, -1, -1] (per wheel, dimensionless).

In the rolling model it moves no platform, so any multiple of it may be added to a torque."""


def body_acceleration(p: ModelParams, v_body: Body, Q: Wheels, model: str | Model = "paper") -> Body:
    """Body-frame acceleration ``d/dt [v_x, v_y, w]`` from generalised forces Q.

    ``model="paper"``: (3.48)-(3.50) read in the body frame, ``J_od M^-1 Q``.
    ``model="rolling"``: adds the terms ``+m_pc w v_y`` and ``-m_pc w v_x`` (``_models/_rolling.py``).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        v_body: body velocity ``[v_x, v_y, w]`` [m/s, m/s, rad/s].
        Q: generalised wheel forces, torque minus friction ``tau - N f sgn(dphi)`` [N m], (4,).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS], or a [`Model`][mecanum_jax.Model]).

    Returns:
        ``[dv_x, dv_y, dw]`` [m/s^2, m/s^2, rad/s^2].
    """
    return model_of(model).body_acceleration(p, v_body, Q)


def forward_dynamics(
    p: ModelParams, dphi: Wheels, tau: Wheels, model: str | Model = "paper", smoothing: Smoothing = "paper"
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
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS], or a [`Model`][mecanum_jax.Model]).
        smoothing: approximation of sgn, see ``friction_torque``.

    Returns:
        ddphi [rad/s^2], leading axis 4.

    Examples:
        The wheel accelerations of a robot driving and turning; the inverse dynamics gives the
        torques back:

        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> dphi = mj.inverse_kinematics(p, jnp.array([0.3, 0.0, 0.5]))  # body velocity -> wheel rates
        >>> tau = jnp.array([0.02, 0.03, 0.02, 0.03])
        >>> ddphi = mj.forward_dynamics(p, dphi, tau, model="rolling")
        >>> bool(jnp.allclose(mj.inverse_dynamics(p, dphi, ddphi, model="rolling"), tau))
        True
    """
    return model_of(model).forward_dynamics(p, dphi, tau, smoothing)


def inverse_dynamics(
    p: ModelParams, dphi: Wheels, ddphi: Wheels, model: str | Model = "paper", smoothing: Smoothing = "paper"
) -> Wheels:
    """Wheel torques that produce ``ddphi`` at rates ``dphi``.

    ``model="paper"``: eq. (3.28) ``tau = M ddphi + N f sgn(dphi)``.
    ``model="rolling"``: the minimum-norm torques of the corrected model. Any multiple of
    ``e4 = [1, 1, -1, -1]`` (``NULL_TORQUE``) may be added: the ground takes it and nothing
    moves differently. ``dphi`` and ``ddphi`` are read through ``J_od`` (their e4 parts are
    ignored).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        dphi: wheel rates [rad/s], (4,) in wheel order 1 FL, 2 FR, 3 RL, 4 RR.
        ddphi: wheel accelerations [rad/s^2], (4,).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS], or a [`Model`][mecanum_jax.Model]).
        smoothing: approximation of sgn in the friction ([`friction_torque`][mecanum_jax.friction_torque]): 'paper',
            'sign' or a sharpness [s/rad].

    Returns:
        The wheel torques tau [N m], (4,).

    Examples:
        The torques that keep a turning robot's wheel rates steady (no acceleration):

        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> dphi = mj.inverse_kinematics(p, jnp.array([0.3, 0.0, 0.5]))
        >>> tau = mj.inverse_dynamics(p, dphi, jnp.zeros(4))
        >>> bool(jnp.allclose(mj.forward_dynamics(p, dphi, tau), 0.0, atol=1e-9))
        True
    """
    return model_of(model).inverse_dynamics(p, dphi, ddphi, smoothing)


def platform_dynamics(
    p: ModelParams, beta: Scalar, vel_world: Body, tau: Wheels, model: str | Model = "paper",
    smoothing: Smoothing = "paper",
) -> Body:
    """World-frame accelerations ``[ddx_S, ddy_S, ddbeta]``, eqs. (3.48)-(3.50).

    Wheel rates for the friction follow from (3.31)-(3.32) and (2.9).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        beta: heading of the platform [rad].
        vel_world: world velocity ``[dx_S, dy_S, dbeta]`` [m/s, m/s, rad/s].
        tau: wheel torques [N m], (4,).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS], or a [`Model`][mecanum_jax.Model]).
        smoothing: approximation of sgn in the friction ([`friction_torque`][mecanum_jax.friction_torque]).

    Returns:
        ``[ddx_S, ddy_S, ddbeta]`` [m/s^2, m/s^2, rad/s^2].

    Note:
        The friction signs are those of (3.41); the bracket of the printed (3.37) has them
        wrong. ``N_i = G_r / 4`` (3.47) throughout; ``f`` may still be per wheel.
    """
    return platform_rates(p, beta, vel_world, tau, model, smoothing)[0]


def platform_rates(p: ModelParams, beta, vel_world, tau, model: str | Model, smoothing: Smoothing):
    """World acceleration, body acceleration and wheel rates of the platform form."""
    v = world_to_body(beta, vel_world)  # (3.31)-(3.32)
    dphi = inverse_kinematics(p, v)  # (2.9)
    Q = tau - friction_torque(p, dphi, smoothing)
    a = model_of(model).body_acceleration(p, v, Q)  # (3.48)-(3.50) solved for the body-frame terms
    # d/dt of the world velocity R(beta) v: R(beta) dv/dt + dbeta [-dy_S, dx_S].
    acc = body_to_world(beta, a)
    acc = jnp.stack([acc[0] - vel_world[2] * vel_world[1], acc[1] + vel_world[2] * vel_world[0], acc[2]])
    return acc, a, dphi


def kinetic_energy(p: ModelParams, dphi: Wheels, model: str | Model = "paper") -> Scalar:
    """Kinetic energy: (3.13) ``dphi^T M dphi / 2``; the rolling model drops the e4 mode.

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        dphi: wheel rates [rad/s], (4,).
        model: 'paper' or 'rolling' (a name in [`MODELS`][mecanum_jax.MODELS], or a [`Model`][mecanum_jax.Model]).

    Returns:
        The kinetic energy [J].
    """
    return model_of(model).kinetic_energy(p, dphi)


def power(p: ModelParams, dphi: Wheels, tau: Wheels, smoothing: Smoothing = "paper") -> Scalar:
    """Power of the torques minus friction, ``dphi . Q`` (rate of change of kinetic energy).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        dphi: wheel rates [rad/s], (4,).
        tau: wheel torques [N m], (4,).
        smoothing: approximation of sgn in the friction ([`friction_torque`][mecanum_jax.friction_torque]).

    Returns:
        The power [W].
    """
    Q = tau - friction_torque(p, dphi, smoothing)
    return jnp.sum(dphi * Q, axis=0)
