"""``calibrate`` on faulty copies of the real robot's ``bag2.mcap``, and its clean figures.

The logs are read from ``$MECANUM_REAL_LOGS/polimi-2022`` (default ``<repo>/../shared/real-logs``,
as ``test_calibrate_real.py``); without them every test here skips with the reason. The copies
are written to a temporary folder, never into the repository. Each fault ends in the right
answer (k and s inside the clean log's 95% intervals) or a one-line refusal naming the fault
and the flag that fixes it. The fault tests are ``slow`` (about 10 s each here); their fast
twins run on a shipped simulated log in ``test_calibrate_faults.py``.
"""

import json
import math
import os
import pathlib

import pytest
from _calib_faults import (
    body_turned,
    copy_with,
    glitches,
    late,
    lost_tracking,
    millimetres,
    on_a_stand,
    quaternion_wxyz,
    run_calibrate,
    scaled_quaternion,
    y_up,
)

from mecanum_jax.cli import main

ROOT = pathlib.Path(os.environ.get("MECANUM_REAL_LOGS",
                                   pathlib.Path(__file__).resolve().parents[1] / ".." / "shared"
                                   / "real-logs")) / "polimi-2022"
READ = ["--position-unit", "ticks", "--counts-per-rev", "42", "--gear-ratio", "5",
        "--velocity-unit", "rad/min", "--nominal", "k=0.07,s=0.369"]
# the README's calibration table (bag2.mcap, these flags): value, std
README = {"k": (0.0753959, 0.000159), "s": (0.357993, 0.00298),
          "heading_offset": (math.radians(-1.82519), math.radians(0.128)),
          "lever_x": (5.42068e-3, 1.47e-3), "lever_y": (6.29711e-3, 1.26e-3),
          "time_offset": (7.6032e-3, 5.74e-3), "velocity_scale": (1.11744, 0.000518),
          "velocity_lag": (61.374e-3, 0.6e-3)}


def _bag2():
    f = ROOT / "bag2.mcap"
    if not f.is_file():
        pytest.skip(f"real robot log {f} absent (set MECANUM_REAL_LOGS to the real-logs folder)")
    return f


def _run(path, *flags, capsys, json_path=None):
    return run_calibrate(path, *READ, *flags, capsys=capsys, json_path=json_path)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """bag2's calibration with READ: test_calibrate_real.py's CLI run (``_calib_shared``: made
    once for both files; its --validate bag1 does not change the fit); bag1 absent: this file's
    own run."""
    from _calib_shared import REAL_READ, real_cli_calibration

    path = _bag2()
    folder = tmp_path_factory.mktemp("real_faults")
    bag1 = ROOT / "bag1.mcap"
    if READ == REAL_READ and bag1.is_file():
        rc, _, err, d, _, _ = real_cli_calibration(str(path), str(bag1))
        assert rc == 0, err
        return path, d, folder
    out = folder / "clean.json"
    assert main(["calibrate", str(path), *READ, "--json", str(out)]) == 0
    return path, json.loads(out.read_text()), folder


def test_the_clean_log_gives_the_readme_figures(clean):
    d = clean[1]
    for n, (v, sd) in README.items():
        p = d["params"][n]
        assert p["identified"], n
        assert p["value"] == pytest.approx(v, abs=0.01 * sd), (n, p["value"], v)
        assert p["std"] == pytest.approx(sd, rel=0.01), (n, p["std"], sd)
    assert not d["params"]["lateral"]["identified"]
    assert d["geometry_identified"] == {"R": True, "r": True, "sx": True, "sy": True}
    assert d["geometry"]["R"] + d["geometry"]["r"] == pytest.approx(d["params"]["k"]["value"])


def _assert_right(d, clean_d, names=("k", "s")):
    for n in names:
        p, c = d["params"][n], clean_d["params"][n]
        assert p["identified"], (n, d["calibration"]["verdict"])
        assert c["ci95"][0] <= p["value"] <= c["ci95"][1], (n, p["value"], c["ci95"])
    for n, p in d["params"].items():  # never a confident wrong number
        c = clean_d["params"].get(n)
        if p["identified"] and c is not None and c["identified"] and n not in ("time_offset",
                                                                               "heading_offset"):
            assert c["ci95"][0] <= p["value"] <= c["ci95"][1], (n, p["value"], c["ci95"])


def _one_line_refusal(rc, err, *words):
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)


RIGHT = {  # fault -> (copy fault, extra flags, what stdout must say)
    "late2": (late(2.0), (), ""), "late1.5": (late(1.5), (), ""),
    "quat17": (scaled_quaternion(1.7), (), "normalised"),
    "wxyz": (quaternion_wxyz(), ("--quat-order", "wxyz"), ""),
    "yup": (y_up(), ("--gt-up", "y"), ""), "mm": (millimetres(), ("--gt-unit", "mm"), ""),
    "lost": (lost_tracking(), (), "lost tracking"),
    "lost_no_check": (lost_tracking(), ("--no-wheel-check",), "lost tracking"),
    "glitch": (glitches(20, 1), (), "capture glitch"),
    "burst": (glitches(20, 5), (), "capture glitch"),
    "turned": (body_turned(90.0), (), ""),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(RIGHT))
def test_a_fault_ends_in_the_right_answer(clean, capsys, name):
    fault, flags, said = RIGHT[name]
    path = copy_with(clean[0], clean[2] / f"{name}.mcap", fault)
    rc, out, err, d = _run(path, *flags, capsys=capsys, json_path=clean[2] / f"{name}.json")
    assert rc == 0, err
    assert said in out
    _assert_right(d, clean[1])
    if name.startswith("late"):
        off = d["params"]["time_offset"]
        assert off["identified"] and abs(off["value"] - float(name[4:])) < 0.03, off
    if name == "turned":
        assert abs(math.degrees(d["params"]["heading_offset"]["value"]) - 88.2) < 0.5


REFUSED = {  # fault -> (copy fault, extra flags, words of the one line)
    "wxyz": (quaternion_wxyz(), (), ("--quat-order wxyz",)),
    "yup": (y_up(), (), ("--gt-up y",)),
    "mm": (millimetres(), (), ("--gt-unit mm",)),
    "stand": (on_a_stand(), (), ("stands still",)),
    "swapped": (None, ("--joints", "front_right,front_left,rear_left,rear_right"),
                ("wheel FL looks to be", "wheel FR looks to be", "cannot be told apart", "--joints")),
    "reversed": (None, ("--position-sign", "1,1,-1,1", "--velocity-sign", "1,1,-1,1"),
                 ("wheel RL looks reversed", "--position-sign")),
    "counts": (None, ("--counts-per-rev", "4096"), ("--counts-per-rev",)),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(REFUSED))
def test_a_fault_is_refused_naming_the_flag(clean, capsys, name):
    fault, flags, words = REFUSED[name]
    path = clean[0] if fault is None else copy_with(clean[0], clean[2] / f"r_{name}.mcap", fault)
    rc, _, err, _ = _run(path, *flags, capsys=capsys)
    _one_line_refusal(rc, err, *words)
    assert "no-wheel-check" not in err
