"""What the fit assumes (geometry, mass, kt, smoothing): the sensitivity of each target to each,
checked against a refit, and the assumptions' stds propagated into the intervals."""

import argparse
import dataclasses
import json

import pytest

import identification as idf
import mecanum_jax as mj
from identification import FitOptions
from mecanum_jax import OptionError
from mecanum_jax.cli import _assumed
from mecanum_jax.logs import Sensor

TARGETS = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")
PAPER = mj.ModelParams.paper()
GIVEN = {k: float(getattr(PAPER, k)) for k in ("R", "r", "sx", "sy")}


@pytest.fixture(scope="module")
def radius_log():
    """A 3 s rolling log of a robot whose hub radius is 3% larger than the geometry given."""
    return idf.synthetic_log(dataclasses.replace(PAPER, R=PAPER.R * 1.03), duration=3.0, model="rolling",
                             sensor=Sensor.realistic(), seed=0)


def _outside(r):
    est = {**r.params, **r.combinations}
    return [n for n in TARGETS if est[n].covers_truth() is False]


def test_radius_off_is_confidently_wrong_when_exact(radius_log):
    r = idf.fit(radius_log, geometry=GIVEN)
    assert {"B", "C", "f"} <= set(_outside(r))
    a = r.fit["assumptions"]
    assert a["assumed"]["R"] == {"value": GIVEN["R"], "source": a["assumed"]["R"]["source"], "rel_std": 0.0}
    assert "assumed exact:" in r.summary() and "sensitivity (% per 1% of)" in r.summary()
    assert json.loads(r.to_json())["fit"]["assumptions"]["sensitivity"]["C"]["R"] > 1


def test_radius_std_widens_the_intervals_to_cover(radius_log):
    """``assumption_std={"R": 0.03}``: the hub radius known to 3%; every target covers."""
    r = idf.fit(radius_log, geometry=GIVEN, assumption_std={"R": 0.03})
    assert _outside(r) == []
    assert "R 0.035 m +-3%" in r.summary()


def test_sensitivity_matches_a_refit(radius_log):
    """The implicit-differentiation sensitivity of C to R against two fits 1% apart in R."""
    r0 = idf.fit(radius_log, geometry=GIVEN)
    r1 = idf.fit(radius_log, geometry={**GIVEN, "R": GIVEN["R"] * 1.01})
    import math

    for q in ("B", "C", "f"):
        got = r0.fit["assumptions"]["sensitivity"][q]["R"]
        e0 = r0.params[q].value
        want = math.log(r1.params[q].value / e0) / math.log(1.01)
        assert got == pytest.approx(want, rel=0.15, abs=0.05), q


def test_mass_std_reaches_A():
    log = idf.synthetic_log(duration=3.0, model="rolling", sensor=Sensor.realistic(), seed=1)
    r = idf.fit(log, mass="metadata", assumption_std={"mass": 0.05})
    a = r.fit["assumptions"]
    assert a["sensitivity"]["A"]["mass"] == pytest.approx(1.0, abs=1e-3)
    assert r.params["A"].fixed  # a fixed A keeps its given value; its std goes to the others
    assert "mass (A fixed)" in r.summary()


@pytest.mark.parametrize("bad", [{"Q": 0.1}, {"R": -0.1}, {"R": "x"}, [0.1]])
def test_bad_assumption_std(bad):
    with pytest.raises(OptionError):
        FitOptions(assumption_std=bad).checked()


def test_cli_options(tmp_path):
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"kind": "calibration", "geometry": GIVEN,
                                 "params": {"k": {"value": 0.05, "std": 0.0005, "identified": True},
                                            "s": {"value": 0.253, "std": 0.00253, "identified": True}}}))
    g = _assumed.geometry_arg(str(calib))
    assert g["R"] == GIVEN["R"] and g.std == pytest.approx({"k": 0.01, "s": 0.01})
    assert _assumed.geometry_std("R=3%,k=0.01") == {"R": 0.03, "k": 0.01}
    assert _assumed.geometry_std("2%") == {k: 0.02 for k in ("R", "r", "sx", "sy")}
    assert _assumed.geometry_std(str(calib)) == pytest.approx({"k": 0.01, "s": 0.01})
    ns = argparse.Namespace(geometry=g, geometry_std=None, mass_std=0.05, kt_std=None, smoothing_std=None)
    assert _assumed.assumption_std(ns) == pytest.approx({"k": 0.01, "s": 0.01, "mass": 0.05})
    for bad in ("R=x", "-1", "Q=1%"):
        with pytest.raises(argparse.ArgumentTypeError):
            _assumed.geometry_std(bad)
