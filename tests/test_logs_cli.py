"""``mecanum-jax simulate`` and ``mecanum-jax log-info``."""

import json
import subprocess
import sys

import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax import cli
from mecanum_jax.logs import read_log, write_log


def test_simulate_then_log_info(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    rc = cli.main(["simulate", "--excitation", "chirp", "--duration", "1.5", "--rate", "100",
                   "--model", "rolling", "--noise", "realistic", "--drop", "0", "--seed", "4",
                   "--out", str(out)])
    assert rc == 0 and out.is_file()
    assert f"wrote {out}" in capsys.readouterr().out
    lg = read_log(out)
    assert lg.dt == pytest.approx(0.01, rel=1e-4) and len(lg.t) == 151
    assert lg.truth["model"] == "rolling" and lg.truth["excitation"] == "chirp"
    assert lg.truth["sensor_drop"] == 0.0 and lg.truth["sensor_ticks_per_rev"] == 4096
    rc = cli.main(["log-info", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    for want in ("/joint_states", "sensor_msgs/msg/JointState", "/odom", "/tf",
                 "1 front-left = front_left_wheel_joint", "effort:    torque",
                 "between samples: zoh", "header clock", "identify:  yes", "100"):
        assert want in text, want


def test_simulate_with_toml_params(tmp_path, capsys):
    toml = tmp_path / "p.toml"
    toml.write_text("A = 2.0e-3\nB = 3.0e-4\nC = 6.0e-4\nf = 0.003\n")
    out = tmp_path / "run.mcap"
    assert cli.main(["simulate", "--params", str(toml), "--duration", "1.2", "--out",
                     str(out)]) == 0
    assert "R, r, sx, sy, g not given" in capsys.readouterr().out
    lg = read_log(out)
    assert (lg.truth["A"], lg.truth["B"], lg.truth["C"], lg.truth["f"]) == (2e-3, 3e-4, 6e-4,
                                                                              3e-3)
    assert lg.mass == pytest.approx(8 * 2e-3 / 0.05**2)


def test_simulate_with_physical_toml_and_identify_json(tmp_path):
    toml = tmp_path / "p.toml"
    toml.write_text("[params]\nm_p = 2.0\nm_k = 0.4\nI_k = 5e-4\nI_pzp = 0.0178\n"
                    "I_kzp = 0.0139\nf = 0.002\nR = 0.035\nr = 0.015\nsx = 0.095\nsy = 0.158\n")
    out = tmp_path / "a.mcap"
    assert cli.main(["simulate", "--params", str(toml), "--duration", "1.2", "--out",
                     str(out)]) == 0
    p = mj.ModelParams.paper()
    assert read_log(out).truth["B"] == pytest.approx(float(p.B), rel=1e-14)
    fit = {"model": "paper", "geometry": {"R": 0.04, "r": 0.01, "sx": 0.1, "sy": 0.15},
           "params": {k: {"value": v, "std": 0.0, "ci95": [v, v], "identified": True}
                      for k, v in dict(A=1e-3, B=2e-4, C=4e-4, f=0.001).items()}}
    js = tmp_path / "fit.json"
    js.write_text(json.dumps(fit))
    out = tmp_path / "b.mcap"
    assert cli.main(["simulate", "--params", str(js), "--duration", "1.2", "--out",
                     str(out)]) == 0
    lg = read_log(out)
    assert lg.truth["C"] == 4e-4 and lg.geometry == fit["geometry"]


@pytest.mark.parametrize("content, match", [
    ("A = 1e-3\n", "missing parameter"),
    ("A = 'x'\nB = 1\nC = 1\nf = 0\n", "not a number"),
    ("A = -1e-3\nB = 1e-4\nC = 1e-4\nf = 0\n", "A = -0.001: must be finite and > 0"),
    ("A = [\n", "not a valid parameter file"),
])
def test_bad_params_file(tmp_path, capsys, content, match):
    toml = tmp_path / "p.toml"
    toml.write_text(content)
    rc = cli.main(["simulate", "--params", str(toml), "--out", str(tmp_path / "x.mcap")])
    err = capsys.readouterr().err
    assert rc == 2 and match in err and str(toml) in err and err.count("\n") == 1
    assert not (tmp_path / "x.mcap").exists()


def test_log_info_json_and_effortless(tmp_path, capsys):
    out = tmp_path / "j.mcap"
    assert cli.main(["simulate", "--encoding", "json", "--duration", "1.2", "--out",
                     str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["log-info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "foxglove.JointStates [json]" in text and "foxglove.FrameTransform" in text
    assert "profile:   (none)" in text
    assert cli.main(["log-info", "--effort", "absent", str(out)]) == 0


def test_log_info_subprocess_no_traceback(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 20)
    r = subprocess.run([sys.executable, "-m", "mecanum_jax.cli", "log-info", str(bad)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert str(bad) in r.stderr and "truncated" in r.stderr


def test_importing_package_does_not_import_mcap():
    code = ("import sys, mecanum_jax; assert 'mcap' not in sys.modules; "
            "import mecanum_jax.logs; assert 'mcap' not in sys.modules; print('ok')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.stdout.strip() == "ok", r.stderr


def test_simulate_rejects_bad_numbers(tmp_path, capsys):
    rc = cli.main(["simulate", "--duration", "-1", "--out", str(tmp_path / "x.mcap")])
    assert rc == 2 and "duration" in capsys.readouterr().err
    rc = cli.main(["simulate", "--drop", "1.5", "--out", str(tmp_path / "x.mcap")])
    assert rc == 2 and "--drop" in capsys.readouterr().err
    assert not np.any([p.name.endswith(".part") for p in tmp_path.iterdir()])


def test_simulate_several_robots(tmp_path, capsys):
    rc = cli.main(["simulate", "--robots", "2", "--duration", "1.2", "--seed", "7",
                   "--out", str(tmp_path / "fleet.mcap")])
    assert rc == 0
    a, b = (read_log(tmp_path / f"fleet_{i}.mcap") for i in range(2))
    assert (a.truth["seed"], b.truth["seed"]) == (7.0, 8.0)
    assert not np.array_equal(a.tau, b.tau)  # different excitations
    assert cli.main(["simulate", "--robots", "0", "--out", str(tmp_path / "x.mcap")]) == 2


def test_float32_trajectory_round_trip(tmp_path):
    """A float32 simulation (Monte Carlo style) is written and read back as float64 exactly."""
    import jax

    tau = 0.05 * np.sin(np.arange(301)[:, None] / 30.0 + np.arange(4))
    traj = mj.simulate(mj.ModelParams.paper(), mj.State.zeros(), tau, 0.005, 300,
                       sample_dt=0.005)
    t32 = jax.tree.map(lambda x: x.astype(np.float32), traj)
    f = tmp_path / "f32.mcap"
    write_log(f, t32, mj.ModelParams.paper())
    lg = read_log(f)
    assert lg.phi.dtype == np.float64
    np.testing.assert_array_equal(lg.phi, np.asarray(t32.phi, np.float64))
    assert lg.dt == pytest.approx(0.005, rel=1e-6)
