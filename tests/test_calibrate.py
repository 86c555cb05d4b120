"""Kinematic calibration (``identification.calibrate``) on synthetic logs with known truth.

The logs are set up like the real robot's (``identification.calibration_log``): 60 s of
translating and turning, motor ticks N = 42, T = 5 at 49 Hz, capture poses at 169 Hz with
0.5 mm / 0.1 deg noise and 30% held samples, a 3 deg heading offset, a 1 cm lever arm, a
35 ms capture delay and a 20 ms velocity-field lag.
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _calib_shared import check_bag1_alone, flat_calibration
from jax.test_util import check_grads

from identification import CalibrationResult, calibrate, calibration_log
from identification.calibration._model import Window, window_residual
from mecanum_jax import DataError, OptionError

# acceptance tolerances (issue: k and s within 0.2%, heading offset 0.2 deg, lever arm 2 mm,
# time offsets 2 ms)
REL_TOL = 2e-3
HEADING_TOL = math.radians(0.2)
LEVER_TOL = 2e-3
TIME_TOL = 2e-3


@pytest.fixture(scope="module")
def turning():
    log = calibration_log(3)
    return log, calibrate(log, counts_per_rev=42, gear_ratio=5)


def check_accuracy(result: CalibrationResult, truth: dict) -> None:
    p = result.params
    for n in ("k", "s"):
        assert abs(p[n].value / truth[n] - 1) < REL_TOL, n
    assert abs(p["heading_offset"].value - truth["heading_offset"]) < HEADING_TOL
    for n in ("lever_x", "lever_y"):
        assert abs(p[n].value - truth[n]) < LEVER_TOL, n
    for n in ("time_offset", "velocity_lag"):
        assert abs(p[n].value - truth[n]) < TIME_TOL, n


def test_recovers_truth_one_seed(turning):
    log, r = turning
    check_accuracy(r, log.truth)
    for n in ("k", "s", "lateral", "heading_offset", "lever_x", "lever_y", "time_offset"):
        e = r.params[n]
        assert e.identified, n
        assert e.ci95[0] <= log.truth[n] <= e.ci95[1], (n, e.ci95, log.truth[n])
    # ticks and a motor-speed field in the nominal N and T: the velocity field agrees (N = 42)
    assert abs(r.params["velocity_scale"].value - 1) < 5e-3
    assert any("N = 42" in n or "N = 41.9" in n for n in r.notes), r.notes


@pytest.mark.slow
def test_no_rotation_gives_s_not_identified_on_60_s():
    """Fast twin: test_no_rotation_gives_s_not_identified (the same checks, a 30 s log)."""
    check_no_rotation(calibrate(calibration_log(1, rotation=False)))


def test_no_rotation_gives_s_not_identified():
    # the flat 30 s log of test_logs_pool_into_one_calibration (one calibration for both, and
    # test_calibrate_faults.py's verdict test); the 60 s log: the slow twin above
    check_no_rotation(flat_calibration()[1])


def test_a_log_that_never_turns_does_not_claim_s_against_a_turning_one(turning):
    """test_calibrate_real.py::test_bag1_alone_does_not_claim_s's checks (slow there) on the
    synthetic logs: the flat log's s unidentified or its interval holding the turning log's,
    and the two logs' k intervals overlapping (the same true k)."""
    r2 = turning[1]
    check_bag1_alone(flat_calibration()[1], r2.params["s"].value, r2.params["k"].ci95)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_coarse_time_offset_of_a_short_log_that_never_turns(seed):
    """The wheel/capture time-offset search of a 20 s log that never turns: the turn rate is noise
    there and is left out, so it cannot outvote the speed's peak (seed 1 was refused: the search
    locked onto +10.45 s with half the log overlapping; seed 3 started 0.27 s off). NumPy only:
    the data preparation."""
    from identification.calibration import _data
    from identification.calibration._synthetic import NOMINAL, TRUTH

    log = calibration_log(seed, rotation=False, duration=20)
    pr = _data.prepare(log, (NOMINAL["k"], NOMINAL["s"]), 0.1)
    assert pr.lag_problem == ""
    # coarse: the fine fit takes it from there (seed 3 was at -0.23 s, which it still reached)
    assert pr.lag0 == pytest.approx(TRUTH["time_offset"], abs=0.1)


def check_no_rotation(r: CalibrationResult) -> None:
    for n in ("s", "lever_x", "lever_y"):
        assert not r.params[n].identified, n
        assert r.params[n].ci95 is None
    assert r.params["k"].identified
    assert any(v.startswith("not identified: s:") and "heading spans only" in v for v in r.verdict)
    assert "s" not in r.covariance_names


def test_logs_pool_into_one_calibration():
    # seeds whose windows hold as many capture samples as the 60 s logs' (the same buckets): the
    # pooled fit runs test_recovers_truth_one_seed's compiled programs, the flat log alone those
    # of the other 30 s logs (test_calibrate_faults.py)
    flat, alone = flat_calibration()  # calibration_log(9, rotation=False, duration=30) alone
    turning = calibration_log(10, duration=30)
    pooled = calibrate([flat, turning])
    assert not alone.params["s"].identified and pooled.params["s"].identified
    check_accuracy(pooled, turning.truth)
    assert pooled.logs == [flat.source, turning.source]
    assert pooled.params["k"].std < alone.params["k"].std


@pytest.mark.slow  # fast twin: test_messy_capture_and_ticks_are_repaired_and_said
def test_capture_outliers_do_not_pull_the_fit():
    log = calibration_log(4, outliers=40)
    check_accuracy(calibrate(log), log.truth)


@pytest.mark.slow
def test_per_wheel_radii_supported_by_the_common_fit_with_unequal_radii():
    """Fast twin: test_per_wheel_radii_when_the_data_support_them (the verdict of the common fit
    on the same motion with equal radii)."""
    common = calibrate(calibration_log(3, truth={"wheel": WHEEL}))
    assert any(v.startswith("per-wheel radii: supported") for v in common.verdict), common.verdict


WHEEL = np.array([1.004, 0.997, 1.0, 0.999])
WHEEL = WHEEL / np.exp(np.mean(np.log(WHEEL)))  # k is the radii's geometric mean


def test_per_wheel_radii_when_the_data_support_them(turning):
    # the common fit's verdict on the same motion (seed 3) with equal radii: the turning
    # fixture's; on the log with these radii: the slow twin above
    assert any(v.startswith("per-wheel radii: supported") for v in turning[1].verdict)
    wheel = WHEEL
    log = calibration_log(3, truth={"wheel": wheel})
    r = calibrate(log, per_wheel=True)
    for i in range(4):
        e = r.params[f"k{i + 1}"]
        assert e.identified and abs(e.value / (log.truth["k"] * wheel[i]) - 1) < 5e-4
        assert e.ci95[0] <= e.truth <= e.ci95[1]



@pytest.mark.slow
def test_forward_only_motion_on_60_s():
    """Fast twin: test_forward_only_motion_supports_neither_lateral_scale_nor_per_wheel_radii
    (the same checks, a 30 s log)."""
    check_forward_only(calibrate(calibration_log(1, sideways=0.0)))


def test_forward_only_motion_supports_neither_lateral_scale_nor_per_wheel_radii():
    # (a wheel-radius pattern e4 = [1, 1, -1, -1] shows only as rotation during sideways motion)
    check_forward_only(calibrate(calibration_log(1, sideways=0.0, duration=30)))


def check_forward_only(r: CalibrationResult) -> None:
    assert not r.params["lateral"].identified
    assert any(v.startswith("not identified: lateral: little sideways motion") for v in r.verdict)
    assert any(v.startswith("per-wheel radii: not supported") for v in r.verdict), r.verdict
    assert r.params["k"].identified and r.params["s"].identified


def test_json_layout_feeds_geometry_options(turning, tmp_path):
    from mecanum_jax.cli._options import geometry
    from mecanum_jax.internal import read_result_file

    _, r = turning
    path = tmp_path / "calib.json"
    r.write_json(path)
    d = json.loads(path.read_text())
    assert d["kind"] == "calibration"
    assert set(d["params"]["k"]) >= {"value", "std", "ci95", "identified"}
    g = geometry(str(path))
    assert g["R"] + g["r"] == pytest.approx(r.params["k"].value)
    assert g["sx"] + g["sy"] == pytest.approx(r.params["s"].value)
    rf = read_result_file(path)
    assert rf.kind == "calibration" and rf.covariance.shape == (len(rf.covariance_names),) * 2


def test_validation_calibrated_beats_nominal(turning, tmp_path):
    _, r = turning
    v = r.validate(calibration_log(11))[0]
    assert v["calibrated"]["windows"] >= 40
    assert v["calibrated"]["mean_m"] < 0.1 * v["nominal"]["mean_m"]
    assert v["calibrated"]["p95_pct"] < v["nominal"]["p95_pct"]
    assert "validation on" in r.summary()
    r.plot(tmp_path / "calib.png")
    assert (tmp_path / "calib.png").stat().st_size > 10_000


def test_residual_gradients_in_scaled_coordinates():
    rng = np.random.default_rng(0)
    L, G = 20, 30
    t = jnp.linspace(0.0, 0.4, L + 1)
    gt = jnp.stack([jnp.linspace(-0.05, 0.45, G), jnp.asarray(rng.normal(0, 0.01, G)),
                    jnp.asarray(rng.normal(0, 0.01, G)), jnp.asarray(rng.normal(0, 0.01, G))])
    w = Window(jnp.asarray(rng.normal(0.1, 0.05, (L, 4))), t, jnp.ones((G, 3)), gt)
    f = jax.jit(lambda z, x0: window_residual(z, x0, w, jnp.asarray([0.07, 0.369]),
                                              jnp.asarray([1e-3, 3e-3])))
    check_grads(f, (jnp.asarray(rng.normal(0, 0.1, 10)), jnp.asarray([0.01, -0.02, 0.1])), order=1,
                modes=("fwd", "rev"), eps=jnp.finfo(jnp.float64).resolution ** (1 / 3))


# -- bad input: each a one-line error or a stated verdict -------------------------------------
def test_no_ground_truth_is_one_line():
    log = calibration_log(0, duration=10)
    log.pose = None
    with pytest.raises(DataError, match="no ground-truth poses") as e:
        calibrate(log)
    assert "\n" not in str(e.value)


@pytest.mark.slow  # fast twin: test_messy_capture_and_ticks_are_repaired_and_said
def test_nan_poses_and_gaps_are_dropped_and_said():
    log = calibration_log(9)  # a seed whose windows keep the 60 s logs' buckets after the drops
    p = log.pose
    keep = ~((p.t > 20) & (p.t < 21.5))  # a 1.5 s gap in the capture
    x = np.where(np.arange(len(p.t)) % 50 == 0, np.nan, p.x)  # and some NaN poses
    log.pose = type(p)(t=p.t[keep], x=x[keep], y=p.y[keep], yaw=p.yaw[keep], topic=p.topic,
                       msgtype=p.msgtype, frame=p.frame)
    r = calibrate(log)
    check_accuracy(r, log.truth)
    assert any("not finite: dropped" in n for n in r.notes)
    assert any("gap(s) longer than" in n for n in r.notes)


@pytest.mark.slow  # fast twin: test_messy_capture_and_ticks_are_repaired_and_said
def test_ticks_that_roll_over_are_repaired_and_said():
    log = calibration_log(6)
    jump = 65536 * 2 * np.pi / (42 * 5)
    log.phi[1500:, 2] -= jump  # a 16-bit counter rolled over on the rear-left wheel
    r = calibrate(log)
    check_accuracy(r, log.truth)
    assert any("rolled over" in n and "RL" in n for n in r.notes)


def test_messy_capture_and_ticks_are_repaired_and_said():
    """One log with the faults of the three slow tests above (capture outliers, NaN poses and a
    capture gap, a rolled-over tick counter): one calibration instead of three, each fault
    repaired (or down-weighted) and said, and the accuracy kept."""
    log = calibration_log(9, outliers=40)  # seed 9: windows in the 60 s logs' buckets after the drops
    p = log.pose
    keep = ~((p.t > 20) & (p.t < 21.5))
    x = np.where(np.arange(len(p.t)) % 50 == 0, np.nan, p.x)
    log.pose = type(p)(t=p.t[keep], x=x[keep], y=p.y[keep], yaw=p.yaw[keep], topic=p.topic,
                       msgtype=p.msgtype, frame=p.frame)
    log.phi[1500:, 2] -= 65536 * 2 * np.pi / (42 * 5)
    r = calibrate(log)
    check_accuracy(r, log.truth)
    assert any("not finite: dropped" in n for n in r.notes)
    assert any("gap(s) longer than" in n for n in r.notes)
    assert any("rolled over" in n and "RL" in n for n in r.notes)


def test_a_wheel_that_never_moves_is_refused():
    log = calibration_log(0, duration=20)
    log.phi[:, 1] = log.phi[0, 1]
    with pytest.raises(DataError, match="wheel FR never moves"):
        calibrate(log)


def test_a_robot_that_never_moves_is_refused():
    log = calibration_log(0, duration=20, speed=0.0, rotation=False)
    with pytest.raises(DataError, match="never moves"):
        calibrate(log)


def test_a_reversed_wheel_is_named():
    log = calibration_log(2, duration=30)
    log.phi[:, 3] *= -1
    with pytest.raises(DataError, match="wheel RR looks reversed"):
        calibrate(log)


def test_swapped_wheels_are_named():
    log = calibration_log(2, duration=30)
    log.phi = log.phi[:, [1, 0, 2, 3]]
    with pytest.raises(DataError, match="looks to be F"):
        calibrate(log)


def test_options_are_checked():
    log = calibration_log(0, duration=10)
    with pytest.raises(OptionError, match="window"):
        calibrate(log, window=-1.0)
    log.geometry = None
    with pytest.raises(OptionError, match="nominal"):
        calibrate(log)


