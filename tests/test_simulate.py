import functools

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp

import mecanum_jax as mj
from mecanum_jax._paper_check import section5_check

# Section 5 acceptance thresholds: RK4, dt = 1e-3, 10 s, from the set state
POS_TOL, VEL_TOL = 1e-10, 1e-9


@functools.cache
def _check(hold=None, dt=1e-3, from_rest=False):
    """section5_check of the paper's robot on the whole Section 5 path, each run once: the tests
    share the runs (and so the shapes, and the compiled programs)."""
    return section5_check(mj.ModelParams.paper(), dt=dt, hold=hold, from_rest=from_rest)


@pytest.fixture(scope="module")
def section5():
    return _check()


@pytest.mark.parametrize("form", ["wheel", "platform"])
def test_section5_check(section5, form):
    e = section5.errors[form]
    assert max(e["x_S"], e["y_S"], e["beta"]) <= POS_TOL, e
    assert max(e["dx_S"], e["dy_S"], e["dbeta"]) <= VEL_TOL, e
    # the set path itself: a straight line at alpha (5.1), pairs 1,4 and 2,3 of torques equal
    np.testing.assert_allclose(section5.set_pose[:, 1], np.tan(np.pi / 6) * section5.set_pose[:, 0], atol=1e-15)
    np.testing.assert_allclose(section5.tau[:, 0], section5.tau[:, 3], rtol=1e-12)
    np.testing.assert_allclose(section5.tau[:, 1], section5.tau[:, 2], rtol=1e-12)


# the README's figures for held torques ("What is implemented"): max position error on the
# Section 5 path, RK4 at dt = 1e-3 s, torques sampled at dt
HOLD_ERRORS = {"zoh": 2.2e-4, "linear": 3.7e-7}


@pytest.mark.parametrize("hold", sorted(HOLD_ERRORS))
def test_hold_accuracy_on_section5_path(hold):
    """A held torque is another input: its error is that of the hold, not of the integrator."""
    res = _check(hold)
    for form in ("wheel", "platform"):
        err = max(res.errors[form]["x_S"], res.errors[form]["y_S"])
        assert f"{err:.1e}" == f"{HOLD_ERRORS[hold]:.1e}", (form, err)  # the README's two digits


def test_section5_from_rest_leaves_profile_offset():
    """Starting from rest misses v_S(0) ~ 2.3e-5 m/s: an offset of order 1e-6 m remains."""
    rest = _check(from_rest=True).errors["wheel"]
    v0 = float(mj.speed_profile(0.0))
    assert 1e-5 < v0 < 1e-4
    assert 1e-7 < rest["x_S"] < 1e-5


def test_section5_zero_order_hold_is_first_order():
    """Sampled, held torque cannot reach the function's accuracy: error halves with dt."""
    e = [_check("zoh", dt).errors["wheel"]["x_S"] for dt in (2e-3, 1e-3)]
    assert 1.7 < e[0] / e[1] < 2.3, e
    lin = [_check("linear", dt).errors["wheel"]["x_S"] for dt in (2e-3, 1e-3)]
    assert 3.0 < lin[0] / lin[1] < 5.0, lin  # linear hold: second order


@pytest.mark.parametrize("integrator,order", [("rk4", 4), ("heun", 2), ("euler", 1)])
def test_integrator_order(integrator, order, paper_params, key):
    tau = mj.multisine(key, amplitude=0.05)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))
    ref = mj.simulate(paper_params, s0, tau, 1e-3 / 8, 8 * 800, integrator="rk4")
    errs = []
    # steps of 2 ms and 1 ms to t = 0.8 s (coarser steps are outside RK4's asymptotic range for
    # the stiff e4 mode), as one program: 800 steps of dt, read at step 0.8 s / dt
    for dt in (2e-3, 1e-3):
        tr = mj.simulate(paper_params, s0, tau, dt, 800, integrator=integrator)
        errs.append(float(jnp.max(jnp.abs(tr.dphi[round(0.8 / dt)] - ref.dphi[-1]))))
    rate = np.log2(errs[0] / errs[1])
    assert abs(rate - order) < 0.4, (errs, rate)


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_energy_balance(model, paper_params, key):
    """Kinetic energy changes by the work of the torques minus friction (rolling: Coriolis does no work)."""
    tau = mj.multisine(key, amplitude=0.08)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, -0.1, 0.8]))
    tr = mj.simulate(paper_params, s0, tau, 1e-3, 3000, model=model)
    T = jax.vmap(lambda d: mj.kinetic_energy(paper_params, d, model))(tr.dphi)
    P = jax.vmap(lambda d, u: mj.power(paper_params, d, u))(tr.dphi, tr.tau)
    work = simpson(np.asarray(P), x=np.asarray(tr.t))
    assert abs(float(T[-1] - T[0])) > 1e-3  # the check is not vacuous
    # RK4 at dt = 1e-3 leaves relative state errors of a few 1e-8 here (see test_integrator_order)
    np.testing.assert_allclose(float(T[-1] - T[0]), work, rtol=1e-7, atol=1e-12)


def test_free_robot_moves_straight_in_rolling_model_only(paper_params):
    """No torque, no friction, I_k tiny: S must move on a straight line at constant speed."""
    p = paper_params.replace(C=1e-12, f=0.0)  # m_e = m_pc (1 + 4e-10): rotation of v off by that
    s0 = mj.State.from_body(p, jnp.array([0.5, 0.0, 2.0]))
    out = {}
    for model in ("rolling", "paper"):
        tr = mj.simulate(p, s0, jnp.zeros(4), 1e-3, 3000, model=model)
        y = np.asarray(tr.y_S)
        out[model] = np.max(np.abs(y - 0.0)), np.ptp(np.hypot(*np.asarray(tr.v_world[:, :2]).T))
        assert np.ptp(np.asarray(tr.v_world[:, 2])) < 1e-9  # spin rate constant in both
    assert out["rolling"][0] < 1e-6 and out["rolling"][1] < 1e-6  # straight, constant speed
    assert out["paper"][0] > 0.1  # the printed model carries S round a circle


def test_forms_agree_when_Q_has_no_null_component(paper_params, key):
    """Paper model: wheel space and platform form give the same motion when e4 . Q = 0."""
    p = paper_params.replace(f=0.0)
    base = mj.multisine(key, amplitude=0.05)

    def tau(t, state):
        u = base(t)
        return u - jnp.sum(u * jnp.array(mj.NULL_TORQUE)) / 4 * jnp.array(mj.NULL_TORQUE)

    s0 = mj.State.from_body(p, jnp.array([0.1, 0.2, 0.3]), beta=0.4)
    a = mj.simulate(p, s0, tau, 1e-3, 2000)
    b = mj.simulate_platform(p, s0, tau, 1e-3, 2000)
    for name in ("x_S", "y_S", "beta", "dphi", "v_world"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-11)


def test_vector_field_with_scipy(paper_params, key):
    """Reference: scipy's adaptive solver on the same vector_field agrees with RK4."""
    tau = mj.multisine(key)
    vf = jax.jit(functools.partial(mj.vector_field, model="rolling"))
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))
    flat0, unravel = jax.flatten_util.ravel_pytree(s0)

    def f(t, y):
        return np.asarray(jax.flatten_util.ravel_pytree(vf(t, unravel(jnp.asarray(y)), (paper_params, tau)))[0])

    sol = solve_ivp(f, (0.0, 1.0), np.asarray(flat0), rtol=1e-11, atol=1e-12, method="DOP853")
    tr = mj.simulate(paper_params, s0, tau, 1e-3, 1000, model="rolling")
    np.testing.assert_allclose(jax.flatten_util.ravel_pytree(tr.final_state())[0], sol.y[:, -1], rtol=1e-8, atol=1e-10)


def test_step_matches_simulate(paper_params, key):
    tau = mj.multisine(key)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))
    s = s0
    for n in range(5):
        s = mj.step(paper_params, s, n * 1e-3, 1e-3, tau)
    tr = mj.simulate(paper_params, s0, tau, 1e-3, 5)
    np.testing.assert_allclose(
        jax.flatten_util.ravel_pytree(s)[0], jax.flatten_util.ravel_pytree(tr.final_state())[0], rtol=1e-13
    )


def test_sampled_torque_hold_semantics(paper_params):
    """Sample j acts on [j Ts, (j+1) Ts): a torque step at a sample edge acts exactly there."""
    samples = jnp.zeros((10, 4)).at[5:].set(0.1)
    s0 = mj.State.zeros()
    tr = mj.simulate(paper_params, s0, samples, 1e-3, 40, sample_dt=4e-3)
    assert tr.t.shape == (41,)
    np.testing.assert_array_equal(np.asarray(tr.tau[:20, 0]), 0.0)
    np.testing.assert_allclose(np.asarray(tr.tau[20:, 0]), 0.1)
    assert float(jnp.max(jnp.abs(tr.dphi[20]))) == 0.0  # nothing moved before the step
    default = mj.simulate(paper_params, s0, samples, 1e-3, sample_dt=4e-3)  # n_steps from the span
    assert default.t.shape == (41,)


def test_save_every_and_remat_give_the_same(paper_params, key):
    tau = mj.multisine(key)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))
    full = mj.simulate(paper_params, s0, tau, 1e-3, 100)
    sparse = mj.simulate(paper_params, s0, tau, 1e-3, 100, save_every=10, remat=True)
    assert sparse.t.shape == (11,)
    for name in ("t", "phi", "dphi", "ddphi", "tau", "x_S", "v_world"):
        np.testing.assert_allclose(getattr(sparse, name), getattr(full, name)[::10], rtol=1e-13, atol=1e-15)


# two gradient programs (~5 s of compiling here): slow; in the fast suite gradients through
# remat=True drive test_examples.py::test_optimal_torques_moves_towards_target, and the forward
# pass with save_every and remat is compared above
@pytest.mark.slow
def test_remat_gives_the_same_gradient(paper_params, key):
    tau = mj.multisine(key)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, 0.1, 0.5]))

    def loss(A, remat):
        tr = mj.simulate(paper_params.replace(A=A), s0, tau, 1e-3, 100, save_every=10, remat=remat)
        return jnp.sum(tr.x_S**2)

    g = [jax.grad(loss)(paper_params.A, r) for r in (False, True)]
    np.testing.assert_allclose(g[0], g[1], rtol=1e-12)


def test_bad_inputs_raise_clear_errors(paper_params):
    s0 = mj.State.zeros()
    with pytest.raises(mj.OptionError, match=r"^tau = <array of shape \(10, 3\)>: must be a callable"):
        mj.simulate(paper_params, s0, jnp.zeros((10, 3)), 1e-3, 10)
    with pytest.raises(mj.OptionError, match="^n_steps = None: is required"):
        mj.simulate(paper_params, s0, jnp.zeros(4), 1e-3)
    with pytest.raises(mj.OptionError, match=r"^save_every = 3: must divide n_steps \(10\)"):
        mj.simulate(paper_params, s0, jnp.zeros(4), 1e-3, 10, save_every=3)
    with pytest.raises(mj.OptionError, match="^integrator = 'rk45': must be one of 'rk4', 'heun', 'euler'"):
        mj.simulate(paper_params, s0, jnp.zeros(4), 1e-3, 10, integrator="rk45")
    with pytest.raises(mj.OptionError, match=r"^tau = <array of shape \(3, 4\)>: must have shape \(4,\)"):
        mj.step(paper_params, s0, 0.0, 1e-3, jnp.zeros((3, 4)))
    with pytest.raises(mj.OptionError, match="^hold = 'cubic'"):
        mj.simulate(paper_params, s0, jnp.zeros((5, 4)), 1e-3, 10, hold="cubic")


def test_rolling_model_wheel_and_platform_forms_agree(paper_params, key):
    """The rolling model has three degrees of freedom in both forms: same motion for any torque."""
    tau = mj.multisine(key, amplitude=0.08)
    s0 = mj.State.from_body(paper_params, jnp.array([0.2, -0.1, 0.8]), beta=0.3)
    a = mj.simulate(paper_params, s0, tau, 1e-3, 2000, model="rolling")
    b = mj.simulate_platform(paper_params, s0, tau, 1e-3, 2000, model="rolling")
    assert float(jnp.max(jnp.abs(a.beta))) > 0.5  # it turned and translated
    # different coordinates, so agreement to RK4's truncation error at dt = 1e-3 (~1e-8 relative,
    # see test_integrator_order), not to round-off
    for name in ("x_S", "y_S", "beta", "dphi", "phi", "v_world", "ddphi"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-6, atol=1e-7)
