"""Bad inputs to the log commands (in logs/ and ``simulate``):
outputs that would destroy data, numbers that make no sense, hints that name the CLI flag."""

import math

import numpy as np
import pytest
from _logs_util import START, wheel_signals, write_joint_log
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mecanum_jax import MecanumError, OptionError, OutputError, cli
from mecanum_jax.logs import LogError, read_log, simulate_log

FAST = ["--duration", "1.1", "--rate", "50", "--substeps", "1"]


def _one_line_error(capsys, argv, *words):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    return err


def test_simulate_refuses_to_overwrite_unless_asked(tmp_path, capsys):
    """Class 1: `simulate --out existing.mcap` replaced it silently."""
    out = tmp_path / "run.mcap"
    out.write_bytes(b"precious")
    _one_line_error(capsys, ["simulate", *FAST, "--out", str(out)], "exists", "--overwrite")
    assert out.read_bytes() == b"precious"
    assert cli.main(["simulate", *FAST, "--overwrite", "--out", str(out)]) == 0
    assert read_log(out).duration == pytest.approx(1.1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]  # no temporary left


def test_simulate_output_checked_before_computing(tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text("A = 2.0e-3\nB = 3.0e-4\nC = 6.0e-4\nf = 0.003\n")
    _one_line_error(capsys, ["simulate", *FAST, "--params", str(params), "--overwrite", "--out",
                             str(params)], "also an input")
    _one_line_error(capsys, ["simulate", *FAST, "--out", str(tmp_path / "no" / "x.mcap")],
                    "does not exist")
    with pytest.raises(OutputError):
        simulate_log(tmp_path / "missing" / "x.mcap", duration=1.1, rate=50.0)


@pytest.mark.parametrize(("flag", "value"), [
    ("--duration", "inf"), ("--duration", "-1"), ("--rate", "0"), ("--amplitude", "nan"),
    ("--kt", "0"), ("--kt", "-0.1"), ("--seed", "12345678901234567890"), ("--seed", "-1"),
    ("--substeps", "0"), ("--robots", "0"), ("--drop", "1"), ("--ticks", "0"),
    ("--latency", "nan"),
])
def test_simulate_numbers_that_make_no_sense(tmp_path, capsys, flag, value):
    """Class 3: they exited 0 with misleading output, or with a traceback."""
    out = tmp_path / "x.mcap"
    _one_line_error(capsys, ["simulate", *FAST, flag, value, "--out", str(out)], flag, value)
    assert not out.exists()


@pytest.mark.parametrize(("kw", "name"), [({"duration": math.inf}, "duration"),
                                          ({"rate": 0.0}, "rate"), ({"amplitude": math.nan},
                                                                    "amplitude"),
                                          ({"substeps": 1.5}, "substeps"), ({"seed": -3}, "seed"),
                                          ({"kt": 0.0}, "kt"), ({"encoding": "xml"}, "encoding"),
                                          ({"chunk_sizes": 5}, "chunk_sizes")])
def test_simulate_log_api_checks_its_arguments(tmp_path, kw, name):
    with pytest.raises(OptionError) as e:
        simulate_log(tmp_path / "x.mcap", **{"duration": 1.1, "rate": 50.0, **kw})
    assert e.value.name == name and not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize(("flag", "value"), [("--max-gap", "inf"), ("--max-gap", "0"),
                                             ("--kt", "0"), ("--min-duration", "nan"),
                                             ("--gear-ratio", "-5"), ("--counts-per-rev", "0")])
def test_read_flags_refuse_nonsense(tmp_path, capsys, flag, value):
    """Class 3: `--max-gap inf` gave a traceback."""
    f = tmp_path / "x.mcap"
    write_joint_log(f)
    with pytest.raises(SystemExit) as e:
        cli.main(["log-info", flag, value, str(f)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and flag in err and "Traceback" not in err


def test_truncated_hint_names_the_cli_flag(tmp_path, capsys):
    """Class 8: the hint named allow_truncated=True where a CLI user needs --allow-truncated."""
    f = tmp_path / "x.mcap"
    write_joint_log(f)
    f.write_bytes(f.read_bytes()[:-100])
    err = _one_line_error(capsys, ["log-info", str(f)], "--allow-truncated")
    assert "allow_truncated=True" in err  # and the API argument, for Python users


def test_gap_hint_names_the_cli_flags(tmp_path):
    """Class 8: the hint named read_log_segments where a CLI user needs --split."""
    t = 0.005 * np.arange(800)
    t = np.where(t > 2.0, t + 2.0, t)
    f = tmp_path / "gap.mcap"
    write_joint_log(f, n=800, stamp_ns=START + np.round(t * 1e9).astype(np.int64))
    with pytest.raises(LogError) as e:
        read_log(f)
    for want in ("--split", "--max-gap", "read_log_segments"):
        assert want in str(e.value)


_UNIT_KW = st.fixed_dictionaries({}, optional={
    "position_unit": st.sampled_from(["rad", "deg", "ticks", "furlong"]),
    "velocity_unit": st.sampled_from(["rad/s", "rpm", "rad/min", "ticks/s", "derive", ""]),
    "counts_per_rev": st.one_of(st.integers(-5, 5000), st.floats(allow_nan=True)),
    "gear_ratio": st.floats(allow_nan=True, allow_infinity=True),
    "encoder_side": st.sampled_from(["motor", "wheel", "axle"]),
    "position_scale": st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                st.lists(st.floats(-10, 10), max_size=5)),
    "max_gap": st.floats(allow_nan=True, allow_infinity=True),
    "min_duration": st.floats(-1, 5),
    "pose_frames": st.one_of(st.none(), st.lists(st.text(max_size=3), max_size=3)),
})


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    f = tmp_path_factory.mktemp("prop") / "p.mcap"
    _, phi, dphi, tau = wheel_signals(300)
    write_joint_log(f, n=300, phi=np.round(phi * 100), dphi=dphi, tau=tau)
    return f


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kw=_UNIT_KW)
def test_read_options_property(small_log, kw):
    """Any read options: a log with finite, consistent arrays, or one clear MecanumError."""
    try:
        lg = read_log(small_log, **kw)
    except MecanumError as e:
        assert "\n" not in str(e)
        return
    assert lg.phi.shape == lg.dphi.shape == (len(lg.t), 4)
    assert np.all(np.isfinite(lg.phi)) and np.all(np.isfinite(lg.dphi))
    assert lg.rate_check is None or len(lg.rate_check.ratio) == 4


@pytest.mark.parametrize("max_gap", [1e306, 1.7e308])  # max_gap / dt overflows to inf
def test_a_huge_max_gap_fills_every_gap(small_log, max_gap):
    lg = read_log(small_log, max_gap=max_gap)
    assert lg.phi.shape == (len(lg.t), 4) and np.all(np.isfinite(lg.phi))


def test_simulate_geometry_from_values_or_a_result_file(tmp_path, capsys):
    import json

    out = tmp_path / "g.mcap"
    assert cli.main(["simulate", *FAST, "--geometry", "R=0.05,r=0.02,sx=0.2,sy=0.15", "--out",
                     str(out)]) == 0
    assert read_log(out).geometry == {"R": 0.05, "r": 0.02, "sx": 0.2, "sy": 0.15}
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"kind": "calibration", "geometry": {"R": 0.055, "r": 0.015,
                                 "sx": 0.2, "sy": 0.169}, "params": {}}))
    assert cli.main(["simulate", *FAST, "--geometry", str(calib), "--overwrite", "--out",
                     str(out)]) == 0
    assert read_log(out).geometry["R"] == 0.055
    _one_line_error(capsys, ["simulate", *FAST, "--geometry", str(calib), "--overwrite", "--out",
                             str(calib)], "also an input")


@pytest.mark.parametrize("kw", [{"position_scale": 1e308}, {"velocity_scale": 1e308},
                                {"gear_ratio": 1e-308, "encoder_side": "motor"}])
def test_a_conversion_that_overflows_is_refused_in_one_line(small_log, kw):
    """A scale far out of range: one LogError naming the field, not NumPy's overflow warning."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(LogError, match=r"field overflows when converted") as e:
            read_log(small_log, **kw)
    assert "\n" not in str(e.value)
