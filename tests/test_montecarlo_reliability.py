"""Monte Carlo studies that cannot mix, outputs that cannot destroy data, options that are
checked, and statistics over every robot. Each test but the chunk-size one fails on the code as
it was before these checks (c89025b)."""

import json
import pathlib
import re
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax import montecarlo as mc
from mecanum_jax.cli import main
from mecanum_jax.montecarlo import _engine, _study

P = mj.ModelParams.paper()
SHORT = dict(duration=0.3, dt=2e-3, reference=mc.Line(t_r=0.1, t_h=0.2), n_boot=20)
# the studies run 5 robots at a time where the count is not the point, as in test_montecarlo.py
# (one xdist group): one compiled study program for most tests of both files
CLI = ["montecarlo", "--robots", "5", "--duration", "0.3", "--dt", "2e-3", "--no-plots", "--no-progress"]


def _spread():
    return mc.parse_spread("A=10%,B=10%,C=10%,f=30%", P)


def _chunks(out):
    return sorted((pathlib.Path(out) / "chunks").glob("chunk_*.npz"))


# ------------------------------------------------------------------ class 2: studies cannot mix
def test_chunks_of_another_study_are_refused_also_without_study_json(tmp_path):
    out = tmp_path / "study"
    mc.run_study(10, _spread(), chunk_size=5, out=str(out), **SHORT)
    (out / "study.json").unlink()
    with pytest.raises(mj.OptionError, match=r"chunk_00000.npz was computed with other settings"):
        mc.run_study(10, _spread(), chunk_size=5, seed=1, out=str(out), **SHORT)
    with pytest.raises(mj.OptionError, match=r"holds a different study \(settings differ: seed\)"):
        mc.run_study(10, _spread(), chunk_size=5, out=str(out), **SHORT)  # writes study.json again
        mc.run_study(10, _spread(), chunk_size=5, seed=1, out=str(out), **SHORT)


def test_a_truncated_chunk_is_recomputed_with_a_warning(tmp_path):
    out = tmp_path / "study"
    full = mc.run_study(10, _spread(), chunk_size=5, out=str(out), **SHORT)
    first = _chunks(out)[0]
    first.write_bytes(first.read_bytes()[:100])  # a killed copy, a full disk
    with pytest.warns(mc.StudyWarning, match="chunk_00000.npz is corrupt.*recomputing it"):
        again = mc.run_study(10, _spread(), chunk_size=5, out=str(out), **SHORT)
    for k in full.robots:
        np.testing.assert_array_equal(again.robots[k], full.robots[k], err_msg=k)
    with np.load(first) as z:  # and written back whole
        assert len(z["robot"]) == 5


def test_the_device_count_is_part_of_the_settings(tmp_path, monkeypatch):
    out = tmp_path / "study"
    mc.run_study(5, _spread(), out=str(out), **SHORT)
    assert json.loads((out / "study.json").read_text())["config"]["devices"].endswith("x cpu")
    monkeypatch.setattr(_study, "_devices", lambda: "64 x cpu")
    with pytest.raises(mj.OptionError, match="settings differ: devices"):
        mc.run_study(5, _spread(), out=str(out), **SHORT)


def test_chunk_size_does_not_change_a_robot_bitwise():
    # the README's statement: per-robot results do not depend on the chunk size (bitwise); chunks
    # of 5 (the file's one batch shape) and of 2, the last chunk of each padded
    a = mc.run_study(7, _spread(), chunk_size=5, **SHORT)
    b = mc.run_study(7, _spread(), chunk_size=2, **SHORT)
    for k in a.robots:
        np.testing.assert_array_equal(a.robots[k], b.robots[k], err_msg=k)


# ------------------------------------------------------------------ class 1: outputs
def test_empty_out_is_refused_before_computing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    real = mc.run_study
    monkeypatch.setattr(mc, "run_study", lambda *a, **k: pytest.fail("computed before checking --out"))
    assert main([*CLI, "--out", ""]) == 2
    err = capsys.readouterr().err
    assert "empty path" in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(mc, "run_study", real)
    with pytest.raises(mj.OutputError, match="empty path"):
        mc.run_study(2, _spread(), out="", **SHORT)


def test_out_that_is_the_fit_or_under_a_file_is_refused(tmp_path, capsys):
    fit = tmp_path / "fit.json"
    fit.write_text("{}")
    assert main([*CLI, "--out", str(fit / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert fit.read_text() == "{}"


def test_outputs_are_written_atomically(tmp_path, monkeypatch):
    out = tmp_path / "study"
    mc.run_study(5, _spread(), out=str(out), **SHORT)
    before = (out / "robots.npz").read_bytes()
    real = np.savez_compressed

    def full_disk(fh, **arrays):
        if "status" in arrays and "settings_hash" not in arrays:  # robots.npz
            fh.write(b"PK\x03\x04 half a file")
            raise OSError(28, "No space left on device")
        return real(fh, **arrays)

    monkeypatch.setattr(np, "savez_compressed", full_disk)
    with pytest.raises(OSError, match="No space left"):
        mc.run_study(5, _spread(), out=str(out), **SHORT)
    assert (out / "robots.npz").read_bytes() == before
    assert not [p for p in out.rglob("*") if p.name.endswith(".part")]


# ------------------------------------------------------------------ class 3: numbers
@pytest.mark.parametrize("argv, msg", [
    (["--kp", "nan"], "--kp = nan: must be finite and in [0, inf]"),
    (["--kd", "-1"], "--kd = -1.0: must be finite and in [0, inf]"),
    (["--turn", "nan"], "--turn = nan: must be finite"),
    (["--size", "inf"], "--size = inf: must be finite and > 0"),
    (["--tau-max", "nan"], "--tau-max = nan: must be > 0"),
    (["--tau-max", "0"], "--tau-max = 0.0: must be > 0"),
    (["--duration", "inf"], "--duration = inf: must be finite and > 0"),
    (["--seed", "123456789012345678901"], "--seed = 123456789012345678901: must be an integer >= 0 and <= 4294967295"),
    (["--chunk-size", "0"], "--chunk-size = 0: must be an integer >= 1"),
])
def test_cli_numbers_are_checked(tmp_path, capsys, argv, msg):
    rc = main([*CLI, "--out", str(tmp_path / "mc"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and msg in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "mc").exists()


@pytest.mark.parametrize("kw, msg", [
    (lambda: dict(controller=mc.ComputedTorque(None, None, kp=float("nan"))), "kp = nan"),
    (lambda: dict(controller=mc.ComputedTorque(None, None, tau_max=0.0)), "tau_max = 0.0"),
    (lambda: dict(duration=float("inf")), "duration = inf"),
    (lambda: dict(dt=0.0), "dt = 0.0"),
    (lambda: dict(seed=-1), "seed = -1"),
    (lambda: dict(chunk_size=2.5), "chunk_size = 2.5"),
    (lambda: dict(plant=mc.Plant(max_wheel_rate=float("nan"))), "max_wheel_rate = nan"),
])
def test_run_study_checks_its_arguments(kw, msg):
    with pytest.raises(mj.OptionError, match=re.escape(msg)):
        mc.run_study(2, _spread(), **(SHORT | kw()))


# ------------------------------------------------------------------ class 7: contradictions
def test_from_fit_with_spread_says_which_to_drop(tmp_path, capsys):
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"params": {"A": {"value": 1e-3}}, "covariance": {"names": ["A"], "matrix": [[1e-10]]}}))
    rc = main([*CLI, "--out", str(tmp_path / "mc"), "--from-fit", str(fit), "--spread", "A=5%"])
    err = capsys.readouterr().err
    assert rc == 2 and "--spread" in err and "--from-fit" in err and "drop one" in err, err


# ------------------------------------------------------------------ statistics over every robot
def test_saturated_robots_are_counted_and_the_table_says_what_was_left_out(tmp_path, capsys):
    r = mc.run_study(5, _spread(), controller=mc.ComputedTorque(None, None, tau_max=1e-3), **SHORT)
    assert np.all(r.robots["status"] == mc.LIMIT)
    s = r.summary["path_deviation"]
    assert s["n"] == 5 and s["n_by_status"] == {"torque_limit": 5} and np.isfinite(s["q50"][0])
    assert main([*CLI, "--out", str(tmp_path / "mc"), "--tau-max", "1e-3"]) == 0
    text = capsys.readouterr().out
    assert re.search(r"path_deviation \[m\]\s+5\s+5\s", text), text
    assert "statistics over every robot" in text and "nan" not in text


def test_diverged_and_invalid_draws_are_left_out_and_said_so():
    wide = mc.ParamSampler(P, {"A": mc.Normal(float(P.A), 2 * float(P.A))})
    r = mc.run_study(30, wide, chunk_size=5, **SHORT)
    bad = r.robots["status"] == mc.INVALID
    assert bad.any() and (~bad).any()
    assert r.summary["path_deviation"]["n"] == int((~bad).sum())
    assert r.summary["excluded"] == {"invalid_params": int(bad.sum())}
    from mecanum_jax.cli._montecarlo import format_table

    assert f"left out of the statistics: invalid_params: {int(bad.sum())}" in format_table(r.summary)


def test_a_study_with_no_valid_robot_says_so_in_one_line():
    r = mc.run_study(5, _spread(), plant=mc.Plant(max_wheel_rate=1e-3), **SHORT)
    from mecanum_jax.cli._montecarlo import format_table

    text = format_table(r.summary)
    assert text == "no valid robot: all 5 robots were left out (diverged: 5)"


# ------------------------------------------------------------------ the keywords of the previous release
def test_run_study_old_keywords_warn_and_mean_the_same():
    new = mc.run_study(3, _spread(), controller=mc.ComputedTorque(None, None, kp=8.0, kd=40.0, tau_max=0.5,
                                                                   feedback=True),
                       plant=mc.Plant(model="rolling"), save=mc.SavePaths(2), **SHORT)
    with pytest.warns(DeprecationWarning, match=r"run_study\(.*kp=.*\) is deprecated"):
        old = mc.run_study(3, _spread(), kp=8.0, kd=40.0, tau_max=0.5, feedback=True, plant_model="rolling",
                           n_paths=2, **SHORT)
    for k in new.robots:
        np.testing.assert_array_equal(old.robots[k], new.robots[k], err_msg=k)
    np.testing.assert_array_equal(old.paths, new.paths)


def test_long_rollouts_evaluate_the_reference_per_stage_with_the_same_result(monkeypatch):
    ref = mc.FigureEight(size=0.5, turn=0.5, t_r=0.05, t_h=0.15)
    ctrl = mc.ComputedTorque(P, ref, tau_max=0.2)
    s0 = mc.reference_state(P, ref)
    pb = P.replace(A=P.A * jnp.linspace(0.8, 1.2, 5))
    outs = (mc.PEAK_TORQUE, mc.position_error(ref))
    table = mc.rollout(pb, s0, ctrl, 2e-3, 100, summaries=outs)
    monkeypatch.setattr(_engine, "MAX_TABLE_ROWS", 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stage = mc.rollout(pb, s0, ctrl, 2e-3, 100, summaries=outs)
    np.testing.assert_allclose(stage.final.x_S, table.final.x_S, rtol=1e-14)
    # atol: the nominal robot stays on the path to round-off (1e-11 m), which another compilation
    # of the same arithmetic (tests/conftest.py's XLA flags) changes by 1e-18 m
    np.testing.assert_allclose(stage.summaries["path_deviation"], table.summaries["path_deviation"], rtol=1e-12,
                               atol=1e-15)
