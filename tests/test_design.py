"""Experiment design (``identification.design``): the path family, the targets, the information
against the fit's own kernel, limits at every sample, reproducibility, and bad input.

One small plan (4 s, printed model, few optimiser steps) is designed once per module and shared;
its program is compiled once (the CLI test in ``test_design_cli.py`` reuses the same structure).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _design_util import SMALL, small_plan
from jax.test_util import check_grads

import identification as idf
import mecanum_jax as mj
from identification.design import DesignOptions, FourierPath, Limits
from identification.design._path import coefficient_scale, path_of
from identification.design._targets import choose_targets
from mecanum_jax.logs import Sensor

LIMIT_TOL = 1e-9  # used / allowed may reach 1 up to rounding (the bisection stops inside)


@pytest.fixture(scope="module")
def plan():
    return small_plan()  # shared with test_design_closed_loop.py in one process


def test_path_rests_at_both_ends_and_returns():
    rng = np.random.default_rng(0)
    K, T = 6, 5.0
    path = path_of(jnp.asarray(rng.standard_normal((3, 2, K))), coefficient_scale(K, T, (0.5, 0.5, 1.0)),
                   jnp.asarray([1.0, 0.5, 0.2]), T)
    for t in (0.0, T):
        pose, vel, acc = path.kinematics(t)
        np.testing.assert_allclose(pose, [1.0, 0.5, 0.2], atol=1e-12)
        np.testing.assert_allclose(vel, 0.0, atol=1e-12)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)
    # sampled and pointwise kinematics agree, and velocity is the derivative of the pose
    t = jnp.linspace(0.3, 4.7, 9)
    pose, vel, acc = path.sample(t)
    p_i, v_i, a_i = jax.jit(jax.vmap(path.kinematics))(t)
    dpose = jax.jit(jax.vmap(jax.jacfwd(path.pose)))(t)
    np.testing.assert_allclose(pose, p_i, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(vel, dpose, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(acc, a_i, rtol=1e-12, atol=1e-12)


def test_path_is_a_pytree_with_gradients():
    K, T = 4, 3.0
    scale = coefficient_scale(K, T, (0.5, 0.5, 1.0))
    u = jnp.asarray(np.random.default_rng(1).standard_normal((3, 2, K)))

    def f(u):
        pose, vel, acc = path_of(u, scale, jnp.zeros(3), T).sample(jnp.linspace(0, T, 7))
        return jnp.sum(jnp.sin(pose)) + jnp.sum(vel**2) + jnp.sum(acc)

    check_grads(jax.jit(f), (u,), order=1, modes=("rev",))
    leaves = jax.tree.leaves(path_of(u, scale, jnp.zeros(3), T))
    assert len(leaves) == 4 and isinstance(path_of(u, scale, jnp.zeros(3), T), FourierPath)


@pytest.mark.parametrize("model,mass,expect", [
    ("paper", False, ("2A+C", "4B+C", "Nf")), ("paper", True, ("B", "C", "f")),
    ("rolling", False, ("A", "B", "C", "f")), ("rolling", True, ("B", "C", "f"))])
def test_targets_follow_what_identify_can_report(model, mass, expect):
    t = choose_targets(model, mass)
    assert t.names == expect
    assert len(t.names) + len(t.nuisance) == len(t.free)
    if model == "paper" and not mass:
        assert "f" in t.not_targets and "mass" in t.not_targets["f"]


def test_information_matches_the_fit_kernel():
    """The variational recurrence of ``_information`` against jacfwd through the fit's own window
    simulation (``identification._model.simulate_window``), one window of a plan."""
    from identification._model import Spec, simulate_window
    from identification.design import _information as info
    from identification.design._signals import signals

    p = mj.ModelParams.paper()
    rate, L = 200.0, 24
    K = 3
    model = "rolling"  # the harder model (Coriolis terms, 3 start states)
    u = jnp.asarray(np.random.default_rng(2).standard_normal((3, 2, K)))
    Nf = float(mj.normal_force(p) * p.f)
    refs = jnp.asarray([float(p.A), float(p.B), float(p.C), Nf])
    geo = jnp.asarray([float(p.R), float(p.r), float(p.sx), float(p.sy), float(p.g)])
    spec = Spec(model, ("A", "B", "C", "Nf"), (), "zoh", 4, L)
    consts = (refs, jnp.zeros(0), geo, jnp.asarray(10.0))
    setting = info.Setting(spec, choose_targets(model, False), rate, 1)

    @jax.jit  # one program for both (eagerly, each small operation compiles one of its own)
    def both(u):
        speeds = jnp.asarray([0.4, 0.4, 1.5]) / np.sqrt(K)  # about 0.4 m/s and 1.5 rad/s in all
        path = path_of(u, coefficient_scale(K, 10.0, speeds), jnp.zeros(3), 10.0)
        t = 3.0 + jnp.arange(L) / rate  # a stretch in motion
        sig = signals(path, p, t, model, 10.0)
        tau_w, x0, _ = info.windows(sig.tau, sig.dphi, L, 1, model)

        def sim(z, x0):
            return simulate_window(z, x0, tau_w[0], refs, jnp.zeros(0), geo, 1 / rate,
                                   jnp.asarray(10.0), spec).reshape(-1)

        Jg, Jl = jax.jacfwd(sim, argnums=(0, 1))(jnp.zeros(4), x0[0])
        Phi, Gam, _ = info._step_maps(sig, consts, setting, effort=False)
        J = info._window_sensitivity(Phi, Gam, info._start_map(model, Phi.dtype))
        return J.reshape(4 * L, -1), jnp.concatenate([Jg, Jl], axis=1)

    J, ref = (np.asarray(a) for a in both(u))
    # trapezoidal recurrence vs RK4: second order in the sample period
    err = np.abs(J - ref).max() / np.abs(ref).max()
    assert err < 2e-2, (model, err)


def _independent_usage(plan):
    """Used / allowed of every limit from the plan's arrays, in NumPy (not the design's code)."""
    lim = plan.limits
    pose, v, tau, dphi, acc = plan.pose, plan.v_body, plan.tau, plan.dphi, plan.acc
    L, W = plan.footprint
    out = {"torque": np.abs(tau).max() / ((1 - lim.torque_margin) * lim.torque),
           "wheel_speed": np.abs(dphi).max() / lim.wheel_speed,
           "speed": np.hypot(v[:, 0], v[:, 1]).max() / lim.speed,
           "yaw_rate": np.abs(v[:, 2]).max() / lim.yaw_rate,
           "acceleration": np.hypot(acc[:, 0], acc[:, 1]).max() / lim.acceleration}
    worst = 0.0
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        x = pose[:, 0] + c * sx * L / 2 - s * sy * W / 2
        y = pose[:, 1] + s * sx * L / 2 + c * sy * W / 2
        assert np.all((x >= 0) & (x <= lim.room[0]) & (y >= 0) & (y <= lim.room[1]))
        worst = max(worst, np.max(np.abs(x - lim.room[0] / 2) / (lim.room[0] / 2)),
                    np.max(np.abs(y - lim.room[1] / 2) / (lim.room[1] / 2)))
    out["room"] = worst
    return out


def test_plan_keeps_every_limit_at_every_sample(plan):
    use = _independent_usage(plan)
    for name, frac in use.items():
        assert frac <= 1.0 + LIMIT_TOL, name
        np.testing.assert_allclose(plan.usage[name]["fraction"], frac, rtol=1e-6, atol=1e-9)
    assert max(use.values()) > 0.5  # the plan uses its limits, it is not a crawl
    # rest at both ends, back at the start pose
    np.testing.assert_allclose(plan.v_body[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(plan.pose[-1], plan.pose[0], atol=1e-9)
    # the torques are the nominal's inverse dynamics (3.28) of the wheel rates
    p = mj.ModelParams.paper()
    dphi = mj.inverse_kinematics(p, jnp.asarray(plan.v_body[100]))
    np.testing.assert_allclose(plan.dphi[100], dphi, rtol=1e-10)


def test_plan_predicts_targets_and_says_why(plan):
    assert tuple(plan.predicted) == ("2A+C", "4B+C", "Nf")
    assert "A, B, C apart" in plan.targets.not_targets
    for n, pr in plan.predicted.items():
        assert 0 < pr.rel_std < 1, n
        lo, hi = pr.interval
        assert lo < pr.value < hi
        assert plan.baseline[n].rel_std > 0
    text = plan.summary()
    for word in ("targets: 2A+C, 4B+C, Nf", "baseline", "torque", "room", "not a target"):
        assert word in text
    d = plan.to_dict()
    assert d["targets"] == ["2A+C", "4B+C", "Nf"] and set(d["limits"]) >= {"torque", "room"}


def test_design_is_reproducible_from_the_seed(plan):
    again = idf.design_excitation(mj.ModelParams.paper(), SMALL, model="paper")
    np.testing.assert_array_equal(again.pose, plan.pose)
    other = idf.design_excitation(mj.ModelParams.paper(), SMALL.replace(seed=1), model="paper")
    assert not np.allclose(other.pose, plan.pose)


@pytest.mark.parametrize("limits,options,word", [
    (Limits(torque=0.02), None, "torque limit"),  # (1 - 0.3) x 0.02 < N f = 0.0177 N m
    (Limits(room=(0.2, 0.2)), None, "room"),
    (Limits(start=(2.9, 1.0, 0.0)), None, "start"),  # the footprint sticks out of the wall
    (Limits(start=(5.0, 1.0, 0.0)), None, "outside the room"),
    (Limits(speed=float("nan")), None, "speed"),
    (Limits(speed=-1.0), None, "speed"),
    (None, DesignOptions(duration=1.0), "duration"),
    (None, DesignOptions(criterion="e-optimal"), "criterion"),
])
def test_bad_limits_give_one_line_naming_them(limits, options, word):
    with pytest.raises(mj.OptionError) as e:
        idf.design_excitation(mj.ModelParams.paper(), options, limits, model="paper")
    msg = str(e.value)
    assert word in msg and "\n" not in msg


def test_noise_free_model_is_refused():
    with pytest.raises(mj.OptionError, match="velocity_std"):
        idf.design_excitation(mj.ModelParams.paper(), SMALL, noise=Sensor())


def test_criteria():
    from identification.design._criteria import criterion

    cov = jnp.diag(jnp.asarray([1e-4, 4e-4, 9e-6]))
    np.testing.assert_allclose(criterion(cov, "d-optimal"), np.log(1e-4 * 4e-4 * 9e-6), rtol=1e-12)
    worst = float(np.exp(criterion(cov, "worst-std")))
    assert 0.02 <= worst <= 0.02 * 3 ** (1 / 16) + 1e-12  # a smooth max of the stds, near 0.02


def test_every_criterion_is_its_own_table_entry():
    """The criteria are a table, one entry each: ``criterion(cov, name)`` is that entry's own
    function (no two entries give the same value on one covariance), 'd-optimal' is the log-det,
    'worst-std' the largest relative std to within its smoothing, and a name not in the table
    is refused with the choices named, by ``criterion`` and by ``DesignOptions.checked``."""
    from identification.design import CRITERIA
    from identification.design._criteria import SMOOTH_MAX_ORDER, TABLE, criterion

    sd = np.array([0.01, 0.02, 0.003])
    corr = np.array([[1.0, 0.3, -0.2], [0.3, 1.0, 0.1], [-0.2, 0.1, 1.0]])
    cov = jnp.asarray(sd[:, None] * corr * sd[None, :])
    assert CRITERIA == tuple(TABLE)
    values = {}
    for name, entry in TABLE.items():
        assert entry.name == name and entry.description
        values[name] = float(criterion(cov, name))
        assert values[name] == float(entry.value(cov))
        assert DesignOptions(criterion=name).checked().criterion == name
    assert len({e.value for e in TABLE.values()}) == len(TABLE)
    assert len(set(values.values())) == len(TABLE), values
    np.testing.assert_allclose(values["d-optimal"], np.log(np.linalg.det(np.asarray(cov))), rtol=1e-12)
    worst = np.log(sd.max())
    assert worst <= values["worst-std"] <= worst + np.log(len(sd)) / SMOOTH_MAX_ORDER
    np.testing.assert_allclose(values["worst-std"], worst, atol=1e-5)  # one std dominates
    choices = ", ".join(repr(c) for c in CRITERIA)
    with pytest.raises(mj.OptionError) as e:
        criterion(cov, "a-optimal")
    assert choices in str(e.value)
    with pytest.raises(mj.OptionError) as e:
        DesignOptions(criterion="a-optimal").checked()
    assert choices in str(e.value) and "criterion" in str(e.value)


def test_each_lazy_name_of_the_design_is_its_module_object():
    """``identification.design``'s names load lazily: each is the object its module defines, and
    the ``TYPE_CHECKING`` imports (what type checkers read) name the same modules."""
    import ast
    import importlib
    import pathlib

    import identification.design as design

    for name, module in design._LAZY.items():
        assert getattr(design, name) is getattr(importlib.import_module(f"identification.design.{module}"), name)
    assert sorted(design.__all__) == sorted(design._LAZY) and set(design.__all__) <= set(dir(design))
    tree = ast.parse(pathlib.Path(design.__file__).read_text())
    static = {a.asname: node.module for block in tree.body if isinstance(block, ast.If)
              for node in block.body for a in node.names}
    assert static == design._LAZY


def test_worst_std_criterion():
    """``criterion='worst-std'``: the plan's criterion is a smooth maximum (16-norm) of its
    targets' relative stds, and every limit holds at every sample."""
    plan = idf.design_excitation(mj.ModelParams.paper(), SMALL.replace(criterion="worst-std",
                                                                       baseline=0), model="paper")
    sd = np.array([p.rel_std for p in plan.predicted.values()])
    # the criterion counts DesignOptions.disturbance as effort noise beside the sensor's, which the
    # prediction does not: more noise, so at least the prediction's smooth maximum
    assert np.exp(plan.criterion_value) >= np.sum(sd**16) ** (1 / 16) * (1 - 1e-9)
    assert plan.criterion_value == min(plan.start_criteria)
    assert plan.to_dict()["criterion"] == "worst-std" and plan.baseline is None
    for name, frac in _independent_usage(plan).items():
        assert frac <= 1.0 + LIMIT_TOL, name


def test_the_deprecated_sensor_noise_is_the_one_sensor_model():
    """``identification.SensorNoise`` warns, is a ``Sensor`` under its old names, and its
    realistic preset is ``Sensor.realistic()``: one preset for simulating and designing."""
    with pytest.warns(DeprecationWarning, match="mecanum_jax.logs.Sensor"):
        old = idf.SensorNoise.realistic()
    assert isinstance(old, Sensor) and old.log_rate == 200.0
    assert {f.name: getattr(old, f.name) for f in dataclasses.fields(Sensor)} == dataclasses.asdict(
        Sensor.realistic())
    assert (old.rate_std, old.effort_rel_std, old.jitter_std) == (old.velocity_std, old.effort_rel,
                                                                  old.stamp_jitter)
    with pytest.warns(DeprecationWarning):
        with pytest.raises(mj.OptionError, match="log_rate"):
            idf.SensorNoise(rate_std=0.1, log_rate=0.0).checked()
        with pytest.raises(mj.OptionError, match="rate_std"):
            idf.SensorNoise(rate_std=-0.1).checked()
    with pytest.raises(mj.OptionError, match="log_rate"):
        idf.design_excitation(mj.ModelParams.paper(), SMALL, log_rate=0.0)
