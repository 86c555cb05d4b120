"""Calibration of the real robot (``$MECANUM_REAL_LOGS/polimi-2022``, default
``<repo>/../shared/real-logs``; never committed: the tests skip, with the reason, without them).

Acceptance of the issue: calibrated on ``bag2.mcap`` (translating and turning) and validated on
``bag1.mcap``, the 10 s dead-reckoning error is at most half the nominal values'; ``bag1.mcap``
alone (it hardly turns) reports s not identified, or an interval holding bag2's value.
"""

import os
import pathlib

import pytest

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
def bag2_calibration():
    return calibrate(_log("bag2"), nominal=NOMINAL, counts_per_rev=42, gear_ratio=5)


def test_bag2_calibration_halves_the_error_on_bag1(bag2_calibration):
    r = bag2_calibration
    for n in ("k", "s", "heading_offset"):
        assert r.params[n].identified, (n, r.verdict)
    v = r.validate(_log("bag1"))[0]
    assert v["calibrated"]["windows"] >= 30
    assert v["calibrated"]["mean_m"] <= 0.5 * v["nominal"]["mean_m"], v
    assert v["calibrated"]["mean_pct"] <= 0.5 * v["nominal"]["mean_pct"], v


def test_bag1_alone_does_not_claim_s(bag2_calibration):
    r1 = calibrate(_log("bag1"), nominal=NOMINAL)
    s1, s2 = r1.params["s"], bag2_calibration.params["s"]
    assert (not s1.identified) or (s1.ci95[0] <= s2.value <= s1.ci95[1])
    # k is seen by both logs: their intervals overlap
    k1, k2 = r1.params["k"], bag2_calibration.params["k"]
    assert k1.ci95[0] <= k2.ci95[1] and k2.ci95[0] <= k1.ci95[1]


def test_cli_calibrate_validate_json_and_plot(tmp_path, capsys):
    from mecanum_jax.cli import main

    out = tmp_path / "calib.json"
    rc = main(["calibrate", str(_path("bag2")), "--validate", str(_path("bag1")),
               "--position-unit", "ticks", "--counts-per-rev", "42", "--gear-ratio", "5",
               "--velocity-unit", "rad/min", "--nominal", "k=0.07,s=0.369", "--json", str(out),
               "--plot", str(tmp_path / "calib.png")])
    text = capsys.readouterr().out
    assert rc == 0 and "validation on" in text and "k = R + r" in text
    from mecanum_jax.cli._options import geometry

    g = geometry(str(out))
    assert 0.06 < g["R"] + g["r"] < 0.09


def test_cli_refuses_an_input_as_output(capsys):
    from mecanum_jax.cli import main

    bag1 = str(_path("bag1"))
    rc = main(["calibrate", bag1, "--json", bag1])
    assert rc == 2
    err = capsys.readouterr().err
    assert "also an input" in err and len(err.strip().splitlines()) == 1
