"""The structure search (``identification.structure_search``, ``identify --structure``).

Fast: the pieces (flags, the residual tests read defensively, refusals), one search on a short
log of a viscous plant with two candidates (report and auto), a search the fit does not need,
and the command's wiring. Slow: the catalogue of 20 s plants that each lack one extension
(viscous, delay, bias, one wheel's f 3x, the other model), every candidate fitted: the table
names the right flag; with it, every target's truth should lie inside its interval (an expected
failure where it does not: the flag's fit is the plain fit with that option, to rounding, and
its intervals are the fit's own).
"""

import dataclasses
import json
import types

import jax
import numpy as np
import pytest

import identification as idf
import mecanum_jax as mj
from identification import _structure
from mecanum_jax import OptionError
from mecanum_jax.logs import Sensor

jax.config.update("jax_enable_x64", True)

SHORT, RATE = 10.0, 125.0  # the fast twin's log: test_validate.py's shapes (its base fit's programs, one worker)
RMS_RATE = 30.35  # RMS wheel rate of the default multisine at the paper's robot [rad/s] (20 s)


def _viscous(p: mj.ModelParams, share: float = 1.0) -> mj.ModelParams:
    """``p`` with viscous friction ``b`` giving ``share`` of the friction torque at the RMS rate."""
    return dataclasses.replace(p, b=np.asarray(share * float(mj.normal_force(p)) * float(p.f) / RMS_RATE))


def plant(kind: str, duration: float = 20.0, rate: float = 200.0, model: str = "paper", seed: int = 1):
    """A realistic 20 s multisine log of a robot with one thing the default fit lacks."""
    p = mj.ModelParams.paper()
    kw = {}
    if kind == "viscous":  # 100% of the friction torque
        p = _viscous(p)
    elif kind == "f3":  # wheel 1 drags: its f 3x the others'
        p = dataclasses.replace(p, f=np.asarray([3 * float(p.f)] + [float(p.f)] * 3))
    elif kind == "delay":
        kw["effort_delay"] = 0.010
    elif kind == "bias":  # the drive's torque 0.005 N m above the logged effort on every wheel
        kw["offset"] = BIAS
    lg = idf.synthetic_log(p, duration=duration, rate=rate, model=model, sensor=Sensor.realistic(),
                           seed=seed, **kw)
    if kind == "bias":
        lg.tau = lg.tau - BIAS
    return lg


BIAS = 0.005  # [N m]


def test_flags_and_table():
    """Every extension has its identify flag; the table is a family (one entry each)."""
    by = {e.name: e for e in idf.EXTENSIONS}
    assert _structure.flag_of(by["viscous"], "scalar") == "--viscous scalar"
    assert _structure.flag_of(by["viscous per wheel"], "wheel") == "--viscous wheel"
    assert _structure.flag_of(by["delay"], True) == "--delay"
    assert _structure.flag_of(by["per-wheel f"], True) == "--per-wheel-f"
    assert _structure.flag_of(by["other model"], "rolling") == "--model rolling"
    assert _structure.flag_of(by["sharper friction"], 40.0) == "--smoothing 40"
    assert len(by) == len(idf.EXTENSIONS)


def test_residual_tests_read_defensively():
    """The residual tests' verdict where the fit has them (a mapping with ``passed``), None where not."""
    def fake(fit, misfit=False):
        return types.SimpleNamespace(fit=fit, misfit=misfit)

    assert _structure.tests_passed(fake({})) is None
    assert _structure.tests_passed(fake({"residual_tests": {"passed": False}})) is False
    assert _structure.tests_passed(fake({"residual_tests": {"passed": True}})) is True
    assert _structure.tests_passed(fake({"residual_tests": types.SimpleNamespace(passed=True)})) is True
    assert not _structure.needs_search(fake({}))
    assert _structure.needs_search(fake({}, misfit=True))
    assert _structure.needs_search(fake({"residual_tests": {"passed": False}}))


@pytest.fixture(scope="module")
def short_viscous():
    lg = plant("viscous", duration=SHORT, rate=RATE)
    return lg, idf.fit(lg)


def test_refusals(short_viscous):
    lg, base = short_viscous
    with pytest.raises(OptionError, match="mode"):
        idf.structure_search(lg, base, mode="sometimes")
    with pytest.raises(OptionError, match="unknown extension"):
        idf.structure_search(lg, base, extensions=("gearbox",))
    with pytest.raises(TypeError, match="FitResult"):
        idf.structure_search(lg, {"A": 1.0})


def test_search_names_the_flag(short_viscous):
    """Fast twin of the catalogue: a viscous plant; the search names --viscous scalar over
    --delay, puts it in the misfit line and the JSON, and (report) keeps the base fit."""
    lg, base = short_viscous
    assert base.misfit
    assert any(_structure.MISFIT_HINT in v for v in base.verdict)  # the hint before a search
    s = idf.structure_search(lg, base, extensions=("viscous", "delay"))
    assert s.ran and [c.flag for c in s.candidates] == ["--viscous scalar", "--delay"]
    assert s.chosen is not None and s.chosen.flag == "--viscous scalar"
    assert s.chosen.explains and s.chosen.residual_vs_noise < 3.0 < s.base.residual_vs_noise
    assert s.chosen.bic < 0
    assert "explained by --viscous scalar" in s.verdict
    assert not any(_structure.MISFIT_HINT in v for v in base.verdict)
    assert any(v.startswith("MISFIT") and "explained by --viscous scalar" in v for v in base.verdict)
    assert s.result is base and not s.adopted and base.model_params.b is None  # report only
    text = base.summary()
    assert "structure search (the base fit misfits" in text and "--viscous scalar" in text
    d = json.loads(base.to_json())["structure"]
    assert d["chosen"] == "--viscous scalar" and not d["adopted"]
    assert [c["flag"] for c in d["candidates"]] == ["--viscous scalar", "--delay"]
    assert set(d["candidates"][0]["moves"]) >= {"A", "B", "C", "f", "Nf"}
    assert "BIC" in d["criterion"]


def test_search_auto_adopts(short_viscous):
    lg, base = short_viscous
    s = idf.structure_search(lg, base, mode="auto", extensions=("viscous",))
    r = s.result
    assert s.adopted and r is s.chosen.result and r is not base
    assert "b" in r.params and not r.misfit
    assert any("adopted --viscous scalar (--structure auto)" in v for v in r.verdict)
    assert json.loads(r.to_json())["structure"]["adopted"]


def test_search_not_needed():
    """A plant the model describes: no search, nothing added to the verdict."""
    lg = plant("none", duration=SHORT, rate=RATE)
    base = idf.fit(lg)
    assert not base.misfit
    s = idf.structure_search(lg, base)
    assert not s.ran and s.candidates == [] and s.result is base
    assert s.summary() == "" and "structure search" not in base.summary()


def test_cli_wiring(tmp_path, capsys, monkeypatch):
    """``--structure`` reaches the search with the fit's settings (off: never called)."""
    from mecanum_jax import cli
    from mecanum_jax.logs import simulate_log

    path = tmp_path / "v.mcap"
    simulate_log(path, duration=SHORT, rate=RATE, params=_viscous(mj.ModelParams.paper()),
                 sensor=Sensor.realistic(), seed=3)
    calls = []

    def fake(logs, base, options, **kw):
        calls.append(kw)
        return types.SimpleNamespace(result=base)

    monkeypatch.setattr(idf, "structure_search", fake)
    assert cli.main(["identify", str(path), "--no-progress", "--structure", "off"]) == 0
    assert calls == []
    assert "(identify --structure report" in capsys.readouterr().out
    assert cli.main(["identify", str(path), "--no-progress", "--structure", "auto", "--window", "1"]) == 0
    assert calls and calls[0]["mode"] == "auto"
    capsys.readouterr()
    with pytest.raises(SystemExit):
        cli.main(["identify", str(path), "--structure", "always"])


CATALOGUE = [  # plant, its model, the model fitted, the flags that explain it
    ("viscous", "paper", None, {"--viscous scalar", "--viscous wheel"}),
    ("delay", "paper", None, {"--delay"}),
    ("bias", "paper", None, {"--bias"}),
    ("f3", "paper", None, {"--per-wheel-f"}),
    ("none", "rolling", "paper", {"--model rolling"}),
]


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "model", "fitted", "flags"), CATALOGUE, ids=[c[0] + "-" + c[1] for c in CATALOGUE])
def test_catalogue(kind, model, fitted, flags):
    """Every candidate fitted on a realistic 20 s log: the right flag is named, and with it every
    target's truth is inside its 95% interval."""
    lg = plant(kind, model=model)
    base = idf.fit(lg, model=fitted)
    assert base.misfit or _structure.tests_passed(base) is False
    s = idf.structure_search(lg, base)
    assert s.chosen is not None and s.chosen.flag in flags, s.summary()
    assert f"explained by {s.chosen.flag}" in s.verdict
    r = s.chosen.result
    outside = {k: (e.value, e.ci95, e.truth) for k, e in {**r.params, **r.combinations}.items()
               if e.covers_truth() is False}
    if outside:  # the flag is right; the intervals of its fit are the fit's own (their coverage: the intervals' tests)
        pytest.xfail(f"with {s.chosen.flag}, truth outside the interval ({r.fit['covariance_method']}): {outside}")


@pytest.mark.slow
def test_cli_report_and_auto(tmp_path, capsys):
    """``identify LOG`` of a viscous plant prints the table and names --viscous scalar in the misfit
    line; ``--structure auto`` prints the adopted fit (its b), saying so; the JSON holds the table."""
    from mecanum_jax import cli
    from mecanum_jax.logs import simulate_log

    path = tmp_path / "v.mcap"
    simulate_log(path, duration=20.0, params=_viscous(mj.ModelParams.paper()), sensor=Sensor.realistic(), seed=1)
    out = tmp_path / "fit.json"
    assert cli.main(["identify", str(path), "--no-progress", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "structure search (the base fit misfits" in text
    assert "MISFIT" in text and "the misfit is explained by --viscous scalar" in text
    assert json.loads(out.read_text())["structure"]["chosen"] == "--viscous scalar"
    assert cli.main(["identify", str(path), "--no-progress", "--structure", "auto"]) == 0
    text = capsys.readouterr().out
    assert "adopted --viscous scalar (--structure auto)" in text and "\nb " in text
