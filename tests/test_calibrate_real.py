"""Calibration of the real robot (``$MECANUM_REAL_LOGS/polimi-2022``, default
``<repo>/../shared/real-logs``; never committed: the tests skip, with the reason, without them).

Acceptance of the issue: calibrated on ``bag2.mcap`` (translating and turning) and validated on
``bag1.mcap``, the 10 s dead-reckoning error is at most half the nominal values'; ``bag1.mcap``
alone (it hardly turns) reports s not identified, or an interval holding bag2's value.
"""

import os
import pathlib

import pytest
from _calib_shared import check_bag1_alone, real_cli_calibration

from identification import calibrate
from mecanum_jax.logs import ReadOptions, read_log

ROOT = pathlib.Path(os.environ.get("MECANUM_REAL_LOGS",
                                   pathlib.Path(__file__).resolve().parents[1] / ".." / "shared"
                                   / "real-logs")) / "polimi-2022"
POLIMI = ReadOptions(effort="absent", position_unit="ticks", counts_per_rev=42, gear_ratio=5,
                     velocity_unit="rad/min", require_pose=True)
NOMINAL = {"k": 0.070, "s": 0.369}  # the robot's documentation (README there)


def _path(name):
    f = ROOT / f"{name}.mcap"
    if not f.is_file():
        pytest.skip(f"real robot log {f} absent (set MECANUM_REAL_LOGS to the real-logs folder)")
    return f


def _log(name):
    return read_log(_path(name), POLIMI)


@pytest.fixture(scope="module")
def bag2_cli():
    """``mecanum-jax calibrate bag2 --validate bag1 --json --plot`` with the robot's read flags,
    run once for this file and test_calibrate_faults_real.py (``_calib_shared``): the CLI calls
    ``calibrate`` and ``CalibrationResult.validate`` as the slow API twin below does."""
    rc, out, err, d, json_path, plot = real_cli_calibration(str(_path("bag2")), str(_path("bag1")))
    assert rc == 0, err
    return out, d, json_path, plot


def check_halves(params, validation):
    for n in ("k", "s", "heading_offset"):
        assert params[n]["identified"], n
    v = validation[0]
    assert v["calibrated"]["windows"] >= 30
    assert v["calibrated"]["mean_m"] <= 0.5 * v["nominal"]["mean_m"], v
    assert v["calibrated"]["mean_pct"] <= 0.5 * v["nominal"]["mean_pct"], v


@pytest.mark.slow
def test_bag2_calibration_halves_the_error_on_bag1_api():
    """Through the API (fast twin: the next test, on the CLI's run of the same calls)."""
    r = calibrate(_log("bag2"), nominal=NOMINAL, counts_per_rev=42, gear_ratio=5)
    params = {n: {"identified": e.identified} for n, e in r.params.items()}
    check_halves(params, r.validate(_log("bag1")))


def test_bag2_calibration_halves_the_error_on_bag1(bag2_cli):
    _, d, _, _ = bag2_cli
    check_halves(d["params"], d["validation"])


@pytest.mark.slow
def test_bag1_alone_does_not_claim_s(bag2_cli):
    """Slow (bag1's own calibration); fast twin, the same checks on synthetic logs:
    test_calibrate.py::test_a_log_that_never_turns_does_not_claim_s_against_a_turning_one."""
    _, d, _, _ = bag2_cli
    r1 = calibrate(_log("bag1"), nominal=NOMINAL)
    check_bag1_alone(r1, d["params"]["s"]["value"], d["params"]["k"]["ci95"])


def test_cli_calibrate_validate_json_and_plot(bag2_cli):
    text, _, out, plot = bag2_cli
    assert "validation on" in text and "k = R + r" in text
    from mecanum_jax.cli._options import geometry

    g = geometry(str(out))
    assert 0.06 < g["R"] + g["r"] < 0.09
    assert plot.stat().st_size > 10_000


def test_cli_refuses_an_input_as_output(capsys):
    from mecanum_jax.cli import main

    bag1 = str(_path("bag1"))
    rc = main(["calibrate", bag1, "--json", bag1])
    assert rc == 2
    err = capsys.readouterr().err
    assert "also an input" in err and len(err.strip().splitlines()) == 1
