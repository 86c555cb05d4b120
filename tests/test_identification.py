"""Acceptance tests of identification: fits of simulated logs recover the parameters they were made with.

Each log is simulated here with ``identification.synthetic_log`` (RK4 at 1 ms, effort held at
the 200 Hz log rate) from known parameters and fitted; every check compares with those
parameters, so a wrong model, Jacobian, covariance or verdict fails it.
"""

import json
import math

import numpy as np
import pytest
from helpers import NOISY

import identification as idf
import mecanum_jax as mj

DURATION = 20.0  # s: 20 one-second windows (the cluster-robust covariance wants >= 3 x 4);
# the shipped sample logs are 20 s too, so the CLI tests reuse the compiled fits
NOISE_FREE_RTOL = 1e-4  # acceptance target: noise-free log, from 3x off
NOISY_RTOL = 0.02  # acceptance target: realistic sensor noise
COMBO_RTOL = 0.01  # acceptance target: 2A+C, 4B+C, N f of a rolling log; torque constant with mass known
AC_RTOL = 0.10  # acceptance target: A and C of a rolling log mixing translation and rotation


def _rel(a, b):
    return abs(a - b) / abs(b)


def _truth(log):
    t = dict(log.truth)
    t["2A+C"] = 2 * t["A"] + t["C"]
    t["4B+C"] = 4 * t["B"] + t["C"]
    return t


@pytest.fixture(scope="module")
def other_robot():
    """A robot unlike the paper's (which is the fit's start of last resort), so a fit that
    just returned its starting guess could not pass."""
    p = mj.ModelParams.paper()
    return p.replace(A=p.A * 1.6, B=p.B * 0.7, C=p.C * 1.3, f=p.f * 0.8)


@pytest.fixture(scope="module")
def noisy_paper_fit():
    log = idf.synthetic_log(duration=DURATION, model="paper", sensor=NOISY, seed=11)
    return log, idf.fit(log)


@pytest.fixture(scope="module")
def rolling_log(other_robot):
    return idf.synthetic_log(other_robot, duration=DURATION, model="rolling",
                             sensor=NOISY, seed=12)


def test_noise_free_paper_from_3x_off(capsys):
    log = idf.synthetic_log(duration=DURATION, model="paper", seed=10)
    t = log.truth
    init = {"A": 3 * t["A"], "B": 3 * t["B"], "C": 3 * t["C"], "Nf": 3 * t["Nf"]}
    r = idf.fit(log, init=init, initial="given", progress=True)
    err = capsys.readouterr().err
    assert "stage 3/3 smoothing 10" in err and "loss" in err  # the progress line
    for k in ("A", "B", "C", "f"):
        assert _rel(r.params[k].value, t[k]) < NOISE_FREE_RTOL, (k, r.params[k].value, t[k])
        assert r.params[k].identified
    assert not r.misfit and r.fit["converged"]


def test_noisy_paper_within_2_percent(noisy_paper_fit):
    log, r = noisy_paper_fit
    t = _truth(log)
    for k in ("A", "B", "C", "f"):
        e = r.params[k]
        assert e.identified and _rel(e.value, t[k]) < NOISY_RTOL, (k, e.value, t[k])
        assert e.std > 0 and e.ci95[0] < e.value < e.ci95[1]
    for k in ("2A+C", "4B+C", "Nf"):
        assert _rel(r.combinations[k].value, t[k]) < NOISY_RTOL
    # the residuals are what the sensors put there: no misfit, noise level recovered
    assert not r.misfit
    assert r.fit["noise_std"] == pytest.approx(NOISY.velocity_std, rel=0.2)


def test_a_second_log_compiles_nothing(noisy_paper_fit):
    """Another log of the same duration, rate and model (another seed) runs the programs the
    first fit compiled: no trace, no new entry in the jit cache."""
    from identification import _solver

    n, traces = _solver._ne_batched._cache_size(), _solver.TRACES["ne"]
    r = idf.fit(idf.synthetic_log(duration=DURATION, model="paper", sensor=NOISY, seed=5))
    assert _solver._ne_batched._cache_size() == n and _solver.TRACES["ne"] == traces
    assert r.fit["windows"] == noisy_paper_fit[1].fit["windows"]


def test_rolling_mixed_log(rolling_log):
    r = idf.fit(rolling_log)
    assert r.model == "rolling"
    t = _truth(rolling_log)
    for k in ("2A+C", "4B+C", "Nf"):
        assert _rel(r.combinations[k].value, t[k]) < COMBO_RTOL, (k, r.combinations[k].value, t[k])
    for k in ("A", "C"):
        e = r.params[k]
        assert e.identified and e.ci95[0] <= t[k] <= e.ci95[1], (k, e.ci95, t[k])
        assert _rel(e.value, t[k]) < AC_RTOL
    assert not r.misfit


def test_paper_fit_of_rolling_log_is_misfit(rolling_log):
    # a misfit does not converge: the final stage stops at max_iter (fewer iterations can only
    # leave larger residuals, so the verdict stands; convergence is not the point here)
    r = idf.fit(rolling_log, model="paper", max_iter=5)
    assert r.model == "paper" and r.model_reason == "chosen with --model"
    assert r.misfit
    # the model is blamed, not an effort channel: free per-wheel scales absorb part of the
    # printed model's missing terms (wheel 3 "logged at 1.37 x" here), the rolling model more
    line = next(v for v in r.verdict if "MISFIT" in v)
    assert "does not describe this log" in line and "effort" not in line, line


def test_no_rotation_log(other_robot):
    log = idf.synthetic_log(other_robot, duration=DURATION, model="rolling", modes=(1, 2, 4),
                            sensor=NOISY, seed=13)
    r = idf.fit(log)
    t = _truth(log)
    assert not r.params["B"].identified and r.params["B"].ci95 is None
    assert not r.combinations["4B+C"].identified
    for k in ("2A+C", "Nf"):
        assert r.combinations[k].identified
        assert _rel(r.combinations[k].value, t[k]) < COMBO_RTOL, (k, r.combinations[k].value, t[k])
    assert any("no rotation" in v for v in r.verdict)


@pytest.mark.slow  # a fit structure of its own (A fixed, kt free); fast twin on the same behaviour:
# test_identification_cli.py::test_identify_current_log_with_mass (kt within 1%, Nf within 2%)
def test_current_with_mass_known():
    kt = 0.0625
    log = idf.synthetic_log(duration=DURATION, model="rolling", effort_scale=kt,
                            sensor=NOISY, seed=14)
    assert log.effort_kind == "current"
    r = idf.fit(log, mass="metadata")
    assert r.params["A"].fixed
    assert r.params["kt"].identified
    assert _rel(r.params["kt"].value, kt) < COMBO_RTOL, r.params["kt"].value
    # the known mass makes the rest absolute again
    assert _rel(r.combinations["Nf"].value, _truth(log)["Nf"]) < NOISY_RTOL


def test_json_layout(noisy_paper_fit):
    _, r = noisy_paper_fit
    d = json.loads(r.to_json())
    assert list(d) == ["kind", "model", "geometry", "units", "params", "combinations", "covariance",
                       "fit", "warnings"]
    assert set(d["params"]) == {"A", "B", "C", "f"}
    assert set(d["combinations"]) == {"2A+C", "4B+C", "Nf"}
    for e in list(d["params"].values()) + list(d["combinations"].values()):
        assert set(e) >= {"value", "std", "ci95", "identified"}
    # physical units, not log coordinates
    assert d["params"]["A"]["value"] == pytest.approx(r.params["A"].value)
    assert 1e-4 < d["params"]["A"]["value"] < 1e-2
    names, M = d["covariance"]["names"], np.array(d["covariance"]["matrix"])
    assert M.shape == (len(names), len(names)) and np.allclose(M, M.T)
    i = names.index("A")
    assert math.sqrt(M[i, i]) == pytest.approx(d["params"]["A"]["std"], rel=1e-6)
    assert d["fit"]["r2"] > 0.99 and isinstance(d["fit"]["misfit"], bool)


def test_summary_table(noisy_paper_fit):
    log, r = noisy_paper_fit
    s = r.summary()
    assert "model: paper" in s and "truth" in s and "95% interval" in s
    assert f"{log.truth['A']:12.5e}".strip() in s
    assert "verdict: identified: A" in s and "RMS wheel-rate error" in s
