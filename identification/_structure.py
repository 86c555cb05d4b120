"""Structure search: which of the fit's own extensions explains a misfit.

When a fit misfits (``FitResult.misfit``) or fails its residual tests
(``FitResult.fit["residual_tests"]["passed"]``, where the fit has them), the model lacks
something. The fit already has the usual cures as options: viscous friction (one for the robot
or one per wheel), an effort delay, an effort bias per wheel, a friction torque per wheel, the
other model of ``mecanum_jax.MODELS``, and a sharper friction sigmoid.
[`structure_search`][identification.structure_search] fits each of them once (the table
[`EXTENSIONS`][identification.EXTENSIONS], one [`Extension`][identification.Extension] each), the same logs, windows and
settings as the base fit, started from the base fit's values, and ranks them.

The criterion is BIC on the effective number of observations,

    BIC = n_eff ln(s^2) + k ln(n_eff),     n_eff = n (1 - rho) / (1 + rho),

with ``s`` the RMS residual over what the sensor noise explains (``residual / noise``), ``k``
the fitted global parameters, ``n`` the residuals (4 per sample) and ``rho`` the lag-1
autocorrelation of the residuals of the best-fitting candidate (clipped to [0, 0.99]): a
residual that is correlated over samples carries fewer independent observations, and counting
every sample would make any extra parameter pay for itself. BIC rather than AIC because the
candidates are nested around the base model and BIC is consistent (with enough data it picks
the true structure, where AIC keeps preferring a larger one); BIC rather than the simulation
error on held-out windows because that needs a refit per fold and candidate (several times the
cost) where BIC needs nothing beyond the candidate's one fit. Each candidate's ``Delta BIC`` to
the base fit is reported with its ``residual / noise``, its residual tests (where the fit has
them) and how far it moves each target (A, B, C, f and the combinations) from the base fit, in
percent and in the base fit's standard deviations.

A candidate *explains* the misfit when its fit neither misfits nor fails its residual tests;
of those, the one of lowest BIC is named (``StructureSearch.chosen``), with its flag of
``mecanum-jax identify``. With ``mode="auto"`` its fit is adopted (and the verdict says so);
``mode="report"`` only reports: a fit never changes its model behind the user's back.

Cheap candidates: the logs are validated, checked and cut into windows once
(``_fit.prepare``) and every candidate fits the same windows (so the same shape buckets and,
for the structures an earlier fit compiled, the same compiled programs), started from the base
fit's values without the regression or the sharpness continuation (the other model from its
own closed-form estimate, with the base fit's continuation: the base's values are another
model's, and a start there can end in another minimum). Each candidate's final stage pauses at a relative cost
decrease of ``DECIDED_RTOL`` (1e-4); a candidate that then misfits at more than ``DECIDED``
(twice) the misfit threshold is decided (it explains nothing, so it cannot be chosen, and more
iterations would move its row by about that fraction of its cost) and stops there; the others go
on to ``SEARCH_RTOL`` (1e-6; the ranking needs the cost to about 1e-3). A row is computed
from its fit's solution alone (``_ranking``: the residuals, the effort-noise response, the residual
tests, the targets' values; one residual evaluation of the log, where the whole result, with
its covariance, noise-model intervals and sensitivities, takes about forty). Only the chosen
one is finished: its paused run goes on to the base fit's tolerance (the same iterates, to the
last bit, as one fit to that tolerance from the same start: its numbers are those of the plain
fit with its flag) and its whole result is built. The per-wheel viscous candidate (which
contains the scalar one) is fitted only when the scalar one took at least 10% off the misfit
without explaining it.

Cost (``benchmarks/structure_cost.py``, ``benchmarks/RESULTS.md``), on 20 s logs at 200 Hz of
a viscous and a delayed plant, each model, side by side with one default fit in one process:
the search of seven candidates takes 3.8-4.5 times a warm fit (a process that fitted and
searched a log of those shapes before; six candidates took 3.1-4.2), and 3-5.6 times a cold one
in a fresh process, where each candidate compiles its structure's programs once (most of the
cold cost). A candidate whose substep count differs from the one compiled before (the sharper
sigmoid, a wheel's friction, the other model, on another log) compiles again: a search of
another log in the same process took 4-14 fits.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np

from mecanum_jax import MODELS, MecanumError, OptionError
from mecanum_jax.logs import Log

from ._assumption_verdict import misfit_assumption
from ._fit import finish, prepare, resume, solve_prepared
from ._inputs import as_logs
from ._options import FitOptions
from ._params import COMBINATIONS, PHYSICAL
from ._ranking import Ranking, ranking
from ._result import FitResult, jsonable
from ._verdict import MISFIT_HINT, MISFIT_RATIO

MODES = ("off", "report", "auto")  # --structure: no search, report only, adopt the best
SHARPER = 4.0  # the sharper-friction candidate's sigmoid: this many times the base's
# a sharper sigmoid that passes the tests is a guess of the sharpness (one e-fold either way):
# the verdict's advice to put its uncertainty in the intervals
SMOOTHING_STD_FLAG = "--smoothing-std 100%"
SEARCH_RTOL = 1e-6  # where the candidates pause (ranking needs the cost to ~1e-3); the chosen one goes on
DECIDED_RTOL = 1e-4  # where a candidate is first looked at: one misfitting by DECIDED x the threshold stops
DECIDED = 2.0  # ... (it explains nothing and cannot be chosen); the others go on to SEARCH_RTOL
PARTIAL = 0.1  # an extension containing another is fitted only when that one took 10% off the misfit
RHO_MAX = 0.99  # lag-1 autocorrelation clip of the effective number of observations
TARGETS = (*PHYSICAL, *COMBINATIONS)


@dataclasses.dataclass(frozen=True)
class Extension:
    """One candidate extension of the fitted model.

    Attributes:
        name: how the table names it.
        option: the [`FitOptions`][identification.FitOptions] field it sets, or 'model' (the other model) or
            'smoothing' (a sharper friction sigmoid).
        value: the value it sets (None: chosen from the base fit).
        added: global parameters it adds to the fit [1].
        after: the extension it contains, or None: fitted only when that one did not explain
            the misfit but took at least ``PARTIAL`` (10%) off the residual / noise.
    """

    name: str
    option: str
    value: Any
    added: int
    after: str | None = None


EXTENSIONS = (
    Extension("viscous", "viscous", "scalar", 1),
    Extension("viscous per wheel", "viscous", "wheel", 4, after="viscous"),
    Extension("delay", "delay", True, 1),
    Extension("bias", "bias", True, 4),
    Extension("per-wheel f", "per_wheel_f", True, 3),
    Extension("per-wheel gain", "per_wheel_gain", True, 3),
    Extension("other model", "model", None, 0),
    Extension("sharper friction", "smoothing", None, 0),
)
"""The candidate extensions [`structure_search`][identification.structure_search] fits, in the order of its table:
viscous
friction (one ``b`` [N m s/rad], then one per wheel), an effort delay [s], an effort bias per
wheel [N m], a friction torque per wheel [N m], a relative effort gain per wheel (their product
1), the other model, a sharper friction sigmoid."""


@dataclasses.dataclass
class StructureCandidate:
    """One row of the structure table: the base fit with one extension.

    Attributes:
        name: the extension ([`Extension.name`][identification.Extension]; 'base' for the base fit).
        flag: the ``mecanum-jax identify`` option that fits it ('' for the base fit).
        parameters: global parameters fitted [1].
        residual_vs_noise: RMS residual over what the sensor noise explains [1].
        misfit: whether the fit misfits.
        tests_passed: whether its residual tests pass (None where the fit has none).
        bic: BIC on the effective observations minus the base fit's [1] (module docstring).
        moves: per target, ``(value - base) / base`` [1].
        sigmas: per target, ``(value - base) / base std`` [1] (None where the base has none).
        time_s: wall time of its fit [s] (the chosen one's: with going on to the base's tolerance).
        error: why the fit failed, or None.
        result: its [`FitResult`][identification.FitResult] (not in the JSON): the base's and the
            chosen candidate's only; None for the others (fitted only as far as their row needs).
    """

    name: str
    flag: str
    parameters: int
    residual_vs_noise: float = math.inf
    misfit: bool = True
    tests_passed: bool | None = None
    bic: float = math.inf
    moves: dict[str, float] = dataclasses.field(default_factory=dict)
    sigmas: dict[str, float | None] = dataclasses.field(default_factory=dict)
    time_s: float = 0.0
    error: str | None = None
    result: FitResult | None = dataclasses.field(default=None, repr=False)

    @property
    def explains(self) -> bool:
        """Whether its fit neither misfits nor fails its residual tests."""
        return self.error is None and not self.misfit and self.tests_passed is not False

    def largest_move(self) -> str:
        """The target it moves most (in base standard deviations, else in percent), as text."""
        if not self.moves:
            return "-"
        key = max(self.moves, key=lambda k: (abs(self.sigmas.get(k) or 0.0), abs(self.moves[k])))
        sd = self.sigmas.get(key)
        return f"{key} {100 * self.moves[key]:+.3g}%" + (f" ({sd:+.3g} sd)" if sd is not None else "")

    def to_dict(self) -> dict[str, Any]:
        return {"extension": self.name, "flag": self.flag, "parameters": self.parameters,
                "residual_vs_noise": self.residual_vs_noise, "misfit": self.misfit,
                "residual_tests_passed": self.tests_passed, "delta_bic": self.bic,
                "explains": self.explains, "moves": self.moves, "moves_sd": self.sigmas,
                "time_s": self.time_s, "error": self.error}


@dataclasses.dataclass
class StructureSearch:
    """What [`structure_search`][identification.structure_search] found.

    Attributes:
        mode: 'report' or 'auto'.
        ran: whether the search ran (only where the base fit misfits or fails its residual
            tests, unless forced).
        reason: why it ran or did not.
        base: the base fit's row.
        candidates: one row per extension fitted, in the order of [`EXTENSIONS`][identification.EXTENSIONS].
        chosen: the explaining candidate of lowest BIC, or None.
        adopted: whether its fit was adopted (``mode="auto"``).
        n_eff: effective number of observations of the BIC [1].
        time_s: wall time of the search [s] (the base fit's is ``base.time_s``).
        verdict: one line: the flag that explains the misfit, or that none does.
    """

    mode: str
    ran: bool
    reason: str
    base: StructureCandidate
    candidates: list[StructureCandidate]
    chosen: StructureCandidate | None
    adopted: bool
    n_eff: float
    time_s: float
    verdict: str

    @property
    def result(self) -> FitResult | None:
        """The fit to report: the chosen candidate's where adopted, else the base fit's."""
        return self.chosen.result if self.adopted and self.chosen is not None else self.base.result

    def to_dict(self) -> dict[str, Any]:
        """The JSON's ``structure`` block."""
        return jsonable({
            "mode": self.mode, "ran": self.ran, "reason": self.reason,
            "criterion": "BIC on the effective observations n_eff = n (1 - rho) / (1 + rho)",
            "n_eff": self.n_eff, "base": self.base.to_dict(),
            "candidates": [c.to_dict() for c in self.candidates],
            "chosen": self.chosen.flag if self.chosen is not None else None,
            "adopted": self.adopted, "time_s": self.time_s, "verdict": self.verdict})

    def summary(self) -> str:
        """The table and the verdict line (empty where the search did not run)."""
        if not self.ran:
            return ""
        head = (f"{'extension':19s} {'flag':23s} {'params':>6s} {'resid/noise':>11s} {'tests':>5s} "
                f"{'dBIC':>10s}  largest target move")
        lines = [f"structure search ({self.reason}; {self.time_s:.1f} s; Delta BIC on {self.n_eff:.3g} "
                 "effective observations, lower is better):", head, "-" * len(head)]
        for c in [self.base, *self.candidates]:
            tests = "-" if c.tests_passed is None else "pass" if c.tests_passed else "FAIL"
            if c.error is not None:
                lines.append(f"{c.name:19s} {c.flag or '-':23s} {'':>6s} failed: {c.error}")
                continue
            mark = " <" if c is self.chosen else ""
            lines.append(f"{c.name:19s} {c.flag or '-':23s} {c.parameters:6d} {c.residual_vs_noise:11.3g} "
                         f"{tests:>5s} {c.bic:10.4g}  {c.largest_move() if c is not self.base else '-'}{mark}")
        lines.append(f"structure: {self.verdict}")
        return "\n".join(lines)


def flag_of(ext: Extension, value: Any) -> str:
    """The ``mecanum-jax identify`` option that fits ``ext`` at ``value``."""
    opt = "--" + ext.option.replace("_", "-")
    if value is True:
        return opt
    return f"{opt} {value:g}" if isinstance(value, float) else f"{opt} {value}"


def tests_passed(result: FitResult) -> bool | None:
    """The fit's residual tests' verdict (``fit["residual_tests"]["passed"]``), None if absent."""
    tests = result.fit.get("residual_tests") if hasattr(result.fit, "get") else None
    if tests is None:
        return None
    try:
        passed = tests["passed"]
    except (KeyError, TypeError, IndexError):
        passed = getattr(tests, "passed", None)
    return None if passed is None else bool(passed)


def needs_search(result: FitResult) -> bool:
    """Whether the fit says its model lacks something: a misfit or failed residual tests."""
    return result.misfit or tests_passed(result) is False


def _options_of(base: FitResult) -> FitOptions:
    """The base fit's settings, read back from its metrics (window, method, smoothing and the
    extensions its free parameters show)."""
    names = set(base.fit["interval_inflation"])
    viscous = "wheel" if "b1" in names else "scalar" if "b" in names else None
    return FitOptions(window=float(base.fit["window_s"]), method=str(base.fit["method"]),
                      smoothing=float(base.fit["smoothing"]), viscous=viscous,
                      bias="bias1" in names, delay="delay" in names, per_wheel_f="Nf1" in names,
                      per_wheel_gain="gain1" in names)


def _known_of(base: FitResult) -> tuple[float | None, dict[str, float]]:
    """``mass`` and ``fix`` of the base fit, read back from what it held fixed."""
    ctx = base.context
    mass = ctx.mass if ctx is not None else None
    fix: dict[str, float] = {}
    everything = {**base.params, **base.combinations}
    for k in ("A", "B", "C", "Nf", "kt"):
        e = everything.get(k)
        if e is not None and e.fixed and not (k == "A" and mass is not None):
            fix[k] = float(e.value)
    if not (everything.get("A") and everything["A"].fixed):
        mass = None
    return mass, fix


def _start(base: FitResult, fix: dict[str, float]) -> dict[str, float]:
    """The candidates' starting values: the base fit's A, B, C, N f (and kt where fitted)."""
    v = base.fit["fitted_values"]
    free = set(base.fit["interval_inflation"])
    out = {k: float(v[k]) for k in ("A", "B", "C", "kt") if k in v and (k != "kt" or k in free)}
    wheels = [v[k] for k in ("Nf1", "Nf2", "Nf3", "Nf4") if k in v]
    out["Nf"] = float(v["Nf"]) if "Nf" in v else float(np.mean(wheels))
    return {k: x for k, x in out.items() if k not in fix and x > 0 and math.isfinite(x)}


def _applies(ext: Extension, opts: FitOptions) -> bool:
    if ext.option in ("model", "smoothing"):
        return True
    have = getattr(opts, ext.option)
    if ext.option == "viscous":
        return have is None or (have == "scalar" and ext.value == "wheel")
    return not have


def _row(name: str, flag: str, r: FitResult, base: FitResult | None, t: float) -> StructureCandidate:
    """The table row of a whole fit (the base's, the chosen candidate's)."""
    k = len(r.fit["interval_inflation"])
    now = {key: e.value for key, e in {**r.params, **r.combinations}.items()}
    return _moved(StructureCandidate(name, flag, k, float(r.fit["residual_vs_expected"]), r.misfit,
                                     tests_passed(r), time_s=t, result=r), now, base)


def _ranked_row(name: str, flag: str, rk: Ranking, base: FitResult, t: float) -> StructureCandidate:
    """The table row of a candidate fitted only as far as the ranking needs (``_ranking``)."""
    return _moved(StructureCandidate(name, flag, rk.parameters, rk.residual_vs_expected, rk.misfit,
                                     rk.tests_passed, time_s=t), rk.values, base)


def _moved(c: StructureCandidate, now: dict[str, float], base: FitResult | None) -> StructureCandidate:
    """``c`` with how far it moves each target from ``base`` (values ``now``)."""
    if base is not None:
        was = {**base.params, **base.combinations}
        for key in TARGETS:
            b, e = was.get(key), now.get(key)
            if b is None or e is None or b.fixed or not b.identified or b.value == 0:
                continue
            c.moves[key] = (e - b.value) / abs(b.value)
            c.sigmas[key] = (e - b.value) / b.std if b.std else None
    return c


def _worth_extending(name: str, rows: list[StructureCandidate], base: StructureCandidate) -> bool:
    """Whether the extension ``name`` was fitted, did not explain the misfit, but took at least
    ``PARTIAL`` off the residual / noise: only then is one containing it worth a fit."""
    c = next((c for c in rows if c.name == name), None)
    return (c is not None and c.error is None and not c.explains
            and c.residual_vs_noise <= (1.0 - PARTIAL) * base.residual_vs_noise)


def _decided(rk: Ranking) -> bool:
    """Whether a candidate's fit misfits so far beyond the threshold (``DECIDED`` times) that no
    more iterations would make it explain the misfit: its row is read where it is."""
    return rk.misfit and rk.residual_vs_expected > DECIDED * MISFIT_RATIO


def _rho(rho: float) -> float:
    rho = float(rho)
    return min(max(rho, 0.0), RHO_MAX) if math.isfinite(rho) else RHO_MAX


def structure_search(
    logs: Log | Sequence[Log],
    base: FitResult,
    options: FitOptions | None = None,
    *,
    mode: str = "report",
    geometry: dict[str, float] | None = None,
    mass: float | str | None = None,
    fix: dict[str, float] | None = None,
    force: bool = False,
    extensions: Sequence[str] | None = None,
) -> StructureSearch:
    """Fit the model's candidate extensions where the base fit says the model lacks something.

    Each extension of [`EXTENSIONS`][identification.EXTENSIONS] that the base fit lacks is fitted to the same logs
    (module docstring: the table, the criterion and the verdict). The base fit's verdict line
    of the misfit is completed with the finding, and ``base.structure`` (and, where adopted,
    the chosen fit's) is set to the search.

    Args:
        logs: the logs the base fit was made of (the same [`mecanum_jax.logs.Log`][mecanum_jax.logs.Log] objects,
            or equal ones).
        base: the fit to extend (a [`identification.fit`][identification.fit] result of one parameter set).
        options: the base fit's settings (default: read back from ``base``: its window,
            method, smoothing and extensions).
        mode: 'report' (fit and rank the candidates, change nothing) or 'auto' (also adopt the
            chosen candidate's fit: [`StructureSearch.result`][identification.StructureSearch.result]).
        geometry: the base fit's geometry override (R, r, sx, sy [m]; default: the one it used).
        mass: the base fit's known mass [kg] (default: read back from ``base``).
        fix: the base fit's known values (default: read back from ``base``).
        force: search even where the base fit fits and passes its residual tests.
        extensions: the names of the extensions to try ([`Extension.name`][identification.Extension]; default all of
            [`EXTENSIONS`][identification.EXTENSIONS]).

    Returns:
        The [`StructureSearch`][identification.StructureSearch] (``ran`` False, with no candidates, where the base fit
        needs no search).

    Raises:
        TypeError: ``base`` is not a [`FitResult`][identification.FitResult] of ``identification.fit``.
        OptionError: an unknown ``mode`` or extension name.
    """
    if mode not in ("report", "auto"):
        raise OptionError("mode", mode, "must be 'report' or 'auto'")
    known = [e.name for e in EXTENSIONS]
    for name in extensions or ():
        if name not in known:
            raise OptionError("extensions", name, "unknown extension (use " + ", ".join(map(repr, known)) + ")")
    if not isinstance(base, FitResult) or base.context is None:
        raise TypeError("base must be a FitResult made by identification.fit")
    logs = as_logs(logs)
    t0 = time.perf_counter()
    opts = (options if options is not None else _options_of(base)).replace(progress=False)
    read_mass, read_fix = _known_of(base)
    mass = read_mass if mass is None and fix is None else mass
    fix = read_fix if fix is None else fix
    if geometry is None:
        geometry = base.context.override
    base_row = _row("base", "", base, None, float(base.fit["time_s"]))
    misfit, failed = base.misfit, base_row.tests_passed is False
    if not (misfit or failed or force):
        return StructureSearch(mode, False, "the model fits and its residual tests pass", base_row,
                               [], None, False, math.nan, 0.0, "not run: the model fits")
    reason = ("the base fit misfits: residual / noise "
              f"{base_row.residual_vs_noise:.3g}" if misfit else
              "the base fit fails its residual tests" if failed else "asked for")
    start = _start(base, fix)
    with jax.enable_x64(True):
        rows, chosen, n_eff = _search(logs, base, base_row, opts, geometry, mass, fix, start, extensions)
    if chosen is not None:
        text = (f"the misfit is explained by {chosen.flag} (residual / noise "
                f"{base_row.residual_vs_noise:.3g} -> {chosen.residual_vs_noise:.3g})")
        if not misfit:
            text = (f"the failed residual tests are explained by {chosen.flag} (residual / noise "
                    f"{base_row.residual_vs_noise:.3g} -> {chosen.residual_vs_noise:.3g})")
        if chosen.name == "sharper friction":
            text += (f"; a sigmoid only approximates a friction that switches this fast (exact Coulomb?): add "
                     f"{SMOOTHING_STD_FLAG} to hold the sharpness's uncertainty in the intervals")
    else:
        tried = [c for c in rows if c.error is None]
        closest = min(tried, key=lambda c: c.bic) if tried else None
        text = "none of the extensions tried explains it"
        cause = misfit_assumption(base)
        if closest is not None:
            text += (f" (the closest, {closest.flag}, takes residual / noise "
                     f"{base_row.residual_vs_noise:.3g} -> {closest.residual_vs_noise:.3g})")
        text += (f": an assumed value may be wrong, {cause}" if cause is not None else
                 ": the model lacks something the fit has no option for (or an assumed value is wrong: "
                 "the geometry, the mass, kt)")
    adopted = mode == "auto" and chosen is not None
    search = StructureSearch(mode, True, reason, base_row, rows, chosen, adopted, n_eff,
                             time.perf_counter() - t0, text)
    _complete_verdict(base, text)
    base.structure = search
    if adopted:
        chosen.result.structure = search
        chosen.result.verdict.append(f"structure: adopted {chosen.flag} (--structure auto): the "
                                     f"base fit misfit at residual / noise {base_row.residual_vs_noise:.3g}")
    return search


def _search(logs, base, base_row, opts, geometry, mass, fix, start, extensions):
    """Fit the candidates (each as far as its row needs), rank them, give the chosen one its whole
    fit. The logs are validated and cut once; every candidate reuses them, and the compiled
    programs of its structure where an earlier fit compiled them."""
    prep = prepare(logs, opts, geometry)
    pause = SEARCH_RTOL if SEARCH_RTOL > opts.rtol else None  # the candidates stop there; the chosen goes on
    first = DECIDED_RTOL if pause is not None and opts.method == "lm" else pause  # where each is first ranked
    rows: list[StructureCandidate] = []
    rho = {id(base_row): base.fit["residual_autocorrelation"]}
    jobs: dict[str, tuple] = {}  # flag -> the candidate's options, model, start and solution
    for ext in EXTENSIONS:
        if extensions is not None and ext.name not in extensions:
            continue
        if not _applies(ext, opts):
            continue
        if ext.after is not None and not _worth_extending(ext.after, rows, base_row):
            continue
        model, init = base.model, start
        changes = {"initial": "given", "continuation": False}
        if ext.option == "model":  # its own closed-form start: the base's values are another model's
            others = [m for m in MODELS if m != base.model]
            if not others:
                continue
            value = model = others[0]
            changes, init = {"initial": "regression"}, None
        elif ext.option == "smoothing":
            value = float(SHARPER * base.fit["smoothing"])
            changes["smoothing"] = value
        else:
            value = ext.value
            changes[ext.option] = value
        flag = flag_of(ext, value)
        t = time.perf_counter()
        o = opts.replace(**changes)
        try:
            solved = solve_prepared(prep, o, model=model, geometry=geometry, mass=mass, fix=fix or None,
                                    init=init, pause=first)
            rk = ranking(solved.run)
            if first != pause and not _decided(rk):  # on to where the ranking is read
                solved = resume(solved, pause) or solve_prepared(
                    prep, o, model=model, geometry=geometry, mass=mass, fix=fix or None, init=init, pause=pause)
                rk = ranking(solved.run)
        except (MecanumError, ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
            rows.append(StructureCandidate(ext.name, flag, len(base.fit["interval_inflation"]) + ext.added,
                                           time_s=time.perf_counter() - t,
                                           error=f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"))
            continue
        rows.append(_ranked_row(ext.name, flag, rk, base, time.perf_counter() - t))
        rho[id(rows[-1])] = rk.rho1
        jobs[flag] = (o, model, init, solved)
    fitted = [c for c in [base_row, *rows] if c.error is None]
    n = 4 * float(base.fit["samples"])
    best = min(fitted, key=lambda c: c.residual_vs_noise)
    r1 = _rho(rho[id(best)])
    n_eff = max(n * (1.0 - r1) / (1.0 + r1), 2.0)

    def bic(c: StructureCandidate) -> float:
        s2 = max(c.residual_vs_noise, 1e-300) ** 2
        return n_eff * math.log(s2) + c.parameters * math.log(n_eff)

    b0 = bic(base_row)
    for c in fitted:
        c.bic = bic(c) - b0
    explaining = [c for c in rows if c.explains]
    chosen = min(explaining, key=lambda c: c.bic) if explaining else None
    if chosen is not None:  # its whole fit: converged as the base was, or built from its solution
        o, model, init, solved = jobs[chosen.flag]
        t = time.perf_counter()
        if pause is not None:  # on from where it paused, else (optax) again to the base's tolerance
            solved = resume(solved) or solve_prepared(prep, o, model=model, geometry=geometry, mass=mass,
                                                      fix=fix or None, init=init)
        refined = _row(chosen.name, chosen.flag, finish(solved), base, chosen.time_s + time.perf_counter() - t)
        refined.bic = bic(refined) - b0
        rows[rows.index(chosen)] = chosen = refined
    return rows, chosen, n_eff


def _complete_verdict(base: FitResult, text: str) -> None:
    """Put the finding in the base fit's misfit line (in place of the hint to search), or add it."""
    for i, line in enumerate(base.verdict):
        if MISFIT_HINT in line:
            base.verdict[i] = line.replace(MISFIT_HINT, f": {text}")
            return
    base.verdict.append(f"structure: {text}")
