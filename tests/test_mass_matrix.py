import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_physical

import mecanum_jax as mj

EXACT = 1e-12


def kinetic_energy_36(pp: mj.PhysicalParams, dphi):
    """Kinetic energy (3.6) with the platform velocity from forward kinematics (2.16)-(2.18)."""
    k, s = pp.R + pp.r, pp.sx + pp.sy
    vx = k / 4 * (dphi[0] + dphi[1] + dphi[2] + dphi[3])  # (2.16)
    vy = k / 4 * (-dphi[0] + dphi[1] + dphi[2] - dphi[3])  # (2.17)
    w = k / (4 * s) * (-dphi[0] + dphi[1] - dphi[2] + dphi[3])  # (2.18)
    m_pc, I_pc = pp.m_p + 4 * pp.m_k, pp.I_pzp + 4 * pp.I_kzp  # (3.7), (3.8)
    return 0.5 * m_pc * (vx**2 + vy**2) + 0.5 * I_pc * w**2 + 0.5 * pp.I_k * jnp.sum(dphi**2)


@pytest.mark.parametrize("seed", range(4))
def test_mass_matrix_is_hessian_of_kinetic_energy(seed):
    pp = random_physical(jax.random.key(seed))
    H = jax.hessian(lambda d: kinetic_energy_36(pp, d))(jnp.zeros(4))
    np.testing.assert_allclose(mj.mass_matrix(pp.to_model()), H, rtol=1e-12, atol=1e-16)


def test_kinetic_energy_313_bracketed_reading(paper_params, key):
    """(3.13) read with brackets equals dphi^T M dphi / 2."""
    A, B, C = paper_params.A, paper_params.B, paper_params.C
    d1, d2, d3, d4 = jax.random.normal(key, (4,))
    e313 = (0.5 * (A + B + C) * (d1**2 + d2**2 + d3**2 + d4**2) + (A - B) * (d1 * d4 + d2 * d3)
            - B * (d1 * d2 + d3 * d4 - d1 * d3 - d2 * d4))
    dphi = jnp.array([d1, d2, d3, d4])
    np.testing.assert_allclose(mj.kinetic_energy(paper_params, dphi), e313, rtol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_inverse_closed_form_and_spd(seed):
    p = random_physical(jax.random.key(seed)).to_model()
    M, Mi = mj.mass_matrix(p), mj.mass_matrix_inv(p)
    np.testing.assert_allclose(M @ Mi, np.eye(4), atol=EXACT)
    np.testing.assert_allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(np.asarray(M)) > 0)
    # (3.30)'s denominator factorises: (2A + C)(4B + C)
    A, B, C = p.A, p.B, p.C
    np.testing.assert_allclose(8 * A * B + 2 * A * C + 4 * B * C + C**2, (2 * A + C) * (4 * B + C), rtol=1e-12)


def test_fixed_eigenvectors(paper_params):
    p = paper_params
    M = np.asarray(mj.mass_matrix(p))
    lam = {(1, 1, 1, 1): 2 * p.A + p.C, (-1, 1, 1, -1): 2 * p.A + p.C,
           (-1, 1, -1, 1): 4 * p.B + p.C, (1, 1, -1, -1): p.C}
    for v, l in lam.items():
        np.testing.assert_allclose(M @ np.array(v, float), l * np.array(v, float), rtol=1e-12)
    np.testing.assert_allclose(sorted(mj.eigenvalues(p)), sorted(np.linalg.eigvalsh(M)), rtol=1e-12)


def test_paper_lumped_values(paper_params):
    """Derived values of the Section 4 robot (A, B and the eigenvalues of M)."""
    np.testing.assert_allclose(
        [paper_params.A, paper_params.B, paper_params.C], [1.125e-3, 1.7917e-4, 5e-4], rtol=1e-4
    )
    np.testing.assert_allclose(mj.normal_force(paper_params), 8.829, rtol=1e-12)
    np.testing.assert_allclose(mj.normal_force(paper_params) * paper_params.f, 0.017658, rtol=1e-12)


def test_matrix_free_products_match(paper_params, key):
    from mecanum_jax._mass_matrix import apply_mass_matrix, solve_mass_matrix

    x = jax.random.normal(key, (4,))
    np.testing.assert_allclose(apply_mass_matrix(paper_params, x), mj.mass_matrix(paper_params) @ x, rtol=1e-12)
    np.testing.assert_allclose(solve_mass_matrix(paper_params, x), mj.mass_matrix_inv(paper_params) @ x, rtol=1e-12)
