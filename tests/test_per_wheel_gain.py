"""A relative effort gain per wheel (``fit(per_wheel_gain=True)``, ``identify --per-wheel-gain``):
a weak drive recovered, the gains' common scale left to kt (their product 1) with its ambiguity
in the intervals, bad values refused in one line, the structure search's candidate."""

import math
import pathlib

import numpy as np
import pytest

import identification as idf
from identification import FitOptions
from mecanum_jax import OptionError, cli
from mecanum_jax.logs import Sensor

WEAK = 0.8  # wheel 1's drive gives 20% less torque than logged
DATA = pathlib.Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def weak_log():
    """A 3 s paper-model log whose wheel 1 gets 20% less torque than its logged effort."""
    lg = idf.synthetic_log(duration=3.0, model="paper", sensor=Sensor.realistic(), seed=0)
    tau = np.array(lg.tau)
    tau[:, 0] = tau[:, 0] / WEAK
    lg.tau = tau
    return lg


def test_recovers_a_weak_wheel(weak_log):
    """The relative gains come out as 0.8 : 1 : 1 : 1 (their product 1), the misfit goes, and every
    target's truth is inside its interval: the common scale the log cannot tell (which wheel is
    right?) widens what scales with the effort (A, B, C, N f), not f."""
    plain = idf.fit(weak_log)
    r = idf.fit(weak_log, per_wheel_gain=True)
    g = [r.params[f"gain{i}"].value for i in range(1, 5)]
    assert math.prod(g) == pytest.approx(1.0, rel=1e-9)
    assert g[0] / np.mean(g[1:]) == pytest.approx(WEAK, rel=0.02)
    assert r.fit["residual_vs_expected"] < plain.fit["residual_vs_expected"] / 3
    est = {**r.params, **r.combinations}
    assert [n for n in ("A", "B", "C", "f", "2A+C", "4B+C", "Nf") if est[n].covers_truth() is False] == []
    scale = r.fit["assumptions"]["assumed"]["gain scale"]["rel_std"]
    assert 0.03 < scale < 0.08  # one wheel 20% off: the log gains' spread over sqrt(4), ~ln(0.8) / 4
    assert r.params["f"].rel_std < 0.01 < r.params["A"].rel_std
    assert "per-wheel gains' common scale" in r.summary()


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_bad_value(bad):
    with pytest.raises(OptionError, match="per_wheel_gain"):
        FitOptions(per_wheel_gain=bad).checked()


def test_flag_and_candidate(capsys):
    """``--per-wheel-gain`` parses (and is listed in the help); the structure search's table has it."""
    with pytest.raises(SystemExit):
        cli.main(["identify", "--help"])
    assert "--per-wheel-gain" in capsys.readouterr().out
    by = {e.name: e for e in idf.EXTENSIONS}
    from identification import _structure

    assert _structure.flag_of(by["per-wheel gain"], True) == "--per-wheel-gain"
    assert by["per-wheel gain"].added == 3


def test_flag_takes_no_value(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["identify", str(DATA / "turn_rolling.mcap"), "--per-wheel-gain=yes"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--per-wheel-gain" in err and "Traceback" not in err
