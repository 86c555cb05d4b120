"""Gradient checks in log-scaled parameter coordinates (STYLE.md section 7)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import mecanum_jax as mj
from mecanum_jax.testing import check_param_grads

EPS = jnp.finfo(jnp.float64).resolution ** (1 / 3)  # central-difference step in log coordinates


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_forward_dynamics_grads(seed, model, paper_params):
    k1, k2 = jax.random.split(jax.random.key(seed))
    dphi = 1.0 + jax.random.uniform(k1, (4,))  # away from sgn(0)
    tau = jax.random.normal(k2, (4,))

    def f(log_scale, dphi, tau):
        p = jax.tree.map(lambda v, s: v * jnp.exp(s), paper_params, log_scale)
        return mj.forward_dynamics(p, dphi, tau, model=model)

    zeros = jax.tree.map(lambda v: jnp.zeros_like(jnp.asarray(v, float)), paper_params)
    check_grads(f, (zeros, dphi, tau), order=1, modes=("fwd", "rev"), eps=EPS)


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_inverse_dynamics_grads(model, paper_params, key):
    dphi = 1.0 + jax.random.uniform(key, (4,))
    ddphi = jax.random.normal(key, (4,))
    check_param_grads(lambda p: mj.inverse_dynamics(p, dphi, ddphi, model=model), paper_params)


# the rolling model's kernels are checked by test_forward_dynamics_grads and
# test_inverse_dynamics_grads; its 1000-step gradient (another ~12 s compilation) in the slow suite
@pytest.mark.parametrize("model", ["paper", pytest.param("rolling", marks=pytest.mark.slow)])
def test_simulate_1000_steps_grads(model, paper_params, key):
    tau = mj.multisine(key, amplitude=0.05)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))

    def loss(p):
        tr = mj.simulate(p, s0, tau, 1e-3, 1000, model=model, save_every=10)
        return jnp.stack([jnp.mean(tr.dphi**2), tr.x_S[-1], tr.beta[-1]])

    check_param_grads(loss, paper_params, fields=("A", "B", "C", "f"))


@pytest.mark.slow
def test_simulate_second_order_grads(paper_params, key):
    tau = mj.multisine(key, amplitude=0.05)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))
    check_param_grads(lambda p: mj.simulate(p, s0, tau, 1e-3, 200).x_S[-1], paper_params,
                      fields=("A", "B", "C", "f"), order=2)


# each model and each smoothing once in the fast suite: "paper" and a number share one compiled
# simulate per model, "sign" is another (each ~5-10 s of compilation here); the rest is slow
@pytest.mark.parametrize("model, smoothing", [
    ("paper", "paper"), ("paper", 50.0), ("rolling", "sign"),
    *(pytest.param(m, s, marks=pytest.mark.slow)
      for m, s in [("paper", "sign"), ("rolling", "paper"), ("rolling", 50.0)]),
])
def test_gradients_finite_at_rest(smoothing, model, paper_params):
    def loss(p):
        tr = mj.simulate(p, mj.State.zeros(), jnp.array([0.01, 0.0, -0.01, 0.0]), 1e-3, 50,
                         model=model, smoothing=smoothing)
        return jnp.sum(tr.dphi**2) + jnp.sum(mj.friction_torque(p, jnp.zeros(4), smoothing))

    g = jax.grad(loss)(paper_params)
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(g))
    gd = jax.grad(lambda d: jnp.sum(mj.forward_dynamics(paper_params, d, jnp.zeros(4), model, smoothing)))(jnp.zeros(4))
    assert np.all(np.isfinite(gd))


def test_check_param_grads_catches_a_wrong_gradient(paper_params):
    """The helper must fail on a function whose custom derivative is wrong."""

    @jax.custom_jvp
    def bad(a):
        return jnp.sin(a)

    @bad.defjvp
    def _bad_jvp(primals, tangents):
        return jnp.sin(primals[0]), 2.0 * jnp.cos(primals[0]) * tangents[0]

    with pytest.raises(AssertionError):
        check_param_grads(lambda p: bad(p.A * 1e3), paper_params, fields=("A",))
