"""The verdict's word on the values the fit holds exact (``identification._assumption_verdict``):
an assumed value whose plausible error moves a target beyond its interval is named with the
option that gives its uncertainty; a misfit a given value explains is blamed on it."""

import dataclasses
import json
import os
import sys

import numpy as np
import pytest

import identification as idf
import mecanum_jax as mj
from identification import _assumption_verdict as av
from identification._assumptions import Assumptions
from identification._result import Estimate
from mecanum_jax.logs import Sensor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _catalogue import plant  # noqa: E402

PAPER = mj.ModelParams.paper()
GIVEN = {k: float(getattr(PAPER, k)) for k in ("R", "r", "sx", "sy")}
SHORT, RATE = 10.0, 125.0  # test_catalogue.py's fast twin's log (its compiled programs)


def _est(value=1.0, half=0.002):
    return Estimate(value, value * half / 1.96, [value * (1 - half), value * (1 + half)], True, rel_std=half / 1.96)


def _asm(sens, rel_std=0.0, share=None):
    """An ``Assumptions`` of R and kt with the sensitivities ``sens`` (target -> key -> %/%)."""
    assumed = {k: {"value": 1.0, "source": "given", "rel_std": rel_std} for k in ("R", "kt")}
    return Assumptions(assumed, sens, np.zeros((1, 1)), [], misfit_share=share or {})


def test_a_plausible_error_beyond_the_interval_is_named():
    """kt 10% plausible: A moves 10% against a +-0.2% interval (x50); R's 2% moves f 2.8% (x14)."""
    a = _asm({"A": {"R": 0.0, "kt": 1.0}, "f": {"R": 1.4, "kt": 0.0}})
    lines = av.assumption_verdict(a, {"A": _est(), "f": _est()}, ratio=0.7, bad=False)
    assert len(lines) == 1 and lines[0].startswith("ASSUMED EXACT: a 2% error in R moves f 2.8% (x14 its interval)")
    assert "10% in kt: A 10% (x50)" in lines[0]
    assert "--geometry-std R=2%" in lines[0] and "--kt-std 10%" in lines[0] and "measure kt" in lines[0]
    assert a.risks["moves"]["kt"]["targets"]["A"]["times_interval"] == pytest.approx(50)
    assert a.to_dict()["risks"] is a.risks  # the JSON's fit.assumptions.risks


def test_within_the_interval_or_given_says_nothing():
    """A move inside the interval, or a value whose std was given (in the intervals), is not named."""
    small = _asm({"A": {"R": 0.05, "kt": 0.01}})
    assert av.assumption_verdict(small, {"A": _est()}, 0.7, False) == []
    given = _asm({"A": {"R": 1.0, "kt": 1.0}}, rel_std=0.03)
    assert av.assumption_verdict(given, {"A": _est()}, 0.7, False) == []
    fixed = _asm({"A": {"R": 1.0, "kt": 1.0}})
    assert av.assumption_verdict(fixed, {"A": Estimate(1.0, 0.0, [1.0, 1.0], True, fixed=True)}, 0.7, False) == []


def test_misfit_blamed_on_a_plausible_change_only():
    """A misfit a -9% change of kt removes is blamed on kt; a change of 50% (5 plausible stds) is not."""
    est = {"A": _est()}
    near = _asm({"A": {"R": 0.0, "kt": 0.0}}, share={"kt": {"step": -0.09, "share": 0.97}})
    lines = av.assumption_verdict(near, est, ratio=5.0, bad=True)
    assert lines[-1].startswith("ASSUMED EXACT: the misfit may be the given kt's: moving it -9% would explain it")
    assert "--kt-std 9%" in lines[-1] and "-> ~0.87" in lines[-1]
    assert av.misfit_assumption(type("R", (), {"fit": {"assumptions": near.to_dict()}})()).startswith("the given kt's")
    far = _asm({"A": {"R": 0.0, "kt": 0.0}}, share={"kt": {"step": -0.5, "share": 0.97}})
    assert av.assumption_verdict(far, est, ratio=5.0, bad=True) == []
    weak = _asm({"A": {"R": 0.0, "kt": 0.0}}, share={"kt": {"step": -0.05, "share": 0.3}})
    assert av.assumption_verdict(weak, est, ratio=5.0, bad=True) == []


def test_radius_off_fit_names_R():
    """A 3 s rolling log, hub radius 3% off the geometry given: 'model fits', and the verdict (text,
    FitResult, JSON) names R; given its std, R is no longer named."""
    lg = idf.synthetic_log(dataclasses.replace(PAPER, R=PAPER.R * 1.03), duration=3.0, model="rolling",
                           sensor=Sensor.realistic(), seed=0)
    r = idf.fit(lg, geometry=GIVEN)
    assert any(ln.startswith("model fits") for ln in r.verdict)
    line = next(ln for ln in r.verdict if ln.startswith("ASSUMED EXACT"))
    assert "a 2% error in R moves" in line and "--geometry-std R=2%" in line
    assert "verdict: " + line in r.summary()
    d = json.loads(r.to_json())
    assert line in d["fit"]["verdict"] and "R" in d["fit"]["assumptions"]["risks"]["moves"]
    r2 = idf.fit(lg, geometry=GIVEN, assumption_std={"R": 0.03})
    assert "R" not in r2.fit["assumptions"]["risks"]["moves"]


def test_mass_off_misfit_names_the_mass():
    """A mass given 10% high misfits; the verdict blames the mass, about -9% (1/1.1 - 1)."""
    lg, kw = plant("mass+10", "paper", duration=SHORT, rate=RATE)
    r = idf.fit(lg, progress=False, **kw)
    assert r.misfit
    ex = r.fit["assumptions"]["risks"]["misfit"]
    assert ex["assumption"] == "mass" and ex["step"] == pytest.approx(1 / 1.1 - 1, abs=0.02)
    assert any(ln.startswith("ASSUMED EXACT: the misfit may be the given mass's") for ln in r.verdict)
