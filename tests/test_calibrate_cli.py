"""``mecanum-jax calibrate`` end to end on MCAP files (no real logs needed).

A simulated log's odometry is the simulator's own pose, so calibrating against it must give
back the geometry it was simulated with (k = R + r, s = sx + sy), no heading offset, lever
arm or time offset.
"""

import json

import pytest
from _logs_util import write_joint_log

from mecanum_jax.cli import main


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    from mecanum_jax.logs import simulate_log

    path = tmp_path_factory.mktemp("sim") / "run.mcap"
    simulate_log(path, excitation="multisine", duration=20.0, rate=100.0, model="rolling", seed=1)
    return path


def test_calibrate_a_simulated_log_gives_back_its_geometry(simulated, tmp_path, capsys):
    import mecanum_jax as mj
    from mecanum_jax.cli._options import geometry

    out, fig = tmp_path / "calib.json", tmp_path / "calib.png"
    rc = main(["calibrate", str(simulated), "--validate", str(simulated), "--json", str(out),
               "--plot", str(fig)])
    text = capsys.readouterr().out
    assert rc == 0 and "validation on" in text, text
    p = mj.ModelParams.paper()
    d = json.loads(out.read_text())
    assert d["params"]["k"]["value"] == pytest.approx(float(p.R + p.r), rel=1e-4)
    assert d["params"]["s"]["value"] == pytest.approx(float(p.sx + p.sy), rel=1e-4)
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
