"""Monte Carlo studies: samplers, seeding independent of chunking, resume, statuses, CLI."""

import json
import math
import os
import pathlib
import re
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_xla_flags

import mecanum_jax as mj
from mecanum_jax import montecarlo as mc
from mecanum_jax.cli import main
from mecanum_jax.montecarlo import _study as _montecarlo

P = mj.ModelParams.paper()
SHORT = dict(duration=0.3, dt=2e-3, reference=mc.Line(t_r=0.1, t_h=0.2), n_boot=20)
ROOT = pathlib.Path(__file__).resolve().parents[1]


def _spread():
    return mc.parse_spread("A=10%,B=10%,C=10%,f=30%", P)


def test_lognormal_spread_has_the_requested_mean_and_relative_std(key):
    d = mc.LogNormal.spread(2.0, 0.3)
    x = np.asarray(jax.vmap(lambda k: d.sample(k, jnp.float64))(jax.random.split(key, 40_000)))
    assert np.all(x > 0)
    assert abs(x.mean() - 2.0) < 4 * 0.6 / math.sqrt(x.size)
    assert abs(x.std() / 2.0 - 0.3) < 0.01


def test_normal_and_uniform_samplers(key):
    s = mc.ParamSampler(P, {"A": mc.Normal(1e-3, 1e-4), "f": mc.Uniform(0.001, 0.003)})
    d = mc.sample_params(s, key, np.arange(20_000), jnp.float64)
    assert set(d) == {"A", "f"}
    assert abs(float(d["A"].mean()) - 1e-3) < 5e-6 and abs(float(d["A"].std()) - 1e-4) < 3e-6
    assert 0.001 <= float(d["f"].min()) and float(d["f"].max()) < 0.003
    with pytest.raises(ValueError, match="cannot sample parameter 'Q'"):
        mc.ParamSampler(P, {"Q": mc.Normal(0, 1)})


def test_robot_draws_do_not_depend_on_what_else_is_drawn(key):
    s = _spread()
    all_ = mc.sample_params(s, key, np.arange(10))
    some = mc.sample_params(s, key, np.array([7, 3]))
    np.testing.assert_array_equal(some["A"], np.asarray(all_["A"])[[7, 3]])
    assert len(np.unique(np.asarray(all_["A"]))) == 10


@pytest.mark.parametrize("text, msg", [
    ("A=5%,Q=3%", "unknown parameter 'Q'"), ("A5%", "expected NAME=PERCENT"),
    ("A=x%", "not a number"), ("A=-5%", ">= 0"), ("A=5", "write a percentage"),
])
def test_parse_spread_errors(text, msg):
    with pytest.raises(ValueError, match=msg):
        mc.parse_spread(text, P)


def _fit(tmp_path, cov, identified_c=True, names=("A", "B", "C", "Nf")):
    fit = {"model": "paper",
           "params": {"A": {"value": 1.2e-3, "std": 1e-5, "ci95": [0, 1], "identified": True},
                      "B": {"value": 1.8e-4, "std": 2e-6, "identified": True},
                      "C": {"value": 5e-4, "std": 1e-5, "identified": identified_c},
                      "Nf": {"value": 0.02, "std": 1e-3, "identified": True}},
           "covariance": {"names": list(names), "matrix": np.asarray(cov).tolist()}}
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(fit))
    return str(path)


def test_fit_sampler_draws_from_the_covariance(tmp_path, key):
    sd = np.array([1e-5, 2e-6, 1e-5, 1e-3])
    corr = np.eye(4)
    corr[0, 2] = corr[2, 0] = -0.8
    s = mc.FitSampler.from_json(_fit(tmp_path, corr * np.outer(sd, sd)))
    d = mc.sample_params(s, key, np.arange(20_000), jnp.float64)
    assert set(d) == {"A", "B", "C", "f"}
    assert abs(np.corrcoef(d["A"], d["C"])[0, 1] + 0.8) < 0.02
    assert abs(float(d["A"].mean()) - 1.2e-3) < 3e-7 and abs(float(d["B"].std()) - 2e-6) < 1e-7
    nf = np.asarray(d["f"]) * np.asarray(mj.normal_force(P.replace(A=d["A"])))  # (3.47)
    assert abs(nf.mean() - 0.02) < 3e-5 and abs(nf.std() - 1e-3) < 3e-5
    # a parameter the fit did not identify stays at its fitted value
    s = mc.FitSampler.from_json(_fit(tmp_path, np.diag(sd**2), identified_c=False))
    assert "C" not in s.names and float(s.nominal.C) == 5e-4


def test_fit_sampler_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        mc.FitSampler.from_json(str(bad))
    bad.write_text(json.dumps({"covariance": {}}))
    with pytest.raises(ValueError, match="no 'params'"):
        mc.FitSampler.from_json(str(bad))
    with pytest.raises(ValueError, match="does not match"):
        mc.FitSampler.from_json(_fit(tmp_path, np.eye(3)))
    with pytest.raises(ValueError, match="not positive semi-definite"):
        mc.FitSampler.from_json(_fit(tmp_path, -np.eye(4)))


def test_quantiles_and_bootstrap_errors():
    rng = np.random.default_rng(1)
    small, large = (mc.quantiles(rng.normal(size=n), n_boot=100) for n in (400, 40_000))
    assert abs(large["q50"][0]) < 0.03 and abs(large["q95"][0] - 1.645) < 0.05
    # the bootstrap error of the median is about 1.25 / sqrt(n) and shrinks like it
    assert 0.5 < small["q50"][1] / (1.2533 / 20) < 1.6
    assert 5 < small["q50"][1] / large["q50"][1] < 20
    assert mc.quantiles([np.nan, np.inf])["n"] == 0


def test_chunking_does_not_change_any_robot(tmp_path):
    a = mc.run_study(10, _spread(), chunk_size=5, save=mc.SavePaths(6), **SHORT)
    b = mc.run_study(10, _spread(), chunk_size=4, save=mc.SavePaths(6), **SHORT)
    for k in a.robots:
        np.testing.assert_array_equal(a.robots[k], b.robots[k], err_msg=k)
    np.testing.assert_array_equal(a.robots["robot"], np.arange(10))
    np.testing.assert_array_equal(a.paths, b.paths)
    assert a.paths.shape[1] == 6 and a.robots["A"].dtype == np.float32
    assert len(np.unique(a.robots["path_deviation"])) == 10  # robots differ


def test_interrupted_study_resumes(tmp_path, monkeypatch):
    out = str(tmp_path / "study")
    full = mc.run_study(15, _spread(), chunk_size=5, **SHORT)

    def stop(c, n):
        if c == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        mc.run_study(15, _spread(), chunk_size=5, out=out, on_chunk=stop, **SHORT)
    assert sorted(p.name for p in (tmp_path / "study" / "chunks").iterdir()) == [
        "chunk_00000.npz", "chunk_00001.npz"]
    calls = []
    real = _montecarlo._run_chunk
    monkeypatch.setattr(_montecarlo, "_run_chunk", lambda idx, *a: calls.append(idx[0]) or real(idx, *a))
    again = mc.run_study(15, _spread(), chunk_size=5, out=out, **SHORT)
    assert calls == [10]  # only the chunk that had not finished
    for k in full.robots:
        np.testing.assert_array_equal(again.robots[k], full.robots[k], err_msg=k)
    with np.load(tmp_path / "study" / "robots.npz") as z:
        np.testing.assert_array_equal(z["path_deviation"], full.robots["path_deviation"])
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    assert summary["summary"]["status_counts"] == {"ok": 15}
    with pytest.raises(ValueError, match="holds a different study"):
        mc.run_study(16, _spread(), chunk_size=5, out=out, **SHORT)


def test_statuses_limit_invalid_diverged(tmp_path):
    r = mc.run_study(5, _spread(), controller=mc.ComputedTorque(None, None, tau_max=1e-3), **SHORT)
    assert np.all(r.robots["status"] == mc.LIMIT)
    assert np.all(r.robots["peak_torque"] <= 1e-3 * (1 + 1e-6))
    wide = mc.FitSampler.from_json(_fit(tmp_path, np.diag([1e-6, 1e-12, 1e-12, 1e-10])))
    r = mc.run_study(40, wide, chunk_size=5, **SHORT)
    bad = r.robots["A"] <= 0
    assert bad.any() and np.all(r.robots["status"][bad] == mc.INVALID)
    assert np.all(r.robots["status"][~bad] == mc.OK)
    assert r.summary["path_deviation"]["n"] == int((~bad).sum())
    r = mc.run_study(5, _spread(), plant=mc.Plant(max_wheel_rate=1.0), **SHORT)
    assert np.all(r.robots["status"] == mc.DIVERGED)


def test_user_controller_and_outcome():
    def controller(key, p):  # each robot gets its own constant torque
        return mc.ComputedTorque(p, mc.Line(), kp=0.0, kd=0.0, feedback=False).__class__(
            p, mc.Line(), 0.0, 0.0, jax.random.uniform(key, (), jnp.float32, 0.01, 0.02),
            "paper", False)

    speed = mc.Summary("final_speed", lambda t, y, tau: jnp.hypot(y.x_S, y.y_S), "final")
    r = mc.run_study(5, _spread(), controller=controller, outcomes=(speed, mc.PEAK_TORQUE),
                     **SHORT)
    assert set(r.summary) == {"final_speed", "peak_torque", "peak_wheel_rate", "status_counts", "excluded"}
    assert len(np.unique(r.robots["peak_torque"])) == 5


def test_float64_needs_x64_and_bad_options():
    with pytest.raises(ValueError, match="n_robots"):
        mc.run_study(0, _spread())
    with pytest.raises(ValueError, match="float32 or float64"):
        mc.run_study(2, _spread(), dtype=jnp.int32)


def test_cli_smoke(tmp_path, capsys):
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--robots", "5", "--duration", "0.2", "--dt", "2e-3",
               "--chunk-size", "3", "--path", "circle", "--turn", "1", "--plant-model", "rolling",
               "--precision", "float64", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert re.search(r"path_deviation \[m\]\s+5", text) and "status: ok: 5" in text
    for name in ("robots.npz", "paths.npz", "summary.json", "histograms.png", "paths.png"):
        assert (out / name).stat().st_size > 0, name
    with np.load(out / "robots.npz") as z:
        assert z["A"].dtype == np.float64 and z["A"].shape == (5,)


@pytest.mark.parametrize("argv, msg", [
    (["--robots", "0"], "--robots = 0: must be an integer >= 1"),
    (["--spread", "A=5%,Q=1%"], "unknown parameter 'Q'"),
    (["--from-fit", "/nonexistent/fit.json"], "no such file"),
    (["--dt", "-1"], "--dt = -1.0: must be finite and > 0"),
    (["--duration", "1e-5"], "at least one step"),
    (["--cpu-devices", "0"], "--cpu-devices = 0: must be an integer >= 1"),
])
def test_cli_bad_input_messages(tmp_path, capsys, argv, msg):
    rc = main(["montecarlo", "--out", str(tmp_path / "x"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and msg in err and len(err.strip().splitlines()) == 1, err


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["montecarlo", "--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0 and "--from-fit" in out and "A=5%,B=10%" in out


def test_cli_splits_the_host_into_cpu_devices(tmp_path):
    # a fresh process: one CPU device per --cpu-devices (default: per core), the batch split
    env = dict(os.environ, XLA_FLAGS=run_xla_flags(), JAX_PLATFORMS="cpu")  # no device count
    argv = [sys.executable, "-c", "import sys; from mecanum_jax.cli import main; sys.exit(main())",
            "montecarlo", "--robots", "6", "--duration", "0.01", "--dt", "1e-3", "--no-plots",
            "--no-progress", "--cpu-devices", "3", "--out", str(tmp_path / "mc")]
    out = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "devices: 3 x cpu" in out.stdout, out.stdout


@pytest.mark.slow  # about 10 s: two 10 s studies, each compiled
def test_example_script_runs():
    out = subprocess.run([sys.executable, "examples/montecarlo_study.py", "50"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300, check=True).stdout
    closed = float(re.search(r"closed loop: final position error median ([0-9.e+-]+)", out).group(1))
    opened = float(re.search(r"open loop\s*: final position error median ([0-9.e+-]+)", out).group(1))
    assert closed < 1e-3 < 0.05 < opened


def test_fit_sampler_drops_nuisance_and_takes_geometry(tmp_path):
    fit = {"geometry": {"R": 0.04, "r": 0.01, "sx": 0.1, "sy": 0.15},
           "params": {"A": {"value": 1.2e-3, "identified": True},
                      "kt": {"value": 0.9, "identified": True}},
           "covariance": {"names": ["A", "kt"], "matrix": [[1e-10, 1e-6], [1e-6, 1e-2]]}}
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(fit))
    s = mc.FitSampler.from_json(str(path))
    assert s.names == ("A",) and math.isclose(s.chol[0][0], 1e-5, rel_tol=1e-9)
    assert float(s.nominal.R) == 0.04 and float(s.nominal.A) == 1.2e-3


def test_cli_geometry_from_values_and_a_calibration_file(tmp_path, capsys):
    """--geometry sets the study's nominal geometry (values or a calibrate result file), is part
    of the settings a resumed study checks, and contradicts --from-fit."""
    import json

    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"kind": "calibration", "params": {"k": {"value": 0.055}},
                                 "geometry": {"R": 0.04, "r": 0.015, "sx": 0.1, "sy": 0.16}}))
    for i, g in enumerate(("R=0.04,r=0.015,sx=0.1,sy=0.16", str(calib))):
        out = tmp_path / f"mc{i}"
        rc = main(["montecarlo", "--robots", "5", "--duration", "0.3", "--dt", "2e-3", "--no-plots",
                   "--geometry", g, "--out", str(out)])  # the CLI study of test_montecarlo_reliability.py
        assert rc == 0, capsys.readouterr()
        assert json.loads((out / "study.json").read_text())["config"]["nominal"]["R"] == 0.04
    capsys.readouterr()
    rc = main(["montecarlo", "--robots", "5", "--duration", "0.3", "--dt", "2e-3", "--no-plots",
               "--geometry", "R=0.05,r=0.015,sx=0.1,sy=0.16", "--out", str(tmp_path / "mc0")])
    err = capsys.readouterr().err
    assert rc == 2 and "different study" in err and "nominal" in err, err
    rc = main(["montecarlo", "--geometry", str(calib), "--from-fit", str(calib), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "drop --geometry" in err and len(err.strip().splitlines()) == 1, err
