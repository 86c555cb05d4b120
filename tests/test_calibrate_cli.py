"""``mecanum-jax calibrate`` end to end on MCAP files (no real logs needed).

A simulated log's odometry is the simulator's own pose, so calibrating against it must give
back the geometry it was simulated with (k = R + r, s = sx + sy), no heading offset, lever
arm or time offset.
"""

import json
import pathlib

import pytest
from _logs_util import write_joint_log

from mecanum_jax.cli import main


@pytest.fixture(scope="module")
def simulated():
    """A shipped simulated log (20 s at 200 Hz, rolling model) and the geometry it records: its
    calibration has the shapes of test_calibrate_faults.py's clean copy (the same compiled fit)."""
    from mecanum_jax.logs import read_log

    path = pathlib.Path(__file__).resolve().parents[1] / "data" / "turn_rolling.mcap"
    return path, read_log(path).geometry


def test_calibrate_a_simulated_log_gives_back_its_geometry(simulated, tmp_path, capsys):
    from mecanum_jax.cli._options import geometry

    path, geo = simulated
    out, fig = tmp_path / "calib.json", tmp_path / "calib.png"
    rc = main(["calibrate", str(path), "--validate", str(path), "--json", str(out),
               "--plot", str(fig)])
    text = capsys.readouterr().out
    assert rc == 0 and "validation on" in text, text
    d = json.loads(out.read_text())
    assert d["params"]["k"]["value"] == pytest.approx(geo["R"] + geo["r"], rel=1e-4)
    assert d["params"]["s"]["value"] == pytest.approx(geo["sx"] + geo["sy"], rel=1e-4)
    assert abs(d["params"]["heading_offset"]["value"]) < 1e-4
    assert abs(d["params"]["time_offset"]["value"]) < 1e-3
    g = geometry(str(out))  # the shared --geometry FILE parser reads it
    assert g["R"] + g["r"] == pytest.approx(d["params"]["k"]["value"])
    assert fig.stat().st_size > 10_000


def test_no_ground_truth_is_one_line_listing_the_topics(tmp_path, capsys):
    f = tmp_path / "j.mcap"
    write_joint_log(f, n=400, tau=False)
    rc = main(["calibrate", str(f)])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "no ground-truth pose topic" in err and "sensor_msgs/msg/JointState" in err


def test_outputs_are_checked_before_reading(tmp_path, capsys):
    rc = main(["calibrate", str(tmp_path / "missing.mcap"), "--json", str(tmp_path / "no" / "c.json")])
    err = capsys.readouterr().err
    assert rc == 2 and "does not exist" in err and "missing.mcap" not in err
