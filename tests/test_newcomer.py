"""What a newcomer tripped over, one test per point; each fails on c8caf03.

* ``--help`` of every command: options in groups, each with a metavar, a default shown once;
* the fit summary names which residual/noise ratio decides the verdict (``make demo``);
* ``log-info`` gives one verdict per command (no leftover ``identification:`` line);
* logs may stand anywhere on the command line; a several-log option ends at an option or ``--``;
* ``fit``, ``choose_model`` and ``calibrate`` take paths, or say what they take (TypeError);
* ``write_log`` refuses times and sequence numbers the file cannot hold (OptionError);
* the heading is ``yaw`` in ``Log.odom`` as in ``Log.pose`` (``beta`` deprecated).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import re

import numpy as np
import pytest

from mecanum_jax import OptionError
from mecanum_jax.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
LOG = ROOT / "data" / "multisine_paper_noisy.mcap"
# with the identification tests in one xdist worker (tests/conftest.py): the fit of this log
# is test_identification_cli.py's, compiled there
pytestmark = pytest.mark.xdist_group("identification")
GROUPS = {"model", "fit", "validation", "simulation", "sensor realism", "path", "integration",
          "study", "design", "limits", "reading the log", "outputs"}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    from mecanum_jax.cli import _build_parser

    parser, _, _ = _build_parser([])
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _parse(argv: list[str]) -> argparse.Namespace:
    from mecanum_jax.cli import _build_parser

    parser, argv, _ = _build_parser(argv)
    return parser.parse_args(argv)


# --- --help -----------------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["paper", "simulate", "log-info", "identify", "montecarlo",
                                     "calibrate", "excite"])
def test_help_groups_options_with_metavars_and_one_default(command):
    p = _subparsers()[command]
    text = p.format_help()
    assert "(default: None)" not in text and "(default: True)" not in text
    assert "(default: False)" not in text and "(default: [])" not in text
    formatter = p._get_formatter()
    for group in p._action_groups:
        for a in group._group_actions:
            if isinstance(a, argparse._HelpAction) or not a.option_strings:
                continue
            flag = a.option_strings[0]
            assert group.title in GROUPS, f"{command} {flag} is in the group {group.title!r}"
            if a.nargs != 0:
                assert a.metavar or a.choices, f"{command} {flag} has no metavar"
            shown = formatter._expand_help(a) if a.help else ""
            assert shown.lower().count("default") <= 1, f"{command} {flag}: {shown!r}"
    if command in ("log-info", "identify", "calibrate"):  # the commands that read logs
        assert "reading the log:" in text
        assert re.search(r"--no-crc\s+skip CRC validation\n", text)  # a switch: no default shown


def test_help_shows_a_default_that_says_something():
    text = _subparsers()["identify"].format_help()
    assert re.search(r"--window SECONDS\s+shooting window \[s\] \(default: 1\.0\)", text)
    assert re.search(r"--max-iter N\s+iterations of the final stage \(default: 100\)", text)


# --- make demo: which ratio decides -------------------------------------------------------------

@pytest.fixture(scope="module")
def small_fit():
    """``make demo``'s fit, given the log as a path (not a Log), with few iterations."""
    import identification as idf

    return idf.fit(str(LOG), max_iter=2, continuation=False)


def test_the_summary_names_the_ratio_that_decides_the_verdict(small_fit):
    text = small_fit.summary()
    f = small_fit.fit
    decides = f"{f['residual_vs_expected']:.3g}"
    rate_only = f"{f['residual_vs_noise']:.3g}"
    assert f"residual / sensor noise {decides} (the verdict's figure" in text, text
    assert f"over the rate noise alone {rate_only})" in text
    verdict = next(v for v in small_fit.verdict if "sensor noise explains" in v)
    assert f"residuals {decides} x what the sensor noise explains (rate and effort noise" in verdict
    assert "residual/noise" not in text  # the old unnamed figure


# --- log-info: one verdict per command ----------------------------------------------------------

def test_log_info_gives_one_verdict_per_command(capsys):
    assert main(["log-info", str(LOG)]) == 0
    out = capsys.readouterr().out
    assert "identification:" not in out
    for cmd in ("identify", "calibrate", "simulate"):
        assert len(re.findall(rf"^{cmd}:\s+(yes|no) \(", out, re.M)) == 1, out


# --- logs anywhere on the line ------------------------------------------------------------------

def test_logs_may_stand_anywhere_on_the_line():
    a = _parse(["identify", "a.mcap", "--per-log", "b.mcap", "--window", "2", "c.mcap"])
    assert [str(p) for p in a.logs] == ["a.mcap", "b.mcap", "c.mcap"] and a.per_log and a.window == 2
    a = _parse(["log-info", "a.mcap", "--effort", "absent"])
    assert str(a.log) == "a.mcap" and a.effort == "absent"
    a = _parse(["calibrate", "a.mcap", "--validate", "v1.mcap", "v2.mcap", "--per-wheel", "b.mcap"])
    assert [str(p) for p in a.logs] == ["a.mcap", "b.mcap"]
    assert [str(p) for p in a.validate] == ["v1.mcap", "v2.mcap"] and a.per_wheel
    a = _parse(["calibrate", "--validate", "v1.mcap", "--", "a.mcap", "b.mcap"])
    assert [str(p) for p in a.logs] == ["a.mcap", "b.mcap"] and [str(p) for p in a.validate] == ["v1.mcap"]


def test_the_intermixed_parser_is_general():
    """Any subcommand's several-log option ends at the next option or ``--`` (the mechanism is
    the subcommands' parser class, not a per-command patch)."""
    from mecanum_jax.cli._help import Parser

    p = Parser(prog="x")
    p.add_argument("logs", nargs="+")
    p.add_argument("--validate", nargs="+", default=[])
    p.add_argument("--flag", action="store_true")
    a = p.parse_args(["a", "--validate", "h1", "h2", "--flag", "b"])
    assert a.logs == ["a", "b"] and a.validate == ["h1", "h2"] and a.flag
    a = p.parse_args(["--validate", "h1", "--", "a"])
    assert a.logs == ["a"] and a.validate == ["h1"]
    with pytest.raises(SystemExit):
        p.parse_args(["--validate", "h1"])  # no log left: an error, not a silent empty list


def test_unknown_options_are_still_refused(capsys):
    with pytest.raises(SystemExit) as e:
        _parse(["identify", "a.mcap", "--no-such-option"])
    assert e.value.code == 2 and "unrecognized arguments: --no-such-option" in capsys.readouterr().err


# --- logs as paths ------------------------------------------------------------------------------

def test_fit_takes_a_path(small_fit):
    assert small_fit.model == "paper" and small_fit.fit["logs"][0].endswith(LOG.name)


@pytest.mark.parametrize("bad", [42, [None], {"a": 1}, b"run.mcap", 2.5])
def test_functions_taking_logs_say_what_they_take(bad):
    import identification as idf

    for call in (lambda: idf.fit(bad), lambda: idf.choose_model(bad, None),
                 lambda: idf.calibrate(bad)):
        with pytest.raises(TypeError, match=r"must be a mecanum_jax\.logs\.Log .*a path to a log"):
            call()


def test_choose_model_reads_a_path():
    import identification as idf

    assert idf.choose_model(str(LOG), None)[0] == "paper"
    assert idf.choose_model([LOG], None)[0] == "paper"  # a list of os.PathLike


def test_calibrate_reads_a_path_as_the_command_does(monkeypatch):
    """A path is read with no effort and ground truth required, then calibrated."""
    import identification.calibration._fit as cfit

    seen = []

    class Reached(Exception):
        pass

    def prepare(lg, *args, **kwargs):
        seen.append(lg)
        raise Reached

    monkeypatch.setattr(cfit._data, "prepare", prepare)
    with pytest.raises(Reached):
        cfit.calibrate(str(LOG))
    assert seen[0].tau is None and seen[0].pose is not None and seen[0].source == str(LOG)


# --- write_log: integers that reach the writer --------------------------------------------------

@pytest.fixture(scope="module")
def traj():
    import mecanum_jax as mj

    n = 20
    t = np.arange(n) * 0.01
    z = np.zeros((n, 4))
    return mj.Trajectory(t=t, phi=z, dphi=z, ddphi=z, tau=z, x_S=t, y_S=0 * t, beta=0 * t,
                         v_world=np.zeros((n, 3)), v_body=np.zeros((n, 3)))


@pytest.mark.parametrize("start", [-1, 2**64, 2**63, 2**31 * 10**9])
def test_write_log_refuses_a_start_time_the_file_cannot_hold(tmp_path, traj, start):
    import mecanum_jax as mj
    from mecanum_jax.logs import write_log

    with pytest.raises(OptionError, match=r"start_ns = -?\d+: .*\[0, 2147483647999999999\] ns.*"
                                          r"unsigned 64-bit nanoseconds.*32-bit seconds"):
        write_log(tmp_path / "x.mcap", traj, mj.ModelParams.paper(), start_ns=start)
    assert not (tmp_path / "x.mcap").exists()


def test_write_log_refuses_times_running_past_the_range(tmp_path, traj):
    import mecanum_jax as mj
    from mecanum_jax.logs import write_log
    from mecanum_jax.logs._write._writer import MAX_STAMP_NS

    with pytest.raises(OptionError, match=r"gives stamps from \d+ to \d+ ns; they must lie in"):
        write_log(tmp_path / "x.mcap", traj, mj.ModelParams.paper(), start_ns=MAX_STAMP_NS - 10**8)
    out = write_log(tmp_path / "y.mcap", traj, mj.ModelParams.paper(), start_ns=MAX_STAMP_NS - 10**9)
    assert out.exists()  # the last representable second still writes


def test_write_log_refuses_nan_times_and_too_many_sequence_numbers(tmp_path, traj):
    import dataclasses

    import mecanum_jax as mj
    from mecanum_jax.logs import write_log
    from mecanum_jax.logs._write._writer import MAX_SEQUENCE, check_sequence

    bad = dataclasses.replace(traj, t=np.where(np.arange(20) == 5, np.nan, traj.t))
    with pytest.raises(OptionError, match="traj.t"):
        write_log(tmp_path / "x.mcap", bad, mj.ModelParams.paper())
    check_sequence(MAX_SEQUENCE + 1)  # sequence numbers 0 .. 2**32 - 1 fit
    with pytest.raises(OptionError, match=r"sequence number must lie in \[0, 4294967295\]"):
        check_sequence(MAX_SEQUENCE + 2)


# --- the heading's name -------------------------------------------------------------------------

def test_the_heading_is_yaw_in_odom_as_in_pose():
    from mecanum_jax.logs import Log, read_log

    lg = read_log(LOG)
    assert {"x", "y", "yaw", "vx", "vy", "w"} == set(lg.odom) and hasattr(lg.pose, "yaw")
    np.testing.assert_allclose(lg.odom["yaw"][:50], np.interp(lg.t[:50], lg.pose.t, lg.pose.yaw),
                               atol=1e-6)
    with pytest.warns(DeprecationWarning, match=r"odom\['beta'\] is deprecated: use .*'yaw'"):
        old = lg.odom["beta"]
    assert old is lg.odom["yaw"]
    with pytest.warns(DeprecationWarning):
        assert lg.odom.get("beta") is lg.odom["yaw"]
    assert lg.odom.get("nothing", 1) == 1
    with pytest.raises(KeyError):
        lg.odom["nothing"]  # noqa: B018
    with pytest.warns(DeprecationWarning, match="the odometry key 'beta' is deprecated"):
        made = Log(t=lg.t, phi=lg.phi, dphi=lg.dphi, tau=None, dt=lg.dt,
                   odom={"x": lg.odom["x"], "beta": np.full(len(lg.t), math.pi)})
    assert "beta" not in made.odom and made.odom["yaw"][0] == math.pi
