"""Bad inputs to the core and to the command's top level: each gives one clear error, by type.

Classes of ``README``'s error rules checked here (each test fails on the code before these
checks: a silently wrong answer, a traceback, or the wrong exit status):

* numbers that make no sense, in the API (``simulate``, ``simulate_platform``, ``step``,
  ``State.from_body``, ``ModelParams.checked``, ``PhysicalParams.checked``, ``multisine``) and
  in the ``paper`` command's options: an :class:`~mecanum_jax.OptionError` naming the value;
* outputs of ``paper``: ``--out`` checked before computing, the figure written atomically
  (an earlier file survives an error or Ctrl-C, no temporary is left);
* messages of the top level: a ``MecanumError`` or ``OSError`` is one line with exit 2, any
  other exception is a bug (one line, exit 1, ``--debug`` shows the traceback), SIGTERM unwinds
  as Ctrl-C does (temporaries removed, exit 143).

Traced values are not checked: ``tests/test_transforms.py`` checks that jit, vmap and grad
through the checked entry points still work and do not retrace.
"""

import dataclasses
import os
import pathlib
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import matplotlib.figure
import pytest
from helpers import failing_run

import mecanum_jax as mj
from mecanum_jax import cli
from mecanum_jax.cli import _paper

NAN, INF = float("nan"), float("inf")
CHEAP = ["paper", "--duration", "0.2", "--t-r", "0.05", "--t-h", "0.1", "--dt", "0.01", "--hold", "zoh"]


@pytest.fixture
def p():
    return mj.ModelParams.paper()


def _simulate(p, **changes):
    kw = dict(p=p, state0=mj.State.zeros(), tau=jnp.zeros(4), dt=1e-3, n_steps=10)
    kw.update(changes)
    return mj.simulate(kw.pop("p"), kw.pop("state0"), kw.pop("tau"), kw.pop("dt"), kw.pop("n_steps"), **kw)


# --- numbers that make no sense, in the API -----------------------------------------------------

@pytest.mark.parametrize(("change", "message"), [
    (dict(dt=0.0), r"^dt = 0.0: must be finite and > 0$"),
    (dict(dt=NAN), r"^dt = nan: must be finite and > 0$"),
    (dict(dt=-1e-3), r"^dt = -0.001: must be finite and > 0$"),
    (dict(dt=jnp.ones(2) * 1e-3), r"^dt = <array of shape \(2,\)>: must have shape \(\)$"),
    (dict(n_steps=2.5), r"^n_steps = 2.5: must be a whole number >= 1$"),
    (dict(n_steps=0), r"^n_steps = 0: must be an integer >= 1$"),
    (dict(n_steps=10, save_every=2.5), r"^save_every = 2.5: must be a whole number >= 1$"),
    (dict(tau=jnp.zeros((5, 4)), n_steps=10), r"^n_steps = 10: must be <= 5: 5 samples at sample_dt = 0.001 s"),
    (dict(tau=jnp.zeros((6, 4)), n_steps=6, hold="linear"), r"^n_steps = 6: must be <= 5: .* hold='linear'"),
    (dict(tau=jnp.zeros((10, 4)), sample_dt=-1e-3), r"^sample_dt = -0.001: must be finite and > 0$"),
    (dict(tau=jnp.full(4, NAN)), r"^tau = \[nan, nan, nan, nan\]: must be finite"),
    (dict(tau=jnp.zeros((10, 4)).at[3, 1].set(INF)), r"^tau = <array with 1 non-finite of 40>: must be finite"),
    (dict(tau=jnp.zeros(3)), r"^tau = <array of shape \(3,\)>: must be a callable, a \(4,\) array"),
    (dict(t0=INF), r"^t0 = inf: must be finite"),
    (dict(smoothing=0.0), r"^smoothing = 0.0: must be finite and > 0$"),
    (dict(smoothing=-10.0), r"^smoothing = -10.0: must be finite and > 0$"),
])
def test_simulate_refuses_nonsense_arguments(p, change, message):
    with pytest.raises(mj.OptionError, match=message):
        _simulate(p, **change)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("A", -1e-3, r"^p.A = -0.001: must be finite and > 0$"),
    ("C", 0.0, r"^p.C = 0.0: must be finite and > 0$"),
    ("B", NAN, r"^p.B = nan: must be finite and > 0$"),
    ("R", 0.0, r"^p.R = 0.0: must be finite and > 0$"),
    ("f", -0.001, r"^p.f = -0.001: must be finite and >= 0$"),
    ("f", jnp.full(3, 0.002), r"^p.f = <array of shape \(3,\)>: must have shape \(\) or \(4,\)$"),
    ("A", jnp.full(2, 1e-3), r"^p.A = <array of shape \(2,\)>: must have shape \(\)$"),
])
@pytest.mark.parametrize("entry", ["simulate", "simulate_platform", "step"])
def test_entry_points_refuse_bad_parameters(p, entry, field, value, message):
    q = p.replace(**{field: value})
    s0 = mj.State.zeros()
    with pytest.raises(mj.OptionError, match=message):
        if entry == "step":
            mj.step(q, s0, 0.0, 1e-3, jnp.zeros(4))
        else:
            getattr(mj, entry)(q, s0, jnp.zeros(4), 1e-3, 10)


@pytest.mark.parametrize(("state", "message"), [
    (mj.State(jnp.zeros(3), jnp.zeros(4), 0.0, 0.0, 0.0),
     r"^state0.phi = <array of shape \(3,\)>: must have shape \(4,\)$"),
    (mj.State(jnp.zeros(4), jnp.zeros(4), jnp.zeros(2), 0.0, 0.0), r"^state0.x_S = <array of shape \(2,\)>"),
    (mj.State(jnp.zeros(4), jnp.full(4, NAN), 0.0, 0.0, 0.0), r"^state0.dphi = \[nan, nan, nan, nan\]: must be finite"),
    ((jnp.zeros(4), jnp.zeros(4), 0.0, 0.0, 0.0), r"^state0 = <tuple>: must be a mecanum_jax.State$"),
])
def test_simulate_refuses_bad_states(p, state, message):
    with pytest.raises(mj.OptionError, match=message):
        _simulate(p, state0=state)


@pytest.mark.parametrize(("dt", "message"), [(0.0, r"^dt = 0.0"), (NAN, r"^dt = nan"), (-1.0, r"^dt = -1.0")])
def test_step_refuses_bad_dt(p, dt, message):
    with pytest.raises(mj.OptionError, match=message + ": must be finite and > 0$"):
        mj.step(p, mj.State.zeros(), 0.0, dt, jnp.zeros(4))


@pytest.mark.parametrize(("v_body", "message"), [
    (jnp.array([0.3, 0.0]), r"^v_body = <array of shape \(2,\)>: must have shape \(3,\)$"),
    (jnp.zeros((3, 3)), r"^v_body = <array of shape \(3, 3\)>: must have shape \(3,\)$"),
    (jnp.array([0.3, NAN, 0.0]), r"^v_body = .*: must be finite"),
])
def test_from_body_refuses_bad_velocities(p, v_body, message):
    with pytest.raises(mj.OptionError, match=message):
        mj.State.from_body(p, v_body)


def test_from_body_refuses_a_bad_pose(p):
    with pytest.raises(mj.OptionError, match=r"^beta = inf: must be finite"):
        mj.State.from_body(p, jnp.array([0.3, 0.0, 0.0]), beta=INF)


def test_checked_constructors_share_the_checks():
    good = dict(A=1e-3, B=2e-4, C=5e-4, f=0.002, R=0.035, r=0.015, sx=0.095, sy=0.158)
    with pytest.raises(mj.OptionError, match=r"^C = 0.0: must be finite and > 0$"):
        mj.ModelParams.checked(**{**good, "C": 0.0})
    with pytest.raises(mj.OptionError, match=r"^f = <array of shape \(2,\)>: must have shape \(\) or \(4,\)$"):
        mj.ModelParams.checked(**{**good, "f": [0.001, 0.002]})
    phys = dataclasses.asdict(mj.PhysicalParams.paper())
    assert mj.PhysicalParams.checked(**phys) == mj.PhysicalParams.paper()
    with pytest.raises(mj.OptionError, match=r"^m_p = -2.0: must be finite and > 0$"):
        mj.PhysicalParams.checked(**{**phys, "m_p": -2.0})


def test_option_errors_stay_value_errors(p):
    """Old ``except ValueError`` code keeps working: an OptionError is a ValueError."""
    with pytest.raises(ValueError):
        _simulate(p, dt=0.0)
    assert issubclass(mj.OptionError, ValueError) and issubclass(mj.OptionError, mj.MecanumError)


@pytest.mark.parametrize(("kw", "message"), [
    (dict(n_freqs=0), r"^n_freqs = 0: must be an integer >= 1$"),
    (dict(f_min=2.0, f_max=1.0), r"^f_max = 1.0: must be >= f_min \(2\)$"),
    (dict(amplitude=NAN), r"^amplitude = nan: must be finite and >= 0$"),
])
def test_multisine_refuses_nonsense(kw, message):
    import jax

    with pytest.raises(mj.OptionError, match=message):
        mj.multisine(jax.random.key(0), **kw)


@pytest.mark.parametrize(("kw", "message"), [
    (dict(duration=0.0), r"^duration = 0.0: must be finite and > 0$"),
    (dict(f1=INF), r"^f1 = inf: must be finite and >= 0$"),
])
def test_chirp_refuses_nonsense(kw, message):
    import jax

    with pytest.raises(mj.OptionError, match=message):
        mj.chirp(jax.random.key(0), **kw)


def test_check_param_grads_names_an_unknown_field():
    from mecanum_jax.testing import check_param_grads

    with pytest.raises(mj.OptionError, match=r"^fields = 'Q': must be one of 'A', 'B', 'C'"):
        check_param_grads(lambda q: q.A, mj.ModelParams.paper(), fields=["Q"])


# --- the paper command's options ----------------------------------------------------------------

@pytest.mark.parametrize(("argv", "message"), [
    (["--c", "0"], "--c = 0.0: must be finite and > 0"),
    (["--c", "-5"], "--c = -5.0: must be finite and > 0"),
    (["--alpha", "nan"], "--alpha = nan: must be finite"),
    (["--beta", "inf"], "--beta = inf: must be finite"),
    (["--dt", "nan"], "--dt = nan: must be finite and > 0"),
    (["--dt", "0"], "--dt = 0.0: must be finite and > 0"),
    (["--v-ust", "0"], "--v-ust = 0.0: must be finite and > 0"),
    (["--t-r", "inf"], "--t-r = inf: must be finite"),
    (["--t-h", "0.01"], "--t-h = 0.01: must be > --t-r (0.05 s)"),
    (["--duration", "inf"], "--duration = inf: must be finite and > 0"),
    (["--dt", "1e-9"], "--duration = 0.2: must be between --dt (1e-09 s) and 1,000,000 steps"),
])
def test_paper_options_are_checked_before_computing(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(mj, "section5_check", _must_not_run)
    out = tmp_path / "fig.png"
    assert cli.main([*CHEAP, "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mecanum-jax paper: error: {message}"] or (
        len(err) == 1 and err[0].startswith(f"mecanum-jax paper: error: {message}")), err
    assert not out.exists()


def _must_not_run(*args, **kwargs):
    raise AssertionError("computed although an option or the output was bad")


# --- outputs of paper ---------------------------------------------------------------------------

@pytest.mark.parametrize(("out", "message"), [
    ("missing/fig.png", "does not exist"),
    (".", "is a folder, not a file"),
    ("fig.xyz", "needs an extension that names a figure format"),
    ("", "error: --out: an empty path names no file"),
])
def test_paper_out_is_checked_before_computing(out, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(mj, "section5_check", _must_not_run)
    assert cli.main([*CHEAP, "--out", out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "missing").exists() and not (tmp_path / "fig.xyz").exists()


def _partial_savefig(exc):
    def savefig(self, fname, *args, **kwargs):
        if isinstance(fname, (str, os.PathLike)):
            with open(fname, "wb") as fh:
                fh.write(b"partial")
        else:
            fname.write(b"partial")
        raise exc

    return savefig


@pytest.mark.parametrize(("exc", "status"), [(OSError(28, "No space left on device"), 2), (KeyboardInterrupt(), 130)])
def test_paper_figure_is_written_atomically(exc, status, tmp_path, monkeypatch):
    out = tmp_path / "fig.png"
    out.write_bytes(b"an earlier figure")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", _partial_savefig(exc))
    assert cli.main([*CHEAP, "--out", str(out), "--overwrite"]) == status
    assert out.read_bytes() == b"an earlier figure"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["fig.png"]  # no temporary left


def test_paper_diverging_check_is_an_error_not_a_table(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert cli.main([*CHEAP, "--v-ust", "1e300", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the check diverged" in err[0], err
    assert not out.exists()


# --- messages of the top level ------------------------------------------------------------------

@pytest.mark.parametrize(("exc", "text"), [
    (KeyError("A"), "KeyError: 'A'; run with --debug for the traceback"),
    (RuntimeError("boom\nsecond line"), "RuntimeError: boom; run with --debug"),
    (ValueError("a plain ValueError is no user error"), "ValueError: a plain ValueError is no user error;"),
])
def test_top_level_reports_a_bug_as_a_bug(exc, text, monkeypatch, capsys):
    """Only a MecanumError or an OSError is the user's (tests/test_cli_paper.py checks those)."""
    monkeypatch.setattr(_paper, "run", failing_run(exc))
    assert cli.main(["paper"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mecanum-jax paper: internal error (a bug, please report it): {text}"] or (
        len(err) == 1 and err[0].startswith(f"mecanum-jax paper: internal error (a bug, please report it): {text}")
    ), err


_SIGTERM_SCRIPT = """
import os, pathlib, signal, sys, time
from mecanum_jax import cli
from mecanum_jax.cli import _paper
from mecanum_jax.internal import atomic_write

def run(args):
    with atomic_write(pathlib.Path(sys.argv[1]), "wb") as fh:
        fh.write(b"half a figure")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(30)  # SIGTERM arrives here
    return 0

_paper.run = run
raise SystemExit(cli.main(["paper"]))
"""


def test_sigterm_cleans_up_as_ctrl_c(tmp_path):
    out = tmp_path / "fig.png"
    env = {**os.environ, "PYTHONPATH": str(pathlib.Path(__file__).resolve().parents[1])}
    if os.environ.get("PYTHONPATH"):  # the tree under test, as the caller set it
        env["PYTHONPATH"] = os.environ["PYTHONPATH"]
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(_SIGTERM_SCRIPT), str(out)], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 143, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == "mecanum-jax paper: terminated"
    assert list(tmp_path.iterdir()) == []  # neither the figure nor its temporary
