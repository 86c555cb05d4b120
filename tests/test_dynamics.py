import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_model

import mecanum_jax as mj

E4 = np.array(mj.NULL_TORQUE)
ROUNDOFF = 1e-11  # relative float64 round-off through a few divisions by C ~ 1e-4


def rolling_rates(p, key):
    """Wheel rates in the range of J (a kinematically consistent motion)."""
    return mj.inverse_kinematics(p, jax.random.normal(key, (3,)) * jnp.array([0.5, 0.5, 2.0]))


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("smoothing", ["paper", "sign", 3.0])
def test_paper_inverse_undoes_forward(seed, smoothing):
    k1, k2, k3 = jax.random.split(jax.random.key(seed), 3)
    p = random_model(k1)
    dphi, tau = jax.random.normal(k2, (4,)), jax.random.normal(k3, (4,))
    ddphi = mj.forward_dynamics(p, dphi, tau, smoothing=smoothing)
    np.testing.assert_allclose(mj.inverse_dynamics(p, dphi, ddphi, smoothing=smoothing), tau, rtol=ROUNDOFF, atol=1e-12)
    # (3.29) with the closed-form (3.30)
    Q = tau - mj.friction_torque(p, dphi, smoothing)
    np.testing.assert_allclose(ddphi, mj.mass_matrix_inv(p) @ Q, rtol=1e-10)


@pytest.mark.parametrize("seed", range(3))
def test_rolling_inverse_undoes_forward_up_to_null_torque(seed):
    k1, k2, k3 = jax.random.split(jax.random.key(seed), 3)
    p = random_model(k1)
    dphi, tau = rolling_rates(p, k2), jax.random.normal(k3, (4,))
    ddphi = mj.forward_dynamics(p, dphi, tau, model="rolling")
    np.testing.assert_allclose(E4 @ ddphi, 0.0, atol=1e-9)  # stays in range(J)
    back = mj.inverse_dynamics(p, dphi, ddphi, model="rolling")
    diff = np.asarray(back - tau)
    np.testing.assert_allclose(diff - (E4 @ diff) / 4 * E4, 0.0, atol=1e-10)  # only along e4
    assert abs(E4 @ back) < 1e-10  # minimum norm: no e4 component
    # any multiple of e4 moves nothing
    moved = mj.forward_dynamics(p, dphi, tau + 0.7 * E4, model="rolling")
    np.testing.assert_allclose(moved, ddphi, rtol=1e-10)


@pytest.mark.parametrize("seed", range(2))
def test_models_agree_without_rotation_or_translation(seed):
    """Printed and rolling models agree for pure translation and for pure rotation (``_dynamics`` docstring)."""
    k1, k2 = jax.random.split(jax.random.key(seed))
    p = random_model(k1)
    tau = jax.random.normal(k2, (4,))
    tau = tau - (E4 @ tau) / 4 * E4  # the paper's e4 mode is then unforced...
    p0 = p.replace(f=0.0)  # ...and friction cannot force it
    for v in ([0.3, -0.2, 0.0], [0.0, 0.0, 1.5]):
        dphi = mj.inverse_kinematics(p, jnp.array(v))
        np.testing.assert_allclose(
            mj.forward_dynamics(p0, dphi, tau, "rolling"),
            mj.forward_dynamics(p0, dphi, tau, "paper"),
            rtol=1e-10,
            atol=1e-12,
        )
    dphi = mj.inverse_kinematics(p, jnp.array([0.3, -0.2, 1.0]))  # both at once: they differ
    assert not np.allclose(mj.forward_dynamics(p0, dphi, tau, "rolling"), mj.forward_dynamics(p0, dphi, tau, "paper"))


def test_rolling_matches_newton_euler_in_body_frame(paper_params, key):
    """Newton in the rotating body frame: m dv_x/dt - m w v_y = F_x (``_dynamics`` docstring, step 3) with I_k -> 0."""
    p = paper_params.replace(C=1e-12, f=0.0)
    v = jnp.array([0.4, -0.1, 1.2])
    tau = jax.random.normal(key, (4,)) * 0.01
    a = mj.body_acceleration(p, v, tau, "rolling")
    m, k, s = mj.platform_mass(p), p.R + p.r, p.sx + p.sy
    I_pc = 16 * s**2 * p.B / k**2  # from (3.10)
    F = mj.jacobian(p).T @ tau  # wrench of the wheel torques on the platform
    np.testing.assert_allclose(m * (a[0] - v[2] * v[1]), F[0], rtol=1e-6)
    np.testing.assert_allclose(m * (a[1] + v[2] * v[0]), F[1], rtol=1e-6)
    np.testing.assert_allclose(I_pc * a[2], F[2], rtol=1e-6)


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_platform_form_matches_wheel_space(model, paper_params, key):
    """(3.48)-(3.50) give the same accelerations as the wheel-space model, mapped by (3.33)-(3.35)."""
    k1, k2, k3 = jax.random.split(key, 3)
    p = paper_params
    beta = jax.random.normal(k1, ())
    v_body = jax.random.normal(k2, (3,)) * 0.3
    tau = jax.random.normal(k3, (4,)) * 0.05
    vel = mj.body_to_world(beta, v_body)
    acc = mj.platform_dynamics(p, beta, vel, tau, model=model)
    dphi = mj.inverse_kinematics(p, v_body)
    ddphi = mj.forward_dynamics(p, dphi, tau, model=model)

    def world_vel(t):  # d/dt R(beta + w t) v(t) with dv = J_od ddphi
        return mj.body_to_world(beta + v_body[2] * t, v_body + t * mj.forward_kinematics(p, ddphi))

    np.testing.assert_allclose(acc, jax.jacfwd(world_vel)(0.0), rtol=1e-10, atol=1e-12)


def test_friction_options(paper_params):
    p = paper_params
    d = jnp.array([-2.0, -0.01, 0.01, 2.0])
    N_f = mj.normal_force(p) * p.f
    np.testing.assert_allclose(mj.friction_torque(p, d, "sign"), N_f * np.sign(d))
    paper = 2 / (1 + np.exp(-10 * np.asarray(d))) - 1  # (4.2)
    np.testing.assert_allclose(mj.friction_torque(p, d), N_f * paper, rtol=1e-12)
    sharp = 2 / (1 + np.exp(-50 * np.asarray(d))) - 1
    np.testing.assert_allclose(mj.friction_torque(p, d, 50.0), N_f * sharp, rtol=1e-12)
    with pytest.raises(mj.OptionError, match="^smoothing = 'tanh': must be 'paper', 'sign' or a sharpness"):
        mj.friction_torque(p, d, "tanh")


def test_per_wheel_friction_and_viscous(paper_params):
    f4 = jnp.array([0.001, 0.002, 0.003, 0.004])
    p = paper_params.replace(f=f4, b=jnp.array([0.0, 0.01, 0.0, 0.02]))
    d = jnp.array([1.0, 2.0, -1.0, 3.0])
    expect = mj.normal_force(p) * f4 * np.sign(d) + np.array([0.0, 0.02, 0.0, 0.06])
    np.testing.assert_allclose(mj.friction_torque(p, d, "sign"), expect, rtol=1e-12)


def test_model_name_checked(paper_params):
    with pytest.raises(mj.OptionError, match="^model = 'ideal': must be one of 'paper', 'rolling'"):
        mj.forward_dynamics(paper_params, jnp.zeros(4), jnp.zeros(4), model="ideal")


def test_checked_constructor_names_field():
    good = dict(A=1e-3, B=2e-4, C=5e-4, f=0.002, R=0.035, r=0.015, sx=0.095, sy=0.158)
    mj.ModelParams.checked(**good)
    with pytest.raises(mj.OptionError, match=r"^B = -1.0: must be finite and > 0"):
        mj.ModelParams.checked(**{**good, "B": -1.0})
    with pytest.raises(mj.OptionError, match=r"^C = nan: must be finite and > 0"):
        mj.ModelParams.checked(**{**good, "C": float("nan")})
