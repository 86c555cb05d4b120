import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_model

import mecanum_jax as mj

EXACT = 1e-13  # float64 round-off of a few multiply-adds


@pytest.mark.parametrize("seed", range(3))
def test_jod_is_left_inverse_and_pseudoinverse(seed):
    p = random_model(jax.random.key(seed))
    J, Jod = mj.jacobian(p), mj.jacobian_pinv(p)
    np.testing.assert_allclose(Jod @ J, np.eye(3), atol=EXACT)
    np.testing.assert_allclose(Jod, np.linalg.pinv(np.asarray(J)), rtol=1e-10)  # (2.13)


@pytest.mark.parametrize("seed", range(3))
def test_kinematics_match_matrices(seed):
    k1, k2, k3 = jax.random.split(jax.random.key(seed), 3)
    p = random_model(k1)
    v = jax.random.normal(k2, (3,))
    dphi = jax.random.normal(k3, (4,))
    np.testing.assert_allclose(mj.inverse_kinematics(p, v), mj.jacobian(p) @ v, rtol=1e-12)
    np.testing.assert_allclose(mj.forward_kinematics(p, dphi), mj.jacobian_pinv(p) @ dphi, rtol=1e-12)
    np.testing.assert_allclose(mj.forward_kinematics(p, mj.inverse_kinematics(p, v)), v, rtol=1e-12)


def test_wheel_signs_follow_conventions(paper_params):
    """Forward motion spins all wheels forward; left motion and CCW yaw give the printed signs."""
    p = paper_params
    k, s = p.R + p.r, p.sx + p.sy
    np.testing.assert_allclose(mj.inverse_kinematics(p, jnp.array([1.0, 0, 0])), np.ones(4) / k)
    np.testing.assert_allclose(mj.inverse_kinematics(p, jnp.array([0, 1.0, 0])), np.array([-1, 1, 1, -1]) / k)
    np.testing.assert_allclose(mj.inverse_kinematics(p, jnp.array([0, 0, 1.0])), s * np.array([-1, 1, -1, 1]) / k)


def test_null_motion_moves_nothing(paper_params):
    np.testing.assert_allclose(mj.forward_kinematics(paper_params, jnp.array(mj.NULL_TORQUE)), 0.0, atol=EXACT)


def test_world_body_rotation_round_trip(key):
    beta, v = jax.random.normal(key, (2,))[0], jax.random.normal(key, (3,))
    np.testing.assert_allclose(mj.world_to_body(beta, mj.body_to_world(beta, v)), v, rtol=1e-12)
    # (3.31): a world velocity along the body x axis has no lateral component
    w = jnp.array([jnp.cos(beta), jnp.sin(beta), 0.0])
    np.testing.assert_allclose(mj.world_to_body(beta, w), [1.0, 0.0, 0.0], atol=EXACT)


def test_kernels_broadcast_over_trailing_batch(paper_params, key):
    """(4, B) structure-of-arrays inputs give the same as vmap over (B, 4)."""
    v = jax.random.normal(key, (3, 7))
    out = mj.inverse_kinematics(paper_params, v)
    ref = jax.vmap(lambda vi: mj.inverse_kinematics(paper_params, vi))(v.T).T
    np.testing.assert_allclose(out, ref, rtol=1e-12)
