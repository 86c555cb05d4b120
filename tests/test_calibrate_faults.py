"""``calibrate`` on messy captures: faulty copies of a shipped simulated log.

The clean copy is ``data/turn_rolling.mcap`` (translating and turning, 20 s at 200 Hz) with
capture noise added to its ground truth (0.5 mm, 0.1 deg: a simulator's is exact). Each test
adds one realistic fault (``_calib_faults``) and runs ``mecanum-jax calibrate`` as a robot owner
would. Each fault must end in the right answer (k and s inside the clean copy's 95% intervals),
or in a one-line refusal or warning that names the fault and the flag that fixes it; a value
marked identified outside the clean interval is the failure this file exists to catch.
The same faults on the real robot's log: ``test_calibrate_faults_real.py``.
"""

import json
import math
import pathlib

import numpy as np
import pytest
from _calib_faults import (
    body_turned,
    copy_with,
    glitches,
    late,
    lost_tracking,
    millimetres,
    noise,
    on_a_stand,
    quaternion_wxyz,
    run_calibrate,
    scaled_quaternion,
    then,
    y_up,
)

from mecanum_jax.cli import main

SHIPPED = pathlib.Path(__file__).resolve().parents[1] / "data" / "turn_rolling.mcap"
JOINTS = ("front_left_wheel_joint", "front_right_wheel_joint", "rear_left_wheel_joint",
          "rear_right_wheel_joint")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("faults")


def _run(path, *flags, capsys, json_path=None):
    return run_calibrate(path, *flags, capsys=capsys, json_path=json_path)


@pytest.fixture(scope="module")
def clean(folder):
    """The clean copy and its calibration (JSON), run once for the module."""
    path = copy_with(SHIPPED, folder / "clean.mcap", noise())
    out = folder / "clean.json"
    assert main(["calibrate", str(path), "--json", str(out)]) == 0
    return path, json.loads(out.read_text())


def _fault(folder, name, fault):
    return copy_with(SHIPPED, folder / f"{name}.mcap", then(noise(), fault))


def _assert_right(d, clean_d, names=("k", "s")):
    """Every named parameter identified and inside the clean copy's 95% interval."""
    for n in names:
        p, c = d["params"][n], clean_d["params"][n]
        assert p["identified"], (n, d["calibration"]["verdict"])
        assert c["ci95"][0] <= p["value"] <= c["ci95"][1], (n, p["value"], c["ci95"])


def _assert_never_confidently_wrong(d, clean_d):
    for n, p in d["params"].items():
        c = clean_d["params"].get(n)
        if p["identified"] and c is not None and c["identified"] and n != "time_offset":
            lo, hi = c["ci95"]
            assert lo <= p["value"] <= hi, (n, p["value"], c["ci95"])


def _one_line_refusal(rc, err, *words):
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)


# -- 1. time offsets beyond the old search ---------------------------------------------------------
# 2.0 s slow; fast twin: 1.5 s (the same search over the whole log)
@pytest.mark.parametrize("seconds", [1.5, pytest.param(2.0, marks=pytest.mark.slow)])
def test_late_capture_is_found_over_the_whole_log(clean, folder, capsys, seconds):
    path = _fault(folder, f"late{seconds}", late(seconds))
    rc, out, err, d = _run(path, capsys=capsys, json_path=folder / f"late{seconds}.json")
    assert rc == 0, err
    _assert_right(d, clean[1])
    off = d["params"]["time_offset"]
    assert off["identified"] and abs(off["value"] - seconds) < 0.005, off


def test_an_offset_beyond_half_the_log_is_refused_at_the_edge(folder, capsys):
    path = _fault(folder, "late15", late(15.0))
    rc, _, err, _ = _run(path, capsys=capsys)
    _one_line_refusal(rc, err, "time offset", "--clock")


def test_a_time_offset_at_its_bound_is_never_identified(clean, monkeypatch):
    """With no re-windowing and a coarse offset 0.2 s off, the fine fit ends at the edge of the
    capture samples cut for it: not identified, and a warning says so."""
    from identification import calibrate
    from identification.calibration import _fit, _truth
    from mecanum_jax.logs import read_log

    monkeypatch.setattr(_fit, "REWINDOW", 0)
    real = _truth.coarse_lag
    monkeypatch.setattr(_truth, "coarse_lag", lambda *a: (real(*a)[0] - 0.2, ""))
    r = calibrate(read_log(clean[0], effort="absent", require_pose=True))
    assert not r.params["time_offset"].identified
    assert any("time_offset not identified" in w and "edge" in w for w in r.warnings), r.warnings


# -- 2. ground truth that makes no sense -----------------------------------------------------------
def test_scaled_quaternions_are_normalised_with_a_warning(clean, folder, capsys):
    path = _fault(folder, "quat17", scaled_quaternion(1.7))
    rc, out, err, d = _run(path, capsys=capsys, json_path=folder / "quat17.json")
    assert rc == 0, err
    assert "not of unit length" in out and "normalised" in out
    _assert_right(d, clean[1])


MISREAD = [(quaternion_wxyz, ("--quat-order", "wxyz")), (y_up, ("--gt-up", "y")),
           (millimetres, ("--gt-unit", "mm"))]


@pytest.mark.parametrize("fault, flag", MISREAD)
def test_a_misread_ground_truth_is_refused_naming_the_flag(folder, capsys, fault, flag):
    """The refusals alone (no fit): the fast twin, with the calibration fixed by --quat-order
    below, of the slow y_up and millimetres cases of the next test."""
    path = _fault(folder, fault.__name__, fault())
    rc, _, err, _ = _run(path, capsys=capsys)
    _one_line_refusal(rc, err, " ".join(flag))


@pytest.mark.parametrize("fault, flag", [MISREAD[0], *(pytest.param(*f, marks=pytest.mark.slow)
                                                        for f in MISREAD[1:])])
def test_a_misread_ground_truth_is_refused_naming_the_flag_that_fixes_it(clean, folder, capsys,
                                                                        fault, flag):
    path = _fault(folder, fault.__name__, fault())
    rc, _, err, _ = _run(path, capsys=capsys)
    _one_line_refusal(rc, err, " ".join(flag))
    rc, _, err, d = _run(path, *flag, capsys=capsys, json_path=folder / f"{fault.__name__}.json")
    assert rc == 0, err
    _assert_right(d, clean[1])


def test_a_robot_on_a_stand_is_refused(folder, capsys):
    path = copy_with(SHIPPED, folder / "stand.mcap", on_a_stand())
    rc, _, err, _ = _run(path, capsys=capsys)
    _one_line_refusal(rc, err, "stands still", "on a stand")


# --no-wheel-check slow; fast twin: the default (the same drops, the check passes)
@pytest.mark.parametrize("wheel_check", [True, pytest.param(False, marks=pytest.mark.slow)])
def test_lost_tracking_samples_are_dropped(clean, folder, capsys, wheel_check):
    # in the second half: the first half's windows keep all their capture samples, so the
    # windows' arrays have the clean copy's shapes (its compiled fit; where the runs fall is not
    # what is checked)
    path = _fault(folder, "lost", lost_tracking(part=(0.5, 1.0)))
    flags = () if wheel_check else ("--no-wheel-check",)
    rc, out, err, d = _run(path, *flags, capsys=capsys, json_path=folder / "lost.json")
    assert rc == 0, err
    assert "lost tracking" in out
    _assert_right(d, clean[1])
    _assert_never_confidently_wrong(d, clean[1])


# -- 3. outliers ----------------------------------------------------------------------------------
# single glitches slow; fast twin: bursts of 5 (the same despiking)
@pytest.mark.parametrize("burst", [pytest.param(1, marks=pytest.mark.slow), 5])
def test_capture_glitches_are_dropped_before_the_fit(clean, folder, capsys, burst):
    path = _fault(folder, f"glitch{burst}", glitches(20, burst))
    rc, out, err, d = _run(path, capsys=capsys, json_path=folder / f"glitch{burst}.json")
    assert rc == 0, err
    assert "capture glitch" in out
    _assert_right(d, clean[1])
    _assert_never_confidently_wrong(d, clean[1])


def test_identifiability_is_decided_after_the_robust_passes(clean, folder, monkeypatch):
    """Large glitches left in (despiking off: 40 bursts of 5 samples moved 1 m): the first,
    unweighted pass sees a noise level they inflate and would hold k and s at their nominal
    values; the robust passes reject them and decide again."""
    from identification import calibrate
    from identification.calibration import _truth
    from mecanum_jax.logs import read_log

    path = _fault(folder, "glitch_large", glitches(40, 5, size=1.0))
    monkeypatch.setattr(_truth, "despike", lambda g, name, notes: g)
    r = calibrate(read_log(path, effort="absent", require_pose=True))
    c = clean[1]["params"]
    for n in ("k", "s"):
        assert r.params[n].identified, r.verdict
        assert c[n]["ci95"][0] <= r.params[n].value <= c[n]["ci95"][1], (n, r.params[n].value)


# -- 4. the wheel check ---------------------------------------------------------------------------
def test_swapped_wheels_are_both_named(folder, capsys, clean):
    joints = ",".join((JOINTS[1], JOINTS[0], JOINTS[2], JOINTS[3]))
    rc, _, err, _ = _run(clean[0], "--joints", joints, capsys=capsys)
    _one_line_refusal(rc, err, "wheel FL looks to be FR", "wheel FR looks to be FL", "--joints")
    assert "no-wheel-check" not in err


def test_a_reversed_wheel_is_named_reversed(folder, capsys, clean):
    rc, _, err, _ = _run(clean[0], "--position-sign", "1,1,-1,1", "--velocity-sign", "1,1,-1,1",
                         capsys=capsys)
    _one_line_refusal(rc, err, "wheel RL looks reversed", "--position-sign")
    assert "FL looks" not in err and "FR looks" not in err and "RR looks" not in err


def test_a_capture_body_turned_90_degrees_is_no_wheel_fault(clean, folder, capsys):
    path = _fault(folder, "turned", body_turned(90.0))
    rc, out, err, d = _run(path, capsys=capsys, json_path=folder / "turned.json")
    assert rc == 0, err
    _assert_right(d, clean[1])
    h = d["params"]["heading_offset"]
    assert h["identified"] and abs(math.degrees(h["value"]) - 90.0) < 0.1, h


def test_little_sideways_motion_cannot_tell_front_from_rear():
    """The real robot's kind of motion: forward and turning, hardly sideways."""
    from identification import calibration_log
    from identification.calibration import _checks, _data

    log = calibration_log(2, duration=30.0, sideways=0.02)
    log.phi = log.phi[:, [1, 0, 2, 3]]  # FL and FR swapped
    pr = _data.prepare(log, (0.07, 0.369), 0.1)
    flags, _ = _checks.wheel_check(pr, 0.07, 0.369)
    text = " ".join(flags)
    assert "wheel FL" in text and "wheel FR" in text, flags
    assert "cannot be told apart" in text and " or " in text, flags


# -- 5. verdict, JSON and values agree ------------------------------------------------------------
def _no_rotation_calibration():
    """The flat 30 s log's calibration test_calibrate.py checks too (run once for both)."""
    from _calib_shared import flat_calibration

    return flat_calibration()[1]


def test_what_is_not_identified_is_said_truthfully_and_kept_nominal(tmp_path, capsys):
    from mecanum_jax.internal import read_result_file

    r = _no_rotation_calibration()
    assert not r.params["s"].identified
    for line in r.verdict:
        if not line.startswith("not identified: "):
            continue
        name = line[len("not identified: "):].split(":")[0]
        e = r.params[name]
        if "held at its nominal value" in line:
            assert abs(e.value - r.nominal[name]) <= 0.05 * 0.1 * max(abs(r.nominal[name]), 1), line
            assert "to within 5% of its starting uncertainty (fitted " in line, line
        if "determines it only to +-" in line:
            x = float(line.split("+-")[1].split()[0])
            need = float(line.split("identified needs +-")[1].split()[0])
            assert x >= need, line
    # the geometry keeps the nominal s, and says so; the fitted value stands beside it
    assert r.geometry["sx"] + r.geometry["sy"] == pytest.approx(0.369)
    assert not r.geometry_identified["sx"] and r.geometry_identified["R"]
    assert any(v.startswith("geometry: s not identified") for v in r.verdict)
    path = tmp_path / "calib.json"
    r.write_json(path)
    f = read_result_file(path)
    assert f.geometry_identified == {"R": True, "r": True, "sx": False, "sy": False}
    assert "sx, sy not identified" in f.unidentified_geometry()
    from mecanum_jax.cli._options import geometry

    g = geometry(str(path))
    assert g["sx"] + g["sy"] == pytest.approx(0.369)
    err = capsys.readouterr().err
    assert "warning: --geometry" in err and "not identified" in err


def test_an_old_result_file_is_read_with_its_unidentified_geometry(tmp_path):
    """A file written before ``geometry_identified``: its k and s entries say."""
    from mecanum_jax.internal import read_result_file

    d = {"kind": "calibration", "geometry": {"R": 0.04, "r": 0.035, "sx": 0.2, "sy": 0.18},
         "params": {"k": {"value": 0.075, "identified": True},
                    "s": {"value": 0.38, "identified": False}}}
    path = tmp_path / "old.json"
    path.write_text(json.dumps(d))
    f = read_result_file(path)
    assert f.geometry_identified == {"R": True, "r": True, "sx": False, "sy": False}
    assert "sx, sy" in f.unidentified_geometry()


# -- 6. the smaller items -------------------------------------------------------------------------
def test_the_rate_check_runs_when_the_positions_barely_turn():
    """Positions read with N 100x too large barely turn: the velocity field still says so."""
    from mecanum_jax.logs import ReadOptions
    from mecanum_jax.logs._read._consistency import rate_check

    dt = 0.02
    t = np.arange(0, 30, dt)
    dphi = np.stack([np.sin(0.5 * t + i) * 3 for i in range(4)], 1)
    phi = np.cumsum(dphi, 0) * dt / 97.5
    rc = rate_check(phi, dphi, dt, ReadOptions())
    assert not rc.consistent and "97.5" in rc.message, rc


def test_the_velocity_scale_threshold_is_relative():
    from identification import calibrate, calibration_log

    log = calibration_log(3, duration=30.0)
    log.dphi = log.dphi * 67.05
    # the velocity field's scale and lag are fitted apart from the kinematic fit (from the
    # wheel data alone): two LM iterations, not a converged fit, are enough to check them
    r = calibrate(log, max_iter=2)
    v = r.params["velocity_scale"]
    assert v.identified and v.value == pytest.approx(67.05, rel=0.01), v


def test_a_nearly_still_log_starts_the_time_offset_at_zero():
    from identification.calibration import _truth

    rng = np.random.default_rng(0)
    t = np.arange(0, 20, 0.02)
    dph = rng.normal(0, 1e-4, (len(t) - 1, 4))
    tg = np.arange(0, 20, 0.006)
    g = np.stack([tg, rng.normal(0, 5e-4, len(tg)), rng.normal(0, 5e-4, len(tg)),
                  rng.normal(0, 1e-3, len(tg))], 1)
    notes = []
    assert _truth.coarse_lag("still", t, dph, 0.02, g, 0.07, 0.369, notes) == (0.0, "")
    assert notes and "started from 0" in notes[0], notes


def test_the_no_window_error_names_the_log():
    from identification import calibrate, calibration_log
    from mecanum_jax import DataError

    log = calibration_log(0, duration=20.0)
    with pytest.raises(DataError, match="synthetic-calibration:seed0"):
        calibrate(log, window=100.0)
