import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_model

import mecanum_jax as mj


def batch(ps):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *ps)


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_vmap_over_robots_equals_loop(model, key):
    ks = jax.random.split(key, 4)
    ps = [random_model(k) for k in ks]
    taus = [mj.multisine(k, amplitude=0.03) for k in ks]
    s0s = [mj.State.from_body(p, jnp.array([0.1 * i, 0.05, 0.2])) for i, p in enumerate(ps)]

    def run(p, s0, tau):
        return mj.simulate(p, s0, tau, 1e-3, 200, model=model, save_every=20)

    out = jax.jit(jax.vmap(run))(batch(ps), batch(s0s), batch(taus))
    for i in range(4):
        ref = run(ps[i], s0s[i], taus[i])
        for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(out), strict=True):
            np.testing.assert_allclose(b[i], a, rtol=1e-12, atol=1e-14)


def test_vmap_any_mix_of_batched_arguments(paper_params, key):
    """One parameter set, many initial states; many parameters, one shared torque."""
    s0s = batch([mj.State.from_body(paper_params, jnp.array([v, 0.0, 0.0])) for v in (0.1, 0.2, 0.3)])
    tau = mj.multisine(key)
    run = jax.vmap(lambda s0: mj.simulate(paper_params, s0, tau, 1e-3, 50))
    assert run(s0s).x_S.shape == (3, 51)
    As = jnp.array([1e-3, 1.1e-3])
    run2 = jax.vmap(lambda A: mj.simulate(paper_params.replace(A=A), mj.State.zeros(), tau, 1e-3, 50))
    tr = run2(As)
    assert tr.dphi.shape == (2, 51, 4) and not np.allclose(tr.dphi[0], tr.dphi[1])


def test_same_shapes_do_not_retrace(paper_params, key):
    traces = []

    def tau(t, state, args):
        traces.append(1)  # Python side effect runs once per trace
        return args * jnp.sin(t) * jnp.ones(4)

    s0 = mj.State.zeros()
    for amp in (0.1, 0.2, 0.3):
        mj.simulate(paper_params, s0, tau, 1e-3, 20, tau_args=jnp.asarray(amp))
    mj.simulate(paper_params.replace(A=2e-3), s0, tau, 1e-3, 20, tau_args=jnp.asarray(0.5), smoothing=20.0)
    n_first = len(traces)
    mj.simulate(paper_params.replace(A=3e-3), s0, tau, 1e-3, 20, tau_args=jnp.asarray(0.7), smoothing=30.0)
    assert len(traces) == n_first  # new values of params, args and sharpness: no retrace
    mj.simulate(paper_params, s0, tau, 1e-3, 40, tau_args=jnp.asarray(0.7))  # new length: retrace
    assert len(traces) > n_first


def test_eager_step_compiles_nothing_on_a_second_call(paper_params):
    """``step`` outside jit runs op by op: after a first call, another with new values compiles
    no program (an inner jit of the stages, built anew each call, would compile every one)."""
    compiles = []

    def on(event, duration, **kw):
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(duration)

    tau, tau2 = jnp.full(4, 0.05), jnp.full(4, 0.1)
    s = mj.step(paper_params, mj.State.zeros(), 0.0, 1e-3, tau, model="rolling")
    jax.monitoring.register_event_duration_secs_listener(on)
    try:
        s = mj.step(paper_params, s, 1e-3, 1e-3, tau2, model="rolling")
    finally:
        jax.monitoring.unregister_event_duration_listener(on)
    assert compiles == [] and float(s.x_S) > 0


def test_float32_in_float32_out(key):
    p = mj.ModelParams.paper().astype(jnp.float32)
    s0 = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), mj.State.zeros())
    tau = mj.multisine(key, dtype=jnp.float32)
    for sim in (mj.simulate, mj.simulate_platform):
        tr = sim(p, s0, tau, 1e-3, 20)
        assert all(x.dtype == jnp.float32 for x in jax.tree.leaves(tr)), jax.tree.map(lambda x: x.dtype, tr)
    samples = jnp.zeros((10, 4), jnp.float32)
    tr = mj.simulate(p, s0, samples, 1e-3, hold="linear")
    assert tr.dphi.dtype == jnp.float32
    assert mj.forward_dynamics(p, jnp.ones(4, jnp.float32), jnp.ones(4, jnp.float32), "rolling").dtype == jnp.float32
    assert mj.mass_matrix_inv(p).dtype == jnp.float32


def test_pytrees_have_every_number_as_leaf():
    p = mj.ModelParams.paper()
    assert len(jax.tree.leaves(p)) == 9  # b=None is an empty subtree
    assert len(jax.tree.leaves(p.replace(b=0.1))) == 10
    assert len(jax.tree.leaves(mj.PhysicalParams.paper())) == 11
    g = jax.grad(lambda p: mj.normal_force(p.to_model()) * p.f)(mj.PhysicalParams.paper())
    np.testing.assert_allclose(g.m_p, 9.81 / 4 * 0.002, rtol=1e-12)


def test_import_is_light_and_leaves_config_alone():
    code = (
        "import sys, jax; import mecanum_jax;"
        "assert not jax.config.jax_enable_x64, 'x64 changed';"
        "bad = [m for m in ('mcap', 'optax', 'mcap_ros2', 'matplotlib') if m in sys.modules];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def _entry_points(tau, traces):
    """One jitted function through simulate, simulate_platform and step, with traced values."""

    @jax.jit
    def final_x(p, v_body, dt, samples):
        traces.append(1)  # Python side effect: runs once per trace
        s0 = mj.State.from_body(p, v_body)
        a = mj.simulate(p, s0, tau, dt, 20, smoothing=p.g)  # traced sharpness too
        b = mj.simulate_platform(p, s0, samples, dt, 20, sample_dt=dt)
        c = mj.step(p, s0, 0.0, dt, samples[0])
        return a.x_S[-1] + b.x_S[-1] + c.x_S

    return final_x


def test_checked_entry_points_pass_traced_values_and_do_not_retrace(paper_params, key):
    """The boundary checks (tests/test_bad_inputs.py) look at concrete values only: under jit
    the same entry points take traced dt, parameters, states and torques, and new values of them
    compile nothing new (vmap's and grad's tracers: the slow test below)."""
    traces = []
    final_x = _entry_points(mj.multisine(key, amplitude=0.05), traces)
    v = jnp.array([0.2, 0.1, 0.3])
    samples = jnp.zeros((20, 4))
    x1 = final_x(paper_params, v, 1e-3, samples)
    x2 = final_x(paper_params.replace(A=2e-3), 0.5 * v, 2e-3, samples + 0.01)
    assert len(traces) == 1 and x1 != x2  # new values, same shapes: no retrace


@pytest.mark.slow  # two more programs of the three entry points (~6 s here)
def test_checked_entry_points_take_vmap_and_grad_tracers(paper_params, key):
    final_x = _entry_points(mj.multisine(key, amplitude=0.05), [])
    v = jnp.array([0.2, 0.1, 0.3])
    samples = jnp.zeros((20, 4))
    x1 = final_x(paper_params, v, 1e-3, samples)
    many = jax.vmap(final_x, in_axes=(None, 0, 0, None))(paper_params, jnp.stack([v, 2 * v]),
                                                         jnp.array([1e-3, 2e-3]), samples)
    np.testing.assert_allclose(many[0], x1, rtol=1e-12)

    g = jax.grad(lambda A, dt: final_x(paper_params.replace(A=A), v, dt, samples), argnums=(0, 1))(
        paper_params.A, 1e-3)
    assert all(np.isfinite(x) and x != 0 for x in g)


def test_shapes_are_checked_under_jit(paper_params):
    """A shape is known at trace time: a wrong one is refused inside jit as well."""
    with pytest.raises(mj.OptionError, match=r"^v_body = <array of shape \(2,\)>"):
        jax.jit(lambda v: mj.State.from_body(paper_params, v).dphi)(jnp.zeros(2))
    with pytest.raises(mj.OptionError, match=r"^dt = <array of shape \(2,\)>"):
        jax.jit(lambda dt: mj.simulate(paper_params, mj.State.zeros(), jnp.zeros(4), dt, 5).x_S)(jnp.ones(2))
