"""A fit that runs to an extreme, per-wheel friction from a parameter file: no internal error,
and no absurd value printed as if it were an estimate."""

import json
import math

import numpy as np
import pytest

import identification as idf
import mecanum_jax as mj
from identification._extremes import EXTREME_FACTOR, extreme_quantities
from identification._verdict import fisher_directions
from mecanum_jax import cli
from mecanum_jax.logs import Sensor

DURATION, RATE = 4.0, 100.0  # s, Hz: short, and still a run to an extreme in either model


def _sim(path, model, seed=1):
    assert cli.main(["simulate", "--model", model, "--noise", "realistic", "--duration", str(DURATION),
                     "--rate", str(RATE), "--seed", str(seed), "--out", str(path)]) == 0


def _no_absurd_number(text):
    """No number in ``text`` at the edge of float64 (1e+-100 and beyond)."""
    import re

    exps = [int(m) for m in re.findall(r"\de([+-]\d+)", text)]
    assert not exps or max(abs(e) for e in exps) < 100, sorted(exps)[:3] + sorted(exps)[-3:]


@pytest.mark.parametrize("truth,fitted", [("paper", "rolling"), ("rolling", "paper")])
def test_the_other_model_ends_in_a_verdict(tmp_path, capsys, truth, fitted):
    log, out = tmp_path / "log.mcap", tmp_path / "fit.json"
    _sim(log, truth)
    capsys.readouterr()
    rc = cli.main(["identify", str(log), "--model", fitted, "--no-progress", "--json", str(out)])
    text, err = capsys.readouterr()
    assert rc == 0, err
    assert "internal error" not in err and "MISFIT" in text
    _no_absurd_number(text)
    d = json.loads(out.read_text())
    _no_absurd_number(out.read_text())
    for group in ("params", "combinations"):
        for name, e in d[group].items():
            assert e["identified"] or e.get("reason"), (name, e)
            if e["value"] is None:  # ran to an extreme: said so, and no interval
                assert "extreme" in e["reason"] and e["ci95"] is None and not e["identified"]
    extreme = [n for n, e in {**d["params"], **d["combinations"]}.items() if e["value"] is None]
    assert extreme  # this log drives B to 0 (1e-9 to 1e-19 of its start)
    assert any("ran to an extreme" in w for w in d["warnings"])
    assert "ran to an extreme" in text and f"--model {truth}" in text
    for n in extreme:
        assert d["fit"]["fitted_values"].get(n) is None
    # consumers of the file still read it
    from mecanum_jax.internal import read_result_file

    res = read_result_file(out)
    assert all(math.isfinite(v) for v in res.values.values())


@pytest.mark.parametrize("truth,fitted", [("rolling", "paper"), ("paper", "rolling")])
def test_api_the_other_model(truth, fitted):
    lg = idf.synthetic_log(duration=DURATION, rate=RATE, model=truth, sensor=Sensor.realistic(), seed=32)
    r = idf.fit(lg, model=fitted)
    assert r.misfit and r.params["B"].extreme
    for e in {**r.params, **r.combinations}.values():
        if e.identified and not e.fixed:  # what is called identified is a finite, non-degenerate number
            assert math.isfinite(e.value) and e.value != 0 and e.std > 0
        if e.extreme:  # no number that looks like an estimate
            assert math.isnan(e.value) and not e.identified and "extreme" in e.reason
    _no_absurd_number(r.summary())
    _no_absurd_number(r.to_json())


class _Spec:
    names = ("A", "B", "C", "Nf")


def test_fisher_directions_of_a_degenerate_transform():
    """B run to 0: 4B+C no longer depends on B, the modal transform is singular; the directions
    fall back to the parameters' own, the B direction undetermined."""
    info = np.diag([4.0, 0.0, 9.0, 16.0])
    refs = np.ones(4)
    z = np.array([0.0, -6000.0, 0.0, 0.0])
    d = fisher_directions(info, z, refs, _Spec())
    assert len(d) == 4
    assert d[0]["rel_std"] == math.inf and "log(B)" in d[0]["direction"]
    # a healthy solution still gets the modal basis
    d = fisher_directions(np.diag([4.0, 1.0, 9.0, 16.0]), np.zeros(4), refs, _Spec())
    assert any("2A+C" in x["direction"] for x in d)


def test_extreme_quantities():
    names, is_log = ["A", "B", "C", "Nf"], (True,) * 4
    z = np.array([0.1, -7 * math.log(10.0), 0.0, 0.0])
    assert 1e7 > EXTREME_FACTOR
    qnames = ["A", "B", "4B+C", "2A+C"]
    qv = np.array([-7.0, -30.0, -6.0, -6.5])
    Jq = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 1e-7, 1, 0], [0.5, 0, 0.5, 0]], float)
    out = extreme_quantities(qnames, qv, Jq, z, names, is_log, lambda n: True)
    assert set(out) == {"B"} and "B at 1e-7 x" in out["B"]
    Jq[2, 1] = 0.3  # 4B+C leans on B
    qv[3] = np.nan
    out = extreme_quantities(qnames, qv, Jq, z, names, is_log, lambda n: True)
    assert set(out) == {"B", "4B+C", "2A+C"} and "not finite" in out["2A+C"]
    assert extreme_quantities(qnames, qv[:3].tolist() + [0.0], Jq * 0, np.zeros(4), names, is_log,
                              lambda n: True) == {}


def test_not_identified_reason_in_json():
    e = idf.Estimate(1e-3, None, None, False, reason="not determined by the log")
    assert e.to_dict()["reason"] == "not determined by the log" and e.to_dict()["value"] == 1e-3
    x = idf.Estimate(2.5e-257, None, None, False, reason="the fit ran to an extreme", extreme=True)
    assert x.to_dict()["value"] is None and "extreme" in x.to_dict()["reason"]
    assert "reason" not in idf.Estimate(1.0, 0.1, [0.8, 1.2], True).to_dict()


def test_simulate_params_with_per_wheel_f(tmp_path, capsys):
    toml = tmp_path / "p.toml"
    toml.write_text("A = 1.125e-3\nB = 1.79e-4\nC = 5e-4\nf = [0.006, 0.002, 0.002, 0.002]\n")
    out = tmp_path / "pw.mcap"
    rc = cli.main(["simulate", "--params", str(toml), "--duration", "0.5", "--out", str(out)])
    _, err = capsys.readouterr()
    assert rc == 0 and out.exists(), err
    toml.write_text("A = 1.125e-3\nB = 1.79e-4\nC = 5e-4\nf = [0.006, 0.002, 0.002]\n")
    assert cli.main(["simulate", "--params", str(toml), "--duration", "0.5", "--out", str(out),
                     "--overwrite"]) == 2
    assert "shape" in capsys.readouterr().err


def test_checked_takes_lists():
    p = mj.ModelParams.checked(A=1e-3, B=2e-4, C=5e-4, f=[0.006, 0.002, 0.002, 0.002],
                               R=0.035, r=0.015, sx=0.095, sy=0.158)
    assert isinstance(p.f, np.ndarray) and p.f.shape == (4,)
    traj = mj.simulate(p, mj.State.zeros(), np.full((50, 4), 0.05), 0.01)
    assert np.all(np.isfinite(np.asarray(traj.dphi)))


def _fit_json(path, **params):
    d = {"kind": "fit", "model": "paper", "geometry": {"R": 0.035, "r": 0.015, "sx": 0.095, "sy": 0.158},
         "params": params, "covariance": {"names": ["B", "C"], "matrix": [[1e-14, 0.0], [0.0, 1e-14]]}}
    path.write_text(json.dumps(d))
    return path


def test_consumers_read_null_values(tmp_path, capsys):
    """A fit JSON whose A ran to an extreme (value null): Monte Carlo samples the identified
    ones around the nominal A; simulate --params names the reason of the missing value."""
    from mecanum_jax.montecarlo._sampling import FitSampler

    null = {"value": None, "std": None, "ci95": None, "identified": False,
            "reason": "the fit ran to an extreme: A at 1e-250 x its starting value"}
    ok = {"B": {"value": 1.8e-4, "std": 1e-7, "ci95": [1.7e-4, 1.9e-4], "identified": True},
          "C": {"value": 5e-4, "std": 1e-7, "ci95": [4.9e-4, 5.1e-4], "identified": True},
          "f": {"value": 2e-3, "std": None, "ci95": None, "identified": False, "reason": "not determined"}}
    path = _fit_json(tmp_path / "fit.json", A=null, **ok)
    s = FitSampler.from_json(str(path))
    assert s.names == ("B", "C") and float(s.nominal.A) == pytest.approx(float(mj.ModelParams.paper().A))
    rc = cli.main(["simulate", "--params", str(path), "--duration", "0.5", "--out", str(tmp_path / "x.mcap")])
    err = capsys.readouterr().err
    assert rc == 2 and "missing parameter(s) A (not identified by that fit: the fit ran to an extreme" in err
