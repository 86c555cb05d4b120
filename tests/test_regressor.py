import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_model

import mecanum_jax as mj


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_regressor_reproduces_inverse_dynamics(seed, model):
    k1, k2, k3 = jax.random.split(jax.random.key(seed), 3)
    p = random_model(k1)
    dphi = jax.random.normal(k2, (4,))
    if model == "rolling":
        dphi = mj.inverse_kinematics(p, mj.forward_kinematics(p, dphi))
    ddphi = jax.random.normal(k3, (4,))
    Y, S = mj.regressor(p, dphi, ddphi, model=model)
    tau = mj.inverse_dynamics(p, dphi, ddphi, model=model)
    np.testing.assert_allclose(Y @ mj.theta_of(p), S @ tau, rtol=1e-10, atol=1e-13)
    # adding the null torque changes nothing the rolling regressor sees
    if model == "rolling":
        np.testing.assert_allclose(S @ (tau + 3.0 * jnp.array(mj.NULL_TORQUE)), S @ tau, atol=1e-12)


def test_least_squares_recovers_theta(paper_params, key):
    """Stacked regressors from random rates/accelerations give theta back exactly."""
    ks = jax.random.split(key, 2)
    dphi = jax.random.normal(ks[0], (50, 4))
    ddphi = jax.random.normal(ks[1], (50, 4))
    Y, S = jax.vmap(lambda a, b: mj.regressor(paper_params, a, b))(dphi, ddphi)
    tau = jax.vmap(lambda a, b: mj.inverse_dynamics(paper_params, a, b))(dphi, ddphi)
    rhs = jnp.einsum("nij,nj->ni", S, tau).reshape(-1)
    theta, *_ = jnp.linalg.lstsq(Y.reshape(-1, 4), rhs)
    np.testing.assert_allclose(theta, mj.theta_of(paper_params), rtol=1e-9)


def test_the_friction_terms_are_one_table_across_packages():
    """The core's friction terms (torque, regressor column, theta name) and identification's
    (what the fit reports of each) name the same terms in the same order."""
    import identification
    from mecanum_jax.internal import FRICTION_TERMS

    core = [(t.key, t.field) for t in FRICTION_TERMS]
    assert [(t.key, t.field) for t in identification.FRICTION] == core
    assert mj.THETA_NAMES == ("A", "B", "C", *(k for k, _ in core))
