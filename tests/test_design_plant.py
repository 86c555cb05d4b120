"""Experiment design against the MuJoCo plant: baselines a user would drive instead, the
model-error term of the prediction, closed-loop tracking of a plan in MuJoCo, and the plan's
log through ``identification.fit`` (the slow acceptance run and its fast twin).

The fast tests use the small printed-model plan of ``test_design`` (``_design_util.small_plan``,
designed once per process); the tracking tests a hand-made plan (a smooth body motion with the
nominal's inverse dynamics), so they need no design.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import types

import jax
import numpy as np
import pytest
from _design_util import small_plan

import identification as idf
import mecanum_jax as mj
from identification.design import ModelError
from mecanum_jax import DataError, OptionError

export = pytest.importorskip("identification.export")


def _mujoco():
    return pytest.importorskip("mujoco", reason="mujoco is not installed (the 'sim' extra)")


# --- baselines ------------------------------------------------------------------------------


def test_baselines_in_plan_json_text_and_figure(tmp_path):
    plan = small_plan()
    assert set(plan.baselines) == {"random", "multisine", "paper"}
    best = min(plan.baselines, key=lambda k: plan.baselines[k].worst_rel_std())
    assert plan.baseline == plan.baselines[best].predicted  # the ratio is to the best of them
    d = json.loads(plan.to_json())
    assert set(d["baselines"]) == {"random", "multisine", "paper"} and d["baseline_best"] == best
    assert d["ratio_to_best_baseline"] == pytest.approx(plan.worst_rel_std(best) / plan.worst_rel_std())
    for k, b in d["baselines"].items():
        assert set(b["predicted"]) == set(plan.predicted), k
        assert b["inside_room"] == (b["room_excursion_m"] <= 0)
    # the random plans: a rich family (at least 12 harmonics per 20 s), at a limit
    K = int(plan.baselines["random"].what.split(" harmonics")[0].split()[-1])
    assert K >= max(plan.path.a.shape[-1], math.ceil(12 * plan.duration / 20))
    assert max(v for n, v in plan.baselines["random"].usage.items()) == pytest.approx(1.0, abs=0.05)
    # the multisine: its torque peak is the motor's limit, in open loop
    tq = plan.baselines["multisine"].usage["torque"] * plan.usage["torque"]["allowed"]
    assert tq == pytest.approx(plan.limits.torque, rel=1e-9)
    text = plan.summary()
    for k in ("random", "multisine", "paper"):
        assert f"  {k} " in text
    assert "best baseline" in text and ("LEAVES THE ROOM" in text or "inside the room" in text)
    assert json.loads(plan.metadata()["baselines"]).keys() == d["baselines"].keys()
    plan.plot(tmp_path / "plan.png")
    assert (tmp_path / "plan.png").stat().st_size > 10_000


def test_room_excursion():
    from identification.design._baseline import room_excursion

    pose = np.array([[1.0, 1.0, 0.0], [2.9, 1.0, 0.0]])
    assert room_excursion(pose[:1], (3.0, 2.0), (0.2, 0.2)) == 0.0
    assert room_excursion(pose, (3.0, 2.0), (0.2, 0.2)) == pytest.approx(0.0, abs=1e-12)  # at the wall
    pose[1, 0] = 3.5
    assert room_excursion(pose, (3.0, 2.0), (0.2, 0.2)) == pytest.approx(0.6)


# --- the model-error term -----------------------------------------------------------------


def _var(plan, me):
    pred = dataclasses.replace(plan, model_error=me).predict_for(plan.nominal)
    return {n: p.rel_std**2 for n, p in pred.items()}


def test_model_error_term_widens_the_prediction_as_documented():
    plan = small_plan()
    assert plan.model_error == ModelError()  # the documented default
    v0 = _var(plan, ModelError.none())
    v1 = _var(plan, ModelError(rel=0.01, corr_time=0.05))
    v2 = _var(plan, ModelError(rel=0.02, corr_time=0.05))
    v3 = _var(plan, ModelError(rel=0.01, corr_time=0.2))
    for n in v0:
        assert v1[n] > v0[n] * 1.05, n
        # the term's variance is sigma_m^2 = (rel x RMS wheel rate)^2 times a fixed sandwich
        assert v2[n] - v0[n] == pytest.approx(4.0 * (v1[n] - v0[n]), rel=1e-6), n
        assert v3[n] > v1[n], n  # correlated over longer: fewer independent errors per window
    d = plan.to_dict()
    assert d["model_error"] == ModelError().as_dict()
    assert ModelError().describe() in d["prediction_assumes"]
    assert "1% of the RMS wheel rate" in d["prediction_assumes"]
    assert "model error" in plan.summary()


def test_model_error_from_fit():
    rms, noise, eff, ac, r2 = 0.1, 0.02, 0.03, 0.9, 0.9999
    expected = math.hypot(noise, eff)
    f = {"rms_rate_error": rms, "residual_vs_expected": rms / expected, "residual_autocorrelation": ac,
         "r2": r2, "samples": 4000, "windows": 20, "window_s": 1.0, "effort_noise_response": eff}
    me = ModelError.from_fit({"fit": f})
    m2 = rms**2 - expected**2
    assert me.rel == pytest.approx(math.sqrt(m2) / (rms / math.sqrt(1 - r2)))
    rho = (ac * rms**2 - eff**2) / m2
    assert me.rho(200.0) == pytest.approx(rho)
    at_noise = ModelError.from_fit({"fit": f | {"residual_vs_expected": 1.0}})
    assert at_noise.rel == 0.0 and "no model error" in at_noise.source
    with pytest.raises(OptionError, match="model_error.rel"):
        ModelError(rel=-1.0).checked()


def test_model_error_from_fit_file(tmp_path):
    bad = tmp_path / "garbage.json"
    bad.write_text("not json")
    with pytest.raises(DataError, match="garbage.json: not a fit JSON"):
        ModelError.from_fit(bad)
    other = tmp_path / "other.json"
    other.write_text('{"kind": "fit"}')
    with pytest.raises(DataError, match="no fit block"):
        ModelError.from_fit(other)
    assert "holds no residuals" in ModelError.from_fit(other, fallback=ModelError()).source


# --- closed-loop tracking in MuJoCo ---------------------------------------------------------


def _hand_plan(nominal: mj.ModelParams, duration=2.0, rate=200.0, torque=0.5):
    """A plan-like object: a smooth body motion at rest at both ends, the nominal's inverse
    kinematics and dynamics (what an ExcitationPlan carries for tracking)."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    s = np.sin(np.pi * t / duration) ** 2
    v = np.stack([0.3 * s * np.sin(2 * np.pi * t / duration), 0.2 * s, 0.8 * s * np.cos(2 * np.pi * t / duration)], 1)
    a = np.gradient(v, 1 / rate, axis=0)
    ik = jax.vmap(lambda x: mj.inverse_kinematics(nominal, x))
    dphi, ddphi = np.asarray(ik(v)), np.asarray(ik(a))
    tau = np.asarray(jax.vmap(lambda d, dd: mj.inverse_dynamics(nominal, d, dd, "rolling", 10.0))(dphi, ddphi))
    return types.SimpleNamespace(t=t, dphi=dphi, tau=tau, duration=duration, log_rate=rate,
                                 limits=types.SimpleNamespace(torque=torque))


def test_mujoco_tracks_a_plan_in_closed_loop():
    _mujoco()
    nominal = mj.ModelParams.paper()
    plan = _hand_plan(nominal)
    true = nominal.replace(B=nominal.B * 1.25, C=nominal.C * 0.75, f=nominal.f * 1.3)
    tr = export.simulate_mujoco(true, plan=plan)
    ref = np.sqrt(np.mean(plan.dphi**2))
    err = np.sqrt(np.mean((tr.dphi - plan.dphi) ** 2))
    assert err < 0.05 * ref, (err, ref)  # the wheel PD follows the plan's wheel motion
    phi_ref = np.concatenate([np.zeros((1, 4)), np.cumsum(0.5 * (plan.dphi[1:] + plan.dphi[:-1]) / 200.0, 0)])
    assert np.max(np.abs(tr.phi - phi_ref)) < 0.05  # [rad]
    assert np.abs(tr.tau).max() <= 0.5
    # open loop, the wrong nominal's torques alone drift off the plan
    ol = export.simulate_mujoco(true, plan.tau, duration=plan.duration)
    assert np.sqrt(np.mean((ol.dphi - plan.dphi) ** 2)) > 3 * err
    # no feed-forward: the PD alone follows worse
    fb = export.simulate_mujoco(true, plan=plan, controller=export.WheelPD(feedforward=False))
    assert np.sqrt(np.mean((fb.dphi - plan.dphi) ** 2)) > err


def test_mujoco_tracking_saturates_at_the_limit(tmp_path):
    _mujoco()
    from mecanum_jax.logs import read_log

    nominal = mj.ModelParams.paper()
    plan = _hand_plan(nominal, torque=0.03)
    path, tr = export.mujoco_log(tmp_path / "sat.mcap", nominal, plan=plan)
    assert np.abs(tr.tau).max() == pytest.approx(0.03, abs=1e-12)
    assert np.mean(np.abs(tr.tau) >= 0.03 - 1e-12) > 0.05  # it is held at the limit, not beyond
    log = read_log(path)
    assert np.allclose(log.tau[:-1], tr.tau[: len(log.tau) - 1], atol=1e-9)  # the applied torques logged
    assert "closed loop" in log.metadata["simulation"]["excitation"]
    lim = export.simulate_mujoco(nominal, plan=plan, controller=export.WheelPD(torque_limit=0.01))
    assert np.abs(lim.tau).max() == pytest.approx(0.01, abs=1e-12)


def test_tracking_refusals():
    nominal = mj.ModelParams.paper()
    plan = _hand_plan(nominal, duration=0.2)
    with pytest.raises(OptionError, match="not both or neither"):
        export.simulate_mujoco(nominal, plan.tau, plan=plan)
    with pytest.raises(OptionError, match="not both or neither"):
        export.simulate_mujoco(nominal)
    with pytest.raises(OptionError, match="tracks a plan"):
        export.simulate_mujoco(nominal, plan.tau, duration=0.2, controller=export.WheelPD())
    with pytest.raises(OptionError, match="controller.kd"):
        export.simulate_mujoco(nominal, plan=plan, controller=export.WheelPD(kd=-1.0))
    with pytest.raises(OptionError, match="controller.torque_limit"):
        export.WheelPD(torque_limit=0.0).checked()


# --- the acceptance: a plan driven in MuJoCo, its log identified -------------------------------


def _drive_and_fit(plan, robot, tmp_path, seed, model="rolling", mass=None):
    from mecanum_jax.logs import Sensor, read_log

    path, tr = export.mujoco_log(tmp_path / f"run{seed}.mcap", robot, plan=plan, sensor=Sensor.realistic(),
                                 seed=seed)
    return idf.fit(read_log(path), model=model, mass=mass), tr


def _inside_room(plan, tr) -> bool:
    x0, y0, yaw0 = plan.limits.start_pose()
    c0, s0 = np.cos(yaw0), np.sin(yaw0)
    x = x0 + c0 * tr.x_S - s0 * tr.y_S
    y = y0 + s0 * tr.x_S + c0 * tr.y_S
    b = yaw0 + tr.beta
    L, W = plan.footprint
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        cx = x + np.cos(b) * sx * L / 2 - np.sin(b) * sy * W / 2
        cy = y + np.sin(b) * sx * L / 2 + np.cos(b) * sy * W / 2
        if not np.all((cx >= 0) & (cx <= plan.limits.room[0]) & (cy >= 0) & (cy <= plan.limits.room[1])):
            return False
    return True


def test_plan_on_the_mujoco_plant_fast_twin(tmp_path):
    """The small 4 s plan, tracked in MuJoCo by a robot 10-30% off, its realistic log
    identified: the targets identified, the base in the room, the torque within its limit, the
    fit's std of the order the prediction (with its model-error term) says."""
    _mujoco()
    plan = small_plan()
    p = plan.nominal
    robot = p.replace(B=p.B * 0.8, C=p.C * 1.25, f=p.f * 1.2)
    res, tr = _drive_and_fit(plan, robot, tmp_path, seed=1)
    assert np.abs(tr.tau).max() <= plan.limits.torque + 1e-12
    assert _inside_room(plan, tr)
    pred = plan.predict_for(robot)
    noise_only = dataclasses.replace(plan, model_error=ModelError.none()).predict_for(robot)
    for n in plan.predicted:
        e = res.combinations[n]
        assert e.identified, (n, res.verdict)
        # the model-error term brings the prediction closer to what the fit on the plant reports
        assert abs(math.log(e.rel_std / pred[n].rel_std)) < abs(math.log(e.rel_std / noise_only[n].rel_std)), n
        # a 4 s log has too few windows for the fit's cluster-robust covariance: its noise-model
        # covariance is widened by the residuals' excess, which the prediction does not copy
        # (here up to 5x; on the 20 s plan of the slow runs B and C are 0.8-1.8x)
        assert 1 / 6 < e.rel_std / pred[n].rel_std < 6, (n, e.rel_std, pred[n].rel_std)
    # the fit's residuals carry a model error; `excite --from-fit` passes it to the design
    fit_json = tmp_path / "fit.json"
    fit_json.write_text(res.to_json())
    me = ModelError.from_fit(fit_json)
    assert 0.002 < me.rel < 0.2 and 0 < me.corr_time < 5.0 and "fit.json" in me.source
    _excite_from_fit(fit_json, me)


def _excite_from_fit(fit_json, me):
    """``excite --from-fit`` gives the design the fit's model error (the design itself
    replaced by the small plan: the wiring is what is tested)."""
    from mecanum_jax.cli import main

    seen = {}

    def design(*args, **kw):
        seen.update(kw)
        return small_plan()

    mp = pytest.MonkeyPatch()
    mp.setattr(idf, "design_excitation", design)
    try:
        assert main(["excite", "--from-fit", str(fit_json), "--duration", "4"]) == 0
    finally:
        mp.undo()
    assert seen["model_error"] == me


@functools.cache
def _acceptance_setup():
    """The acceptance's plan: a 20 s plan for a nominal 20-50% off (mass known, 3 m x 3 m
    room, torque limit = the peak of a 20 s open-loop torque multisine on the plant, the
    multisine's motion envelope as the other limits), and the multisine's fit."""
    import tempfile

    from mecanum_jax.logs import Sensor, read_log

    truth = mj.ModelParams.paper()
    rb = export.robot_from(nominal=truth)
    mass = float(rb.mass.value)
    tmp = tempfile.mkdtemp(prefix="design_plant_")
    path, ms = export.mujoco_log(f"{tmp}/ms.mcap", rb, duration=20.0, seed=0, sensor=Sensor.realistic())
    res_ms = idf.fit(read_log(path), model="rolling", mass=mass)
    v = np.asarray(ms.v_body)
    acc = np.gradient(np.asarray(ms.v_world)[:, :2], 1 / 200.0, axis=0)
    acc = np.stack([np.convolve(acc[:, i], np.ones(5) / 5, mode="same") for i in range(2)], 1)
    lim = idf.Limits(torque=float(np.abs(ms.tau).max()), wheel_speed=float(np.abs(ms.dphi).max()),
                     speed=float(np.hypot(v[:, 0], v[:, 1]).max()), yaw_rate=float(np.abs(v[:, 2]).max()),
                     acceleration=float(np.hypot(acc[:, 0], acc[:, 1]).max()), room=(3.0, 3.0))
    nominal = truth.replace(B=truth.B * 1.35, C=truth.C * 0.7, f=truth.f * 1.45)
    plan = idf.design_excitation(nominal, idf.DesignOptions(duration=20.0), lim, model="rolling", mass=mass)
    return plan, rb, mass, res_ms


@pytest.mark.slow
def test_plan_on_the_mujoco_plant_acceptance(tmp_path):
    """The acceptance's plan tracked in MuJoCo and identified: the base inside the room, every
    limit held, B, C, f identified with the worst std at most half the multisine's (same noise)."""
    _mujoco()
    plan, rb, mass, res_ms = _acceptance_setup()
    lim = plan.limits
    res, tr = _drive_and_fit(plan, rb, tmp_path, seed=1, mass=mass)
    assert _inside_room(plan, tr)
    assert np.abs(tr.tau).max() <= lim.torque + 1e-12
    assert np.abs(tr.dphi).max() <= 1.05 * lim.wheel_speed
    v = np.asarray(tr.v_body)
    assert np.hypot(v[:, 0], v[:, 1]).max() <= 1.05 * lim.speed and np.abs(v[:, 2]).max() <= 1.05 * lim.yaw_rate
    worst = max(res.params[n].rel_std for n in "BCf")
    worst_ms = max(res_ms.params[n].rel_std for n in "BCf")
    assert all(res.params[n].identified for n in "BCf"), res.verdict
    assert worst <= 0.5 * worst_ms, (worst, worst_ms)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="on the MuJoCo plant the fits' std of f is about 3x the predicted one and "
                   "the closed-loop fits are biased beyond their intervals (B -2%, C +5%, f +5%): "
                   "benchmarks/RESULTS.md, 'Experiment design on the MuJoCo plant'")
def test_prediction_holds_on_the_mujoco_plant(tmp_path):
    """Robots 10-30% off the nominal drive the acceptance's plan: the fit's std within
    0.67-1.5x of each robot's predicted std, the truth inside the fit's 95% interval in 85% of
    the runs (5 robots here; 20 in benchmarks/design_plant.py)."""
    _mujoco()
    plan, _, mass, _ = _acceptance_setup()
    rng = np.random.default_rng(20_000)
    ratios, inside = [], 0
    for i in range(5):
        off = {k: 1 + rng.uniform(0.1, 0.3) * rng.choice([-1, 1]) for k in "BCf"}
        p = plan.nominal.replace(**{k: float(getattr(plan.nominal, k)) * v for k, v in off.items()})
        res, _ = _drive_and_fit(plan, export.robot_from(nominal=p), tmp_path, seed=100 + i, mass=mass)
        pred = plan.predict_for(p)
        for n in "BCf":
            e = res.params[n]
            ratios.append(e.rel_std / pred[n].rel_std)
            inside += e.ci95[0] <= float(getattr(p, n)) <= e.ci95[1]
    assert all(0.67 <= r <= 1.5 for r in ratios), ratios
    assert inside >= 0.85 * len(ratios), inside
