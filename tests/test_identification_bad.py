"""Bad inputs to ``identify`` / ``identification.fit``: each test is one class of defect.

1. outputs that would destroy an input or an earlier result; 3. numbers that make no sense;
4. bad data that would get a confident fit (velocity units, an override contradicting the
metadata, a log given twice, one bad effort channel); 7. options that overlap or contradict.
Fast tests check the boundary (nothing is fitted); the few end-to-end fits are short logs.
"""

import contextlib
import dataclasses
import json
import math
import pathlib
import resource
import signal
import warnings

import numpy as np
import pytest
from helpers import NOISY
from hypothesis import given, settings
from hypothesis import strategies as st

import identification as idf
from mecanum_jax import DataError, OptionError
from mecanum_jax.cli import main

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"
SAMPLE = DATA / "turn_rolling.mcap"
SCALE_RTOL = 0.05  # per-wheel effort scale of a noisy 10 s log, from the true parameters


def _cli(argv, capsys):
    """Exit status and stderr of ``mecanum-jax identify ...`` (argparse errors included)."""
    try:
        rc = main(["identify", *map(str, argv)])
    except SystemExit as e:
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if "error" in ln]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# 1. outputs ------------------------------------------------------------------------------


def test_json_that_is_the_input_is_refused(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    log.write_bytes(SAMPLE.read_bytes())
    before = log.read_bytes()
    rc, _, err = _cli([log, "--json", log, "--no-progress"], capsys)
    assert rc == 2 and "also an input" in _one_error_line(err)
    assert log.read_bytes() == before
    rc, _, err = _cli([log, "--json", tmp_path / "a.json", "--plot", tmp_path / "a.json"], capsys)
    assert rc == 2 and "--plot is also --json" in err
    rc, _, err = _cli([log, "--json", tmp_path / "missing" / "fit.json"], capsys)
    assert rc == 2 and "does not exist" in err
    rc, _, err = _cli([log, "--plot", tmp_path / "fit.xyz"], capsys)
    assert rc == 2 and ".png" in _one_error_line(err)


@contextlib.contextmanager
def _file_size_limit(nbytes):
    """``ulimit -f``: a write past ``nbytes`` fails with EFBIG (SIGXFSZ ignored), then restored."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, handler)


@pytest.fixture(scope="module")
def half_sample(tmp_path_factory):
    """The sample log's first 10 s (20 windows of 0.5 s): the quick CLI fits below run on it;
    the chunk of 20 windows it compiles is the one the full sample log's fits reuse (two chunks)."""
    from _logs_util import write_joint_log

    from mecanum_jax.logs import read_log

    lg = read_log(SAMPLE)
    n = len(lg.t) // 2
    path = tmp_path_factory.mktemp("half") / "half.mcap"
    write_joint_log(path, n=n, dt=lg.dt, phi=lg.phi[:n], dphi=lg.dphi[:n], tau=lg.tau[:n],
                    metadata=lg.metadata)
    return path


def test_full_disk_keeps_the_earlier_output(half_sample, tmp_path, capsys):
    """Under ``ulimit -f 1`` the write fails: the earlier good file stays intact and no
    temporary file is left beside it. In this process: a first run without the limit compiles
    the fit and draws a figure, so that under the limit nothing but the outputs is written (no
    entry of the run's compilation cache, no font cache)."""
    fit = [half_sample, "--no-progress", "--window", "0.5", "--max-iter", "2"]
    rc, _, err = _cli([*fit, "--json", tmp_path / "warm.json", "--plot", tmp_path / "warm.png"], capsys)
    assert rc == 0, err
    good = json.dumps({"kind": "fit", "params": {}, "note": "an earlier good result"})
    for flag, name in {"--json": "fit.json", "--plot": "fit.png"}.items():
        folder = tmp_path / flag[2:]
        folder.mkdir()
        (folder / name).write_text(good)
        with _file_size_limit(1024):
            rc, _, err = _cli([*fit, flag, folder / name], capsys)
        assert (folder / name).read_text() == good, err
        assert sorted(p.name for p in folder.iterdir()) == [name]
        assert rc == 2 and "Traceback" not in err and name in _one_error_line(err), err


# 3. numbers that make no sense ------------------------------------------------------------


@pytest.mark.parametrize("argv, value", [
    (["--sharpness", "0"], "0"), (["--sharpness", "-10"], "-10"), (["--smoothing", "nan"], "nan"),
    (["--window", "inf"], "inf"), (["--window", "nan"], "nan"), (["--window", "0"], "0"),
    (["--mass", "nan"], "nan"), (["--fix", "C=nan"], "nan"), (["--fix", "C=-1"], "-1"),
    (["--kt-start", "0"], "0"), (["--max-iter", "0"], "0"),
    (["--effort", "current", "--kt", "0"], "0"), (["--effort", "current", "--kt", "-2"], "-2"),
    (["--effort", "current", "--kt", "nan"], "nan"),
])
def test_nonsense_numbers_are_one_line_errors(argv, value, capsys):
    rc, _, err = _cli([SAMPLE, *argv], capsys)
    line = _one_error_line(err)
    assert rc == 2 and value in line, line


@pytest.mark.parametrize("kwargs, name", [
    (dict(window=math.inf), "window"), (dict(window=math.nan), "window"),
    (dict(smoothing=0.0), "smoothing"), (dict(smoothing=-10.0), "smoothing"),
    (dict(smoothing="sign"), "smoothing"), (dict(max_iter=0), "max_iter"),
    (dict(max_iter=2.5), "max_iter"), (dict(rtol=math.nan), "rtol"), (dict(g=0.0), "g"),
    (dict(mass=math.nan), "mass"), (dict(mass=-3.0), "mass"),
    (dict(fix={"C": math.nan}), "fix['C']"), (dict(init={"A": -1e-3}), "init['A']"),
])
def test_fit_refuses_nonsense_at_its_boundary(kwargs, name):
    log = idf.synthetic_log(duration=2.0, seed=1)
    with pytest.raises(OptionError, match=r"^" + name.replace("[", r"\[").replace("]", r"\]") + " = "):
        idf.fit(log, **kwargs)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(allow_nan=True, allow_infinity=True))
def test_property_window_and_smoothing_checked(x):
    """Any float: accepted exactly when finite and > 0, else an OptionError naming it."""
    for name in ("window", "smoothing", "rtol"):
        opts = idf.FitOptions(**{name: x})
        if math.isfinite(x) and x > 0:
            assert opts.checked() is opts
        else:
            with pytest.raises(OptionError, match=f"^{name} = "):
                opts.checked()


def test_sharpness_is_a_deprecated_alias(capsys):
    from identification._options import options_from

    with pytest.warns(DeprecationWarning, match="smoothing"):
        assert options_from(None, {"sharpness": 12.0}).smoothing == 12.0
    with warnings.catch_warnings(), pytest.raises(OptionError, match="give only smoothing"):
        warnings.simplefilter("ignore", DeprecationWarning)
        options_from(None, {"sharpness": 12.0, "smoothing": 10.0})
    with pytest.raises(TypeError, match="sharpnes"):
        options_from(None, {"sharpnes": 1.0})


# 7. options that overlap ------------------------------------------------------------------


@pytest.mark.parametrize("argv, drop", [
    (["--mass", "3.6", "--fix", "A=1e-3"], "drop one"),
    (["--fix", "kt=0.05", "--kt-start", "0.08"], "drop one"),
    (["--effort", "current", "--kt", "0.08", "--kt-start", "0.05"], "drop one"),
    (["--effort", "current", "--kt", "0.08", "--fix", "kt=0.05"], "drop one"),
    (["--effort", "torque", "--kt", "0.08"], "drop --kt"),
    (["--kt-start", "0.08"], "drop --kt-start"),  # the sample log's effort is a torque
])
def test_contradicting_options_say_which_to_drop(argv, drop, capsys):
    rc, _, err = _cli([SAMPLE, "--no-progress", *argv], capsys)
    assert rc == 2 and drop in _one_error_line(err)


def test_fix_f_and_A_in_any_order():
    log = idf.synthetic_log(duration=2.0, seed=1)
    t = log.truth
    fast = dict(window=0.5, max_iter=1, continuation=False)
    a = idf.fit(log, fix={"f": t["f"], "A": t["A"]}, **fast)
    b = idf.fit(log, fix={"A": t["A"], "f": t["f"]}, **fast)
    for r in (a, b):
        assert r.params["A"].fixed and r.params["f"].fixed
        assert r.params["f"].value == pytest.approx(t["f"], rel=1e-12)
    with pytest.raises(OptionError, match="drop"):
        idf.fit(log, mass=3.6, fix={"A": t["A"]})


KT = 0.08  # N m / A: the current log's torque constant


@pytest.fixture(scope="module")
def current_log(tmp_path_factory):
    """The sample log with its effort written as motor current ``tau / KT`` (the metadata saying
    so): the fits of it have the sample log's shapes (one compiled fit for this file's CLI runs)."""
    from _logs_util import write_joint_log

    from mecanum_jax.logs import read_log

    lg = read_log(SAMPLE)
    meta = {name: dict(rec) for name, rec in lg.metadata.items()}
    meta["robot"]["effort"] = "current"
    meta["simulation"]["kt"] = repr(KT)
    path = tmp_path_factory.mktemp("current") / "current.mcap"
    write_joint_log(path, n=len(lg.t), dt=lg.dt, phi=lg.phi, dphi=lg.dphi, tau=lg.tau / KT, metadata=meta)
    return path


def test_kt_is_the_conversion_and_kt_start_the_start(current_log, tmp_path, capsys):
    """``--kt K`` converts the current with a known K (held fixed); ``--kt-start`` starts a
    fitted one."""
    out = tmp_path / "fit.json"
    rc, text, err = _cli([current_log, "--effort", "current", "--kt", KT, "--window", "0.5",
                          "--no-progress", "--json", out], capsys)
    assert rc == 0, err
    d = json.loads(out.read_text())
    assert d["params"]["kt"]["fixed"] and d["params"]["kt"]["value"] == pytest.approx(KT)
    assert d["params"]["A"]["value"] == pytest.approx(d["fit"]["truth"]["A"], rel=0.01)


# 4. bad data ------------------------------------------------------------------------------


def test_velocity_in_rpm_is_refused(tmp_path, capsys):
    """A velocity field in rpm (9.55 x rad/s): refused, naming the velocity, instead of A, B, C
    9.5x off and "identified"."""
    from _logs_util import write_joint_log

    from mecanum_jax.logs import read_log

    lg = read_log(SAMPLE)
    rpm = tmp_path / "rpm.mcap"
    write_joint_log(rpm, n=len(lg.t), dt=lg.dt, phi=lg.phi, dphi=lg.dphi * 60 / (2 * np.pi),
                    tau=lg.tau, metadata=lg.metadata)
    rc, _, err = _cli([rpm, "--no-progress", "--window", "0.5"], capsys)
    assert rc == 2 and "velocity" in _one_error_line(err)


def test_torque_override_of_a_current_log_is_unreliable(current_log, capsys):
    """``--effort torque`` on a log whose metadata says current: the verdict names both."""
    rc, text, err = _cli([current_log, "--effort", "torque", "--window", "0.5", "--no-progress"], capsys)
    assert rc == 0, err
    line = next(ln for ln in text.splitlines() if ln.startswith("verdict: UNRELIABLE"))
    assert "torque" in line and "current" in line


def test_the_same_log_twice_is_refused():
    log = idf.synthetic_log(duration=2.0, seed=1)
    copy = dataclasses.replace(log, source="copy")
    with pytest.raises(DataError, match="same data"):
        idf.fit([log, copy])


@pytest.fixture(scope="module")
def noisy_log():
    return idf.synthetic_log(duration=10.0, model="paper", sensor=NOISY, seed=31)


def _channel(log, change):
    tau = log.tau.copy()
    change(tau)
    return dataclasses.replace(log, tau=tau)


CHANNELS = {  # wheel 1's effort channel broken three ways, and the phrase that names it
    "flipped": (lambda tau: tau.__setitem__((slice(None), 0), -tau[:, 0]), "wheel 1's effort sign is flipped"),
    "dead": (lambda tau: tau.__setitem__((slice(None), 0), 0.0), "wheel 1's effort channel is dead"),
    "mis-scaled": (lambda tau: tau.__setitem__((slice(None), 0), 2 * tau[:, 0]), "wheel 1's effort is mis-scaled"),
}


@pytest.mark.parametrize("case", list(CHANNELS))
def test_diagnosis_names_the_bad_channel(noisy_log, case):
    """Per-wheel effort scales fitted on the inverse dynamics (no simulation fit)."""
    from identification import _data, _diagnosis

    change, phrase = CHANNELS[case]
    d = _data.validate_log(_channel(noisy_log, change))
    diag = _diagnosis.effort_channels([d], "paper", 10.0, dict(noisy_log.truth, kt=1.0))
    assert diag.residual_ratio < _diagnosis.EXPLAINS
    assert [f for f in diag.findings if phrase in f] and len(diag.findings) == 1, diag.findings
    expect = {"flipped": -1.0, "mis-scaled": 0.5}.get(case)
    if expect is not None:
        assert diag.scale[0] == pytest.approx(expect, rel=SCALE_RTOL)
    assert np.allclose(diag.scale[1:], 1.0, rtol=SCALE_RTOL)


def test_diagnosis_of_a_good_log_and_of_a_model_misfit(noisy_log):
    from identification import _data, _diagnosis

    d = _data.validate_log(noisy_log)
    assert _diagnosis.effort_channels([d], "paper", 10.0, dict(noisy_log.truth)).findings == []
    # 20 s: the simulation of test_identification.py's rolling log (compiled once per process)
    rolling = idf.synthetic_log(duration=20.0, model="rolling", sensor=NOISY, seed=32)
    d = _data.validate_log(rolling)
    assert _diagnosis.effort_channels([d], "paper", 10.0, dict(rolling.truth)).findings == []


def test_verdict_blames_the_channel_not_the_model():
    from identification import _verdict

    est = {n: idf.Estimate(1.0, 0.1, [0.8, 1.2], True, rel_std=0.1)
           for n in ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")}
    lines = _verdict.verdict(est, {}, "paper", True, 50.0, ["wheel 2's effort sign is flipped"], [])
    assert "wheel 2's effort sign is flipped" in lines[-1] and "model does not" not in lines[-1]
    lines = _verdict.verdict(est, {}, "paper", True, 50.0, [], ["log: read as torque, metadata says current"])
    assert lines[0].startswith("UNRELIABLE") and "does not describe this log" in lines[-1]


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CHANNELS))
def test_fit_of_a_bad_channel_names_it(noisy_log, case):
    change, phrase = CHANNELS[case]
    r = idf.fit(_channel(noisy_log, change), max_iter=20)
    assert r.misfit
    misfit = next(v for v in r.verdict if v.startswith("MISFIT"))
    assert phrase in misfit and "does not describe this log" not in misfit, misfit


# the optax update compiles once per fit structure -----------------------------------------


def test_optax_update_traced_once_per_structure():
    from identification import _solver

    logs = [idf.synthetic_log(duration=2.0, seed=s) for s in (41, 42)]
    opts = idf.FitOptions(method="adam", max_iter=3, window=0.5)
    n0 = _solver.TRACES["optax"]
    idf.fit(logs[0], opts)  # three continuation stages (three sharpnesses): one trace at most
    n = _solver.TRACES["optax"]
    assert n - n0 <= 1
    idf.fit(logs[1], opts)  # same structure and shapes: none
    assert _solver.TRACES["optax"] == n


def test_duplicates_in_fleet_mode_are_a_warning():
    from identification._checks import check_logs

    log = idf.synthetic_log(duration=2.0, seed=1)
    check = check_logs([log, dataclasses.replace(log, source="copy")], per_log=True)
    assert any("same data" in w for w in check.warnings)


def test_deprecated_sharpness_and_geometry_from_a_result_file(half_sample, tmp_path, capsys):
    """``--sharpness`` still works (with a notice); ``--geometry`` takes a result JSON."""
    from mecanum_jax.logs import read_log

    geo = tmp_path / "calib.json"
    geo.write_text(json.dumps({"kind": "calibration", "params": {},
                               "geometry": read_log(SAMPLE).geometry}))
    out = tmp_path / "fit.json"
    rc, text, err = _cli([half_sample, "--sharpness", "10", "--geometry", geo, "--window", "0.5",
                          "--max-iter", "2", "--no-progress", "--json", out], capsys)
    assert rc == 0, err
    assert "--sharpness is deprecated; use --smoothing" in err
    assert json.loads(out.read_text())["fit"]["smoothing"] == 10.0
