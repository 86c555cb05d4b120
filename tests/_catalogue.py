"""The catalogue of mismatched plants: each a realistic multisine log of a robot with one thing the
default fit lacks (or one value given to it wrong), and how a fit of it is classified.

Shared by ``tests/test_catalogue.py`` and ``benchmarks/catalogue.py`` (which puts ``tests/`` on
``sys.path``). Each plant is made with the project's own simulator
(``identification.synthetic_log(..., sensor=Sensor.realistic())``). A case's outcome:

- ``covered``: every target's truth is inside its 95% interval;
- ``flagged``: the fit says its model lacks something (a misfit or failed residual tests) and the
  structure search names the flag that explains it;
- ``'model fits'; assumption named`` (``flagged; assumption named`` where the fit misfits and no
  flag explains it): a value given wrong, a target outside its interval, and the verdict names
  that value (its plausible error moves the targets beyond their intervals, or it may explain
  the misfit; ``identification._assumption_verdict``); the cure: its ``assumption_std`` (a wrong
  radius or kt is a change of units of the parameters that no residual can show);
- ``wrong, 'model fits'; assumption listed`` (``flagged; assumption listed``): the same, but
  the value is only listed among those assumed exact, not named by the verdict;
- ``flagged, no cure``: the fit says its model lacks something but no candidate explains it;
- ``confident wrong``: a target's truth outside its interval, and the fit says nothing is missing.

A flagged case is fitted again with its cure, and whether every target is then covered recorded.

Coverage is judged per target on its 95% interval (``outside``) and, for the case as a whole, on
Bonferroni simultaneous intervals (``outside(..., family=True)``): with 6-7 targets per case,
95% intervals that are exactly right miss some target in about a quarter of the cases, so "every
target inside" is a test of family-wise level only when each interval is widened to
``z(1 - 0.025 / m)`` (m the case's targets; x1.37 for 7). ``excess`` records each target's error
over its interval's half-width, so that either criterion can be read off over seeds.
"""

from __future__ import annotations

import dataclasses
import math
import time
from statistics import NormalDist

import numpy as np

import identification as idf
import mecanum_jax as mj
from mecanum_jax.logs import Sensor

TARGETS = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")
RMS_RATE = 30.35  # RMS wheel rate of the default multisine at the paper's robot [rad/s] (20 s)
BIAS = np.array([0.002, -0.002, 0.002, -0.002])  # per-wheel effort bias [N m]
KT = 0.05  # the drive's true torque constant [N m / A]
PAPER = mj.ModelParams.paper()
GIVEN = {k: float(getattr(PAPER, k)) for k in ("R", "r", "sx", "sy")}  # the geometry of the drawing

# plant -> the assumption given wrong and the cure for it (assumption_std)
ASSUMED = {"R+3": {"R": 0.03}, "R-3": {"R": 0.03}, "kt+10": {"kt": 0.10}, "kt-10": {"kt": 0.10},
           "mass+10": {"mass": 0.10}}
PLANTS = ("right", "delay2", "delay5", "delay10", "viscous10", "viscous100", "viscous500", "bias", "f3",
          "weak20", "coulomb", "other", "R+3", "R-3", "kt+10", "kt-10", "mass+10")
MODELS = ("paper", "rolling")


def _viscous(p: mj.ModelParams, share: float) -> mj.ModelParams:
    """``p`` with viscous friction ``b`` giving ``share`` of the friction torque at the RMS rate."""
    return dataclasses.replace(p, b=np.asarray(share * float(mj.normal_force(p)) * float(p.f) / RMS_RATE))


def plant(kind: str, model: str = "paper", duration: float = 20.0, seed: int = 0, rate: float = 200.0):
    """A log of plant ``kind`` (one of :data:`PLANTS`) simulated with ``model``, and the fit's keywords.

    Returns:
        (log, keywords of ``identification.fit`` that a user of this robot would give).
    """
    p = PAPER
    kw = dict(duration=duration, rate=rate, model=model, seed=seed, sensor=Sensor.realistic())
    fit_kw: dict = {}
    if kind.startswith("delay"):
        kw["effort_delay"] = float(kind[5:]) * 1e-3
    elif kind.startswith("viscous"):
        p = _viscous(p, float(kind[7:]) / 100)
    elif kind == "f3":  # wheel 1 drags: its f 3x the others'
        p = dataclasses.replace(p, f=np.asarray([3 * float(p.f)] + [float(p.f)] * 3))
    elif kind == "coulomb":  # exact sgn in the plant, the default sigmoid in the fit
        kw["smoothing"] = "sign"
        fit_kw["smoothing"] = "paper"
    elif kind == "other":
        fit_kw["model"] = "rolling" if model == "paper" else "paper"
    elif kind in ("R+3", "R-3"):
        p = dataclasses.replace(p, R=p.R * (1.03 if kind == "R+3" else 0.97))
        fit_kw["geometry"] = dict(GIVEN)
    elif kind in ("kt+10", "kt-10"):
        kw["effort_scale"] = KT
    lg = idf.synthetic_log(p, **kw)
    if kind == "bias":
        lg.tau = np.asarray(lg.tau) - BIAS
    elif kind == "weak20":  # wheel 1's drive gives 20% less torque than logged
        tau = np.array(lg.tau)
        tau[:, 0] = tau[:, 0] / 0.8
        lg.tau = tau
    elif kind in ("kt+10", "kt-10"):  # the effort is a current, converted with a datasheet kt
        lg.effort_kind = "current"
        fit_kw["fix"] = {"kt": KT * (1.1 if kind == "kt+10" else 0.9)}
    elif kind == "mass+10":
        fit_kw["mass"] = 1.1 * float(lg.mass)
    if "model" not in fit_kw:
        fit_kw["model"] = model
    return lg, fit_kw


def _targets(r) -> dict:
    """The fit's targets with a truth and an interval (fixed, given values are not targets)."""
    est = {**r.params, **r.combinations}
    return {n: est[n] for n in TARGETS if n in est and not getattr(est[n], "fixed", False)
            and est[n].truth is not None and est[n].ci95 is not None and est[n].value > 0}


def simultaneous(m: int) -> float:
    """How much wider than a 95% interval a Bonferroni interval of family-wise 95% over ``m``
    targets is: z(1 - 0.025 / m) / z(0.975) (1.37 for 7 targets)."""
    nd = NormalDist()
    return nd.inv_cdf(1 - 0.025 / max(m, 1)) / nd.inv_cdf(0.975)


def excess(r) -> dict[str, float]:
    """Per target, the truth's distance from the estimate over the 95% interval's half-width on
    its side, in log coordinates (the intervals are log-normal): above 1, outside."""
    out = {}
    for n, e in _targets(r).items():
        lo, hi = e.ci95
        d = math.log(e.truth / e.value)
        half = math.log(hi / e.value) if d > 0 else math.log(e.value / lo)
        out[n] = abs(d) / half if half > 0 else math.inf
    return out


def outside(r, family: bool = False) -> list[str]:
    """The targets whose truth is outside their 95% interval (``family``: outside the case's
    Bonferroni simultaneous intervals, `simultaneous` of its targets)."""
    x = excess(r)
    k = simultaneous(len(x)) if family else 1.0
    return [n for n, v in x.items() if v > k]


def _errors(r, family: bool = False) -> str:
    est = {**r.params, **r.combinations}
    out = []
    for n in outside(r, family):
        e = est[n]
        out.append(f"{n} {100 * (e.value / e.truth - 1):+.1f}%")
    return ", ".join(out)


def names_assumption(r, key: str) -> bool:
    """Whether the fit's verdict names the assumed value ``key`` (its plausible error moves a
    target beyond its interval, or it may explain the misfit)."""
    risks = (r.fit.get("assumptions") or {}).get("risks") or {}
    return key in risks.get("moves", {}) or (risks.get("misfit") or {}).get("assumption") == key


def run_case(kind: str, model: str, duration: float = 20.0, seed: int = 0, rate: float = 200.0,
             extra: dict | None = None) -> dict:
    """Fit plant ``kind`` of ``model`` and classify it (module docstring).

    Args:
        kind, model, duration, seed, rate: the plant (`plant`).
        extra: more keywords of the fit (e.g. ``per_wheel_gain=True``).

    Returns:
        A dict: outcome, cure, covered_with_cure, ratio (residual / noise), tests_passed, failing
        (the residual tests that failed), outside and outside_with_cure (targets with errors),
        the same for the Bonferroni intervals (``*_family``), excess and excess_with_cure (per
        target, the error over the interval's half-width), cure_ratio, cure_tests_passed,
        assumption_named, time_s.
    """
    t0 = time.perf_counter()
    lg, fit_kw = plant(kind, model, duration, seed, rate)
    fit_kw.update(extra or {})
    base = idf.fit(lg, progress=False, **fit_kw)
    rt = base.fit.get("residual_tests") if hasattr(base.fit, "get") else None
    failing = []
    if rt is not None:
        tests = rt["tests"] if isinstance(rt, dict) else getattr(rt, "tests", {})
        for name, t in tests.items():
            passed = t["passed"] if isinstance(t, dict) else getattr(t, "passed", None)
            if passed is False:
                failing.append(name)
    passed = None if rt is None else bool(rt["passed"] if isinstance(rt, dict) else rt.passed)
    out = outside(base, family=True)  # the case's verdict: Bonferroni simultaneous intervals
    row = dict(plant=kind, model=model, seed=seed, duration=duration, ratio=float(base.fit["residual_vs_expected"]),
               misfit=bool(base.misfit), tests_passed=passed, failing=failing, outside=_errors(base),
               cure=None, covered_with_cure=None, outside_with_cure="", verdict=list(base.verdict), named=False,
               outside_family=_errors(base, True), excess=excess(base), covered_with_cure_family=None,
               outside_with_cure_family="", excess_with_cure=None, cure_ratio=None, cure_tests_passed=None,
               assumption_named=None)
    lacks = base.misfit or passed is False
    cure_fit = None
    if lacks:
        s = idf.structure_search(lg, base, **{k: v for k, v in fit_kw.items() if k in ("geometry", "mass", "fix")})
        row["structure_verdict"] = s.verdict
        if s.chosen is not None:
            row["cure"] = s.chosen.flag
            row["named"] = True
            cure_fit = s.chosen.result
            if "--smoothing-std 100%" in s.verdict:  # the verdict's advice: the sharpness's uncertainty too
                row["cure"] += " --smoothing-std 100%"
                cure_fit = idf.fit(lg, progress=False, smoothing=float(cure_fit.fit["smoothing"]),
                                   assumption_std={"smoothing": 1.0},
                                   **{k: v for k, v in fit_kw.items() if k != "smoothing"})
    if kind in ASSUMED:
        row["assumption_named"] = all(names_assumption(base, k) for k in ASSUMED[kind])
    if kind in ASSUMED and row["cure"] is None:
        std = ASSUMED[kind]
        row["cure"] = "assumption_std=" + ",".join(f"{k}:{v:g}" for k, v in std.items())
        cure_fit = idf.fit(lg, progress=False, assumption_std=std, **fit_kw)
    if cure_fit is not None:
        row["covered_with_cure"] = outside(cure_fit) == []
        row["outside_with_cure"] = _errors(cure_fit)
        row["covered_with_cure_family"] = outside(cure_fit, True) == []
        row["outside_with_cure_family"] = _errors(cure_fit, True)
        row["excess_with_cure"] = excess(cure_fit)
        row["cure_ratio"] = float(cure_fit.fit["residual_vs_expected"])
        rc = cure_fit.fit.get("residual_tests") if hasattr(cure_fit.fit, "get") else None
        row["cure_tests_passed"] = None if rc is None else bool(rc["passed"])
    if not out:
        row["outcome"] = "covered"
    elif row["named"]:
        row["outcome"] = "flagged"
    elif kind in ASSUMED and row["assumption_named"]:
        row["outcome"] = "flagged; assumption named" if lacks else "'model fits'; assumption named"
    elif kind in ASSUMED and "assumed exact" in base.summary():
        row["outcome"] = "flagged; assumption listed" if lacks else "wrong, 'model fits'; assumption listed"
    elif lacks:
        row["outcome"] = "flagged, no cure"
    else:
        row["outcome"] = "CONFIDENT WRONG"
    row["time_s"] = time.perf_counter() - t0
    return row
