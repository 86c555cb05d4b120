"""``fit``: identify A, B, C and f (and nuisance parameters) from logs.

Pipeline (parse -> validate -> initial estimate -> refine -> uncertainty -> verdict), each stage
handing the next a dataclass:

1. ``_options``: the settings ([`FitOptions`][identification.FitOptions]), checked.
2. ``_data`` and ``_checks``: validate each log (units of the velocity field, duplicates,
   overrides of the metadata), estimate the sensor noise, cut shooting windows.
3. ``_setup``: free and fixed parameters; the closed-form weighted least squares of
   ``_regression`` (Savitzky-Golay zero-phase smoothing) for a start, unless
   ``initial="given"``.
4. ``_solver``: refinement of the simulation error by multiple shooting (``_model``, ``_lm``):
   parameters in log coordinates, window start states estimated with them, Levenberg-Marquardt
   with the exact forward-mode Jacobian (``method="lm"``, default) or optax L-BFGS / Adam on
   the same loss, jitted once per fit structure; windows are vmapped in chunks (shape buckets:
   a log of another duration reuses the compiled programs, ``_solver``), and in fleet mode
   (``per_log=True``) so are the logs. Friction-sharpness continuation: the sigmoid (4.2)
   starts ``CONTINUATION_FACTOR**2`` times softer and is sharpened in stages to the model's,
   which keeps gradients useful where wheels cross dphi = 0. RK4 substeps are chosen so that
   ``h * lambda <= H_LAMBDA`` for the stiffest friction mode (about ``N f k_s / (2 C)``,
   ``_substeps``), and re-checked at the solution.
5. ``_estimates`` (with ``_uncertainty``, ``_verdict``, ``_diagnosis``): the ``FitResult``,
   with the ``_context.FitContext`` that ``FitResult.validate`` needs.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np

from mecanum_jax import DataError, OptionError
from mecanum_jax.internal import MODELS, PAPER_SHARPNESS, Progress, check_model
from mecanum_jax.logs import Log

from ._checks import check_logs
from ._context import FitContext, LogIdentity, resolve_mass
from ._data import make_windows, modal_excitation, validate_log
from ._estimates import Run, build_results
from ._inputs import as_logs
from ._model import Spec
from ._options import FitOptions, check_known, options_from
from ._result import FitResult
from ._setup import setup_group
from ._solver import Solver, choose_chunk, stack
from ._substeps import H_LAMBDA as H_LAMBDA
from ._substeps import MAX_SUBSTEPS as MAX_SUBSTEPS
from ._substeps import n_substeps

CONTINUATION_FACTOR = 3.0  # sharpness ratio between continuation stages
STAGE_RTOL = 1e-4  # relative cost decrease ending an intermediate continuation stage
STAGE_MAX_ITER = 15


def choose_model(logs: Log | str | os.PathLike | Sequence[Log | str | os.PathLike],
                 model: str | None) -> tuple[str, str]:
    """The model to fit and why: ``--model`` if given, else the log's own, else 'rolling'.

    Args:
        logs: as for [`fit`][identification.fit] (logs, or paths read with the default options).
        model: 'paper', 'rolling', or None to choose.

    Raises:
        TypeError: ``logs`` is neither logs nor paths.
        OptionError: an unknown ``model``.

    Returns:
        ``(model, reason)``: the model's name and one line saying why it was chosen.
    """
    logs = as_logs(logs)
    if model is not None:
        check_model(model)
        return model, "chosen with --model"
    for lg in logs:
        m = (lg.truth or {}).get("model") or _meta_model(lg.metadata or {})
        if m in MODELS:
            return m, f"the log's metadata says it was produced by the {m!r} model"
    return "rolling", "the log does not name a model; 'rolling' is the physically right one for a robot on the ground"


def _meta_model(meta: dict) -> str | None:
    for rec in meta.values():
        if isinstance(rec, dict) and rec.get("model") in MODELS:
            return rec["model"]
    return None


def _log_smoothing(lg: Log):
    s = (lg.truth or {}).get("smoothing")
    for rec in (lg.metadata or {}).values():
        if s is None and isinstance(rec, dict) and "smoothing" in rec:
            s = rec["smoothing"]
    return s


def resolve_smoothing(logs: Sequence[Log], smoothing, warnings: list[str]) -> float:
    """The sharpness fitted: ``smoothing`` if given, else the one the log was simulated with."""
    if smoothing is not None:
        return float(PAPER_SHARPNESS if smoothing == "paper" else smoothing)
    for lg in logs:
        s = _log_smoothing(lg)
        if s is None:
            continue
        if s == "paper":
            return PAPER_SHARPNESS
        if s == "sign":
            warnings.append("the log was simulated with an exact sgn; fitting a sigmoid of "
                            "sharpness 100 instead")
            return 100.0
        try:
            return float(s)
        except (TypeError, ValueError):
            pass
    return PAPER_SHARPNESS


def fit(
    logs: Log | str | os.PathLike | Sequence[Log | str | os.PathLike],
    options: FitOptions | None = None,
    *,
    model: str | None = None,
    geometry: dict[str, float] | None = None,
    mass: float | str | None = None,
    fix: dict[str, float] | None = None,
    init: Any = None,
    **settings: Any,
) -> FitResult | list[FitResult]:
    """Fit the dynamics parameters to one or more logs.

    Args:
        logs: a [`mecanum_jax.logs.Log`][mecanum_jax.logs.Log] or several (``read_log`` output), or paths to
            logs (str or os.PathLike), read with ``read_log``'s default options.
        options: how to fit ([`FitOptions`][identification.FitOptions]); default ``FitOptions()``.
        model: 'paper' or 'rolling'; default: the model the log's metadata names, else 'rolling'.
        geometry: R, r, sx, sy [m], overriding the logs' metadata.
        mass: known total mass m_pc [kg] (fixes ``A = m_pc (R+r)^2 / 8``, (3.9)), or 'metadata'
            to take the logs' recorded mass. Never used unless given; not with ``fix["A"]``.
        fix: known values, e.g. ``{"C": 5e-4}`` or ``{"kt": 0.05}``; keys A, B, C, Nf, f
            (f needs A known, from ``fix`` or ``mass``), kt.
        init: starting guess (ModelParams or dict of A, B, C, Nf/f, kt); also the centre of the
            weak prior on directions the log does not determine.
        **settings: any field of [`FitOptions`][identification.FitOptions] (``window=0.5``, ``method="lbfgs"``, ...),
            applied over ``options``; ``sharpness=`` is the deprecated name of ``smoothing=``.

    Returns:
        A [`FitResult`][identification.FitResult] (a list of them with ``per_log=True``).

    Raises:
        TypeError: ``logs`` is neither logs nor paths (the message says what it takes).
        LogError: a path that cannot be read as a log.
        OptionError: a bad option or known value (the message names it and the allowed range).
        DataError: logs that cannot support the fit: the velocity field in other units than the
            positions, the same log given twice, no effort, too short (the message names the log).

    Note:
        The fit always runs in float64, inside ``jax.enable_x64(True)`` (a context: JAX's
        global configuration is left as it was). A float32 Gauss-Newton system of this
        conditioning (information spanning ten decades) loses the weak directions.

    Examples:
        A synthetic log of the paper's robot, and its parameters back:

        >>> import identification as idf
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> result = idf.fit(idf.synthetic_log(p, duration=10.0, seed=0))
        >>> abs(result.params["C"].value / float(p.C) - 1) < 0.01  # an Estimate: value, std, ci95
        True
        >>> result.fit["misfit"]
        False
    """
    logs = as_logs(logs)
    opts = options_from(options, settings).checked()
    check_known(geometry, mass, fix, init)
    with jax.enable_x64(True):
        return _fit(logs, opts, model, geometry, mass, fix, init)


def _fit(logs, opts: FitOptions, model, geometry, mass, fix, init):
    t_start = time.perf_counter()
    logs = [logs] if isinstance(logs, Log) else list(logs)
    if not logs:
        raise OptionError("logs", [], "must hold at least one log")
    choose_model(logs, model)  # a bad --model before the logs' errors
    return finish(solve(prepare(logs, opts, geometry), opts, model, geometry, mass, fix, init, t_start))


@dataclasses.dataclass
class Prepared:
    """The logs of a fit, validated, checked and grouped, and their windows once cut: what every
    fit of the same logs with the same grouping shares (the structure search's candidates).

    Attributes:
        logs: the logs. data: each one validated (``_data.validate_log``). check: the logs'
            checks (``_checks.check_logs``). groups: the validated logs per fitted group.
        per_log: the grouping. geometry: the geometry override the logs were validated with
            (R, r, sx, sy [m]) or None.
        cut: window length [s] -> the groups' shooting windows (`windows`).
    """

    logs: list[Log]
    data: list
    check: Any
    groups: list
    per_log: bool
    geometry: dict[str, float] | None
    cut: dict = dataclasses.field(default_factory=dict)

    def windows(self, window: float) -> list:
        """The groups' shooting windows of ``window`` seconds (cut once per length)."""
        if window not in self.cut:
            self.cut[window] = [make_windows(gr, window) for gr in self.groups]
        return self.cut[window]


@dataclasses.dataclass(frozen=True)
class Solved:
    """A fit's solution before its result is built (`finish` builds it).

    Attributes:
        run: the stages' output (``_estimates.Run``). prepared: the logs it fitted.
        geometry: the fit's geometry override. mass: its known-mass argument.
        context: what `resume` needs of the fit's setup.
        paused: the solver, warnings, cost history and substeps where its final stage paused
            (before the substeps' re-check), or None.
    """

    run: Run
    prepared: Prepared
    geometry: dict[str, float] | None
    mass: Any
    context: tuple = ()
    paused: tuple | None = None


def prepare(logs: Sequence[Log], opts: FitOptions, geometry) -> Prepared:
    """Validate, check and group the logs (the fit's per-log work, done once)."""
    logs = [logs] if isinstance(logs, Log) else list(logs)
    if not logs:
        raise OptionError("logs", [], "must hold at least one log")
    data = [validate_log(lg, geometry) for lg in logs]
    check = check_logs(logs, per_log=opts.per_log)
    groups = [[d] for d in data] if opts.per_log else [data]
    if not opts.per_log:
        g0 = data[0].geometry
        for d in data[1:]:
            if any(abs(d.geometry[k] - g0[k]) > 1e-9 for k in g0):
                raise DataError(f"{d.name}: geometry differs from {data[0].name}'s; fit them "
                                "with per_log=True (--per-log) or pass --geometry")
    return Prepared(logs, data, check, groups, opts.per_log, dict(geometry) if geometry else None)


def solve_prepared(prep: Prepared, options: FitOptions, *, model, geometry, mass, fix, init,
                   pause: float | None = None) -> Solved:
    """`fit`'s checks and refinement of prepared logs, the result not built (`finish`
    builds it; call both inside ``jax.enable_x64(True)``); ``pause``: as `solve`."""
    opts = options_from(options, {}).checked()
    check_known(geometry, mass, fix, init)
    return solve(prep, opts, model, geometry, mass, fix, init, pause=pause)


def solve(prep: Prepared, opts: FitOptions, model, geometry, mass, fix, init,
          t_start: float | None = None, pause: float | None = None) -> Solved:
    """The fit's setup and refinement on prepared logs (``opts`` checked, inside x64); with
    ``pause``, the final stage stops at a relative cost decrease below it (`resume`
    goes on to ``opts.rtol``)."""
    t_start = time.perf_counter() if t_start is None else t_start
    logs, data, check, groups = prep.logs, prep.data, prep.check, prep.groups
    chosen, reason = choose_model(logs, model)
    warnings: list[str] = []
    warnings += check.warnings
    sharp = resolve_smoothing(logs, opts.smoothing, warnings)
    setups = [setup_group(gr, chosen, sharp, mass, fix, init, opts, warnings) for gr in groups]
    names, fixed_names = setups[0].names, setups[0].fixed_names
    if any(s.names != names or s.fixed_names != fixed_names for s in setups):
        raise DataError("per-log fits need the same free parameters in every log "
                        "(e.g. all logs torque or all current)")
    win = prep.windows(opts.window)
    dt = data[0].dt
    n_sub = max(n_substeps(s.start, dt, sharp, chosen) for s in setups)
    hold = "zoh" if all(d.hold == "zoh" for d in data) else "linear"
    if hold == "linear" and any(d.hold == "zoh" for d in data):
        warnings.append("logs mix zero-order-hold and interpolated effort; using linear "
                        "interpolation for all")
    spec = Spec(chosen, names, fixed_names, hold, n_sub, win[0].L)
    # shape buckets: the windows in chunks of a size an earlier fit compiled, where one fits
    chunk = choose_chunk(max(w.y.shape[0] for w in win), spec, len(groups), len(fixed_names))
    fields, X0s = stack(win, setups, names, chosen, opts.g, chunk)
    solver = Solver.create(fields, X0s, spec, opts.method, dt, chunk)
    solver.lock(sharp)
    stages = ([sharp / CONTINUATION_FACTOR**2, sharp / CONTINUATION_FACTOR, sharp]
              if opts.continuation else [sharp])
    prog = Progress(opts.progress)
    history: list[float] = []
    for i, s in enumerate(stages):
        last = i == len(stages) - 1
        solver.run(s, opts.max_iter if last else STAGE_MAX_ITER, opts.rtol if last else STAGE_RTOL,
                   prog, f"stage {i + 1}/{len(stages)} smoothing {s:.3g}", history, pause=pause if last else None)
    context = (prep, opts, geometry, mass, groups, setups, win, chosen, reason, sharp, hold, check, t_start)
    paused = None
    if solver.paused is not None:  # where a resumed run goes on from: before the substeps' re-check
        paused = (dataclasses.replace(solver), list(warnings), list(history), n_sub)
    return _tail(solver, warnings, history, n_sub, context, prog, pause, paused)


def resume(solved: Solved, pause: float | None = None) -> Solved | None:
    """The fit that `solve` paused, run on to its ``rtol`` (or to a tighter ``pause``):
    the same fit, to the last bit, as one run to ``rtol`` (or ``pause``) from the start (None
    where it did not pause: then it is that fit)."""
    if solved.paused is None:
        return None
    solver, warnings, history, n_sub = solved.paused
    if pause is not None and solver.paused[2] < pause:  # it paused where that would have
        return solved
    solver, context = dataclasses.replace(solver), solved.context
    opts, sharp = context[1], context[9]
    prog = Progress(opts.progress)
    history, warnings = list(history), list(warnings)
    solver.resume(sharp, opts.max_iter, opts.rtol, prog, "resumed", history, pause=pause)
    paused = (dataclasses.replace(solver), list(warnings), list(history), n_sub) if solver.paused else None
    return _tail(solver, warnings, history, n_sub, context, prog, pause, paused)


def _tail(solver, warnings, history, n_sub, context, prog, pause, paused) -> Solved:
    """The fit's substep re-check at the solution, and its `Solved`."""
    prep, opts, geometry, mass, groups, setups, win, chosen, reason, sharp, hold, check, t_start = context
    dt = prep.data[0].dt
    # re-check the substeps at the solution (C may have moved a lot from the start)
    need = max(n_substeps(v, dt, sharp, chosen) for v in solver.values())
    if need > n_sub:
        warnings.append(f"substeps raised from {n_sub} to {need} for the fitted stiffness")
        solver = solver.with_substeps(need)
        solver.run(sharp, opts.max_iter, opts.rtol, prog, "refine (more substeps)", history, pause=pause)
    prog.done()
    run = Run(
        solver=solver, groups=groups, setups=setups, windows=win, model=chosen, reason=reason,
        sharpness=sharp, hold=hold, warnings=warnings,
        unreliable=check.unreliable if opts.per_log else [sum(check.unreliable, [])],
        history=history, options=opts, elapsed=time.perf_counter() - t_start,
        excitation=[modal_excitation(np.concatenate([d.dphi for d in gr])) for gr in groups],
    )
    return Solved(run, prep, geometry, mass, context, paused)


def finish(solved: Solved) -> FitResult | list[FitResult]:
    """The fit's results (``_estimates.build_results``) with the context they keep."""
    run, prep, geometry, mass = solved.run, solved.prepared, solved.geometry, solved.mass
    logs, opts, chosen, sharp, solver = prep.logs, run.options, run.model, run.sharpness, run.solver
    dt, setups = prep.data[0].dt, run.setups
    results = build_results(run)
    log_groups = [[lg] for lg in logs] if opts.per_log else [logs]
    for r, st, lgs, v in zip(results, setups, log_groups, solver.values(), strict=True):
        r.context = FitContext(  # what FitResult.validate needs
            model=chosen, sharpness=sharp, n_sub=solver.spec.n_sub, dt=dt, g=opts.g,
            geometry=dict(st.geometry), override=dict(geometry) if geometry else None,
            values=dict(v), nominal={**st.prior, **st.fixed}, mass=resolve_mass(mass, lgs),
            training=tuple(LogIdentity.of(lg) for lg in lgs))
    return results if opts.per_log else results[0]
