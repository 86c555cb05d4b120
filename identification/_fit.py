"""``fit``: identify A, B, C and f (and nuisance parameters) from logs.

Pipeline (parse -> validate -> initial estimate -> refine -> uncertainty -> verdict):

1. ``_data``: validate each log, estimate the sensor noise, cut shooting windows.
2. ``_regression``: closed-form weighted least squares on the inverse dynamics (Savitzky-Golay
   zero-phase smoothing) for a starting point, unless ``initial="given"``.
3. Refinement of the simulation error by multiple shooting (``_model``, ``_lm``): parameters
   in log coordinates, window start states estimated with them, Levenberg-Marquardt with the
   exact forward-mode Jacobian (``method="lm"``, default) or optax L-BFGS / Adam on the same
   loss. The update is jitted once per fit structure; windows are vmapped; in fleet mode
   (``per_log=True``) so are the logs. Friction-sharpness continuation: the sigmoid (4.2)
   starts ``CONTINUATION_FACTOR**2`` times softer and is sharpened in stages to the model's,
   which keeps gradients useful where wheels cross dphi = 0. RK4 substeps are chosen so that
   ``h * lambda <= H_LAMBDA`` for the stiffest friction mode (PAPER_NOTES: about
   ``N f k_s / (2 C)``), and re-checked at the solution.
4. ``_uncertainty``, ``_verdict``, ``_result``.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import PAPER_SHARPNESS
from mecanum_jax.logs import Log

from . import _lm
from ._data import LogData, make_windows, modal_excitation, validate_log
from ._model import LOG_PARAMS, Spec
from ._regression import regression

H_LAMBDA = 0.25  # RK4 step x stiffest rate: local error ~ (0.25)^5 / 120 ~ 1e-5 of the mode
MAX_SUBSTEPS = 64
CONTINUATION_FACTOR = 3.0  # sharpness ratio between continuation stages
STAGE_RTOL = 1e-4  # relative cost decrease ending an intermediate continuation stage
STAGE_MAX_ITER = 15
LAMBDA0 = 1e-3
REGRESSION_TRUST = 0.5  # use a regression value as start only when its rel. std is below this
DEFAULT_PRIOR = {  # start of last resort: the paper's robot (Section 4), used where nothing else
    "A": 1.125e-3, "B": 1.7917e-4, "C": 5e-4, "Nf": 0.017658, "kt": 1.0,
}


def choose_model(logs: Sequence[Log], model: str | None) -> tuple[str, str]:
    """The model to fit and why: ``--model`` if given, else the log's own, else 'rolling'."""
    if model is not None:
        mj._dynamics.check_model(model)
        return model, "chosen with --model"
    for lg in logs:
        m = (lg.truth or {}).get("model") or _meta_model(lg.metadata or {})
        if m in ("paper", "rolling"):
            return m, f"the log's metadata says it was produced by the {m!r} model"
    return "rolling", "the log does not name a model; 'rolling' is the physically right one for a robot on the ground"


def _meta_model(meta: dict) -> str | None:
    for rec in meta.values():
        if isinstance(rec, dict) and rec.get("model") in ("paper", "rolling"):
            return rec["model"]
    return None


def _sharpness(logs: Sequence[Log], sharpness, warnings: list[str]) -> float:
    if sharpness is not None:
        return float(PAPER_SHARPNESS if sharpness == "paper" else sharpness)
    for lg in logs:
        s = (lg.truth or {}).get("smoothing")
        if s is None:
            for rec in (lg.metadata or {}).values():
                if isinstance(rec, dict) and "smoothing" in rec:
                    s = rec["smoothing"]
                    break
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


def _init_values(init) -> dict[str, float]:
    if init is None:
        return {}
    if isinstance(init, mj.ModelParams):
        d = {k: float(np.mean(np.asarray(getattr(init, k)))) for k in ("A", "B", "C")}
        d["Nf"] = float(np.mean(np.asarray(mj.normal_force(init) * init.f)))
        return d
    d = {k: float(v) for k, v in dict(init).items()}
    return d


def _n_substeps(values: dict, k: float, dt: float, sharp: float, model: str) -> int:
    nf = max(values.get("Nf", 0.0), *(values.get(f"Nf{i}", 0.0) for i in range(1, 5)))
    if model == "paper":
        inertia = values["C"]
    else:
        inertia = min(2 * values["A"] + values["C"], 4 * values["B"] + values["C"])
    lam = nf * sharp / (2.0 * inertia)
    if "b" in values or "b1" in values:
        b = max(abs(values.get("b", 0.0)), *(abs(values.get(f"b{i}", 0.0)) for i in range(1, 5)))
        lam += b / inertia
    return int(min(MAX_SUBSTEPS, max(1, math.ceil(dt * lam / H_LAMBDA))))


class _Progress:
    def __init__(self, enabled: bool, stream=None):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def update(self, stage: str, it: int, max_iter: int, loss: float, lam: float):
        if not self.enabled:
            return
        n = 20
        fill = int(n * min(it, max_iter) / max_iter)
        bar = "#" * fill + "." * (n - fill)
        self.stream.write(f"\r  {stage} [{bar}] iter {it:3d}  loss {loss:.6e}  "
                          f"lambda {lam:.1e}  {time.perf_counter() - self.t0:5.1f} s ")
        self.stream.flush()

    def done(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def fit(
    logs: Log | Sequence[Log],
    *,
    model: str | None = None,
    geometry: dict[str, float] | None = None,
    mass: float | str | None = None,
    fix: dict[str, float] | None = None,
    init: Any = None,
    initial: str = "regression",
    window: float = 1.0,
    sharpness: float | str | None = None,
    continuation: bool = True,
    effort_scale: bool | None = None,
    bias: bool = False,
    viscous: str | None = None,
    per_wheel_f: bool = False,
    delay: bool = False,
    per_log: bool = False,
    method: str = "lm",
    max_iter: int = 100,
    rtol: float = 1e-10,
    g: float = 9.81,
    progress: bool = False,
):
    """Fit the dynamics parameters to one or more logs.

    Args:
        logs: a :class:`~mecanum_jax.logs._log.Log` or several (``read_log`` output).
        model: 'paper' or 'rolling'; default: the model the log's metadata names, else 'rolling'.
        geometry: R, r, sx, sy [m], overriding the logs' metadata.
        mass: known total mass m_pc [kg] (fixes ``A = m_pc (R+r)^2 / 8``), or 'metadata' to take
            the logs' recorded mass. Never used unless given.
        fix: known values, e.g. ``{"C": 5e-4}`` or ``{"kt": 0.05}``; keys A, B, C, Nf, f
            (f needs A known), kt.
        init: starting guess (ModelParams or dict of A, B, C, Nf/f, kt); also the centre of the
            weak prior on directions the log does not determine.
        initial: 'regression' (closed form first; default) or 'given' (start from ``init``).
        window: shooting-window length [s].
        sharpness: friction sigmoid sharpness of the model fitted; default the log's (the
            paper's 10 when it does not say).
        continuation: sharpen the friction sigmoid in stages.
        effort_scale: fit a torque constant ``kt`` (effort x kt = torque); default: when the
            logs' effort is a current.
        bias: fit a constant effort bias per wheel.
        viscous: None, 'scalar' or 'wheel': fit viscous friction b dphi.
        per_wheel_f: fit ``N f`` per wheel.
        delay: fit a constant delay between the logged effort and the motion (0 to one sample
            period).
        per_log: fleet mode: one parameter set per log, all logs in one vmapped run (returns
            a list); default one set shared by all logs.
        method: 'lm' (Levenberg-Marquardt, exact Jacobian), 'lbfgs' or 'adam' (optax).
        max_iter: iterations of the final stage.
        rtol: stop when an accepted step lowers the cost by less than this fraction.
        g: gravity [m/s^2].
        progress: print a progress line with the loss to stderr.

    Returns:
        A :class:`~identification.FitResult` (a list of them with ``per_log=True``).

    Raises:
        ValueError: bad logs or options (the message names the log or the option).

    Note:
        The fit always runs in float64, inside ``jax.enable_x64(True)`` (a context: JAX's
        global configuration is left as it was). A float32 Gauss-Newton system of this
        conditioning (information spanning ten decades) loses the weak directions.
    """
    with jax.enable_x64(True):
        return _fit(logs, model=model, geometry=geometry, mass=mass, fix=fix, init=init,
                    initial=initial, window=window, sharpness=sharpness,
                    continuation=continuation, effort_scale=effort_scale, bias=bias,
                    viscous=viscous, per_wheel_f=per_wheel_f, delay=delay, per_log=per_log,
                    method=method, max_iter=max_iter, rtol=rtol, g=g, progress=progress)


def _fit(logs, *, model, geometry, mass, fix, init, initial, window, sharpness, continuation,
         effort_scale, bias, viscous, per_wheel_f, delay, per_log, method, max_iter, rtol, g,
         progress):
    t_start = time.perf_counter()
    logs = [logs] if isinstance(logs, Log) else list(logs)
    if not logs:
        raise ValueError("no logs given")
    if initial not in ("regression", "given"):
        raise ValueError(f"initial must be 'regression' or 'given', got {initial!r}")
    if method not in ("lm", "lbfgs", "adam"):
        raise ValueError(f"method must be 'lm', 'lbfgs' or 'adam', got {method!r}")
    if viscous not in (None, "scalar", "wheel"):
        raise ValueError(f"viscous must be None, 'scalar' or 'wheel', got {viscous!r}")
    if not window > 0:
        raise ValueError(f"window must be positive, got {window}")
    chosen, reason = choose_model(logs, model)
    warnings: list[str] = []
    data = [validate_log(lg, geometry) for lg in logs]
    sharp = _sharpness(logs, sharpness, warnings)
    groups = [[d] for d in data] if per_log else [data]
    if not per_log:
        g0 = data[0].geometry
        for d in data[1:]:
            if any(abs(d.geometry[k] - g0[k]) > 1e-9 for k in g0):
                raise ValueError(f"{d.name}: geometry differs from {data[0].name}'s; fit them "
                                 "with per_log=True (--per-log) or pass --geometry")
    setup = [_setup(gr, chosen, mass, fix, init, initial, effort_scale, bias, viscous,
                    per_wheel_f, sharp, g, warnings, delay) for gr in groups]
    names, fixed_names = setup[0]["names"], setup[0]["fixed_names"]
    if any(s["names"] != names or s["fixed_names"] != fixed_names for s in setup):
        raise ValueError("per-log fits need the same free parameters in every log "
                         "(e.g. all logs torque or all current)")
    win = [make_windows(gr, window) for gr in groups]
    k = data[0].geometry["R"] + data[0].geometry["r"]
    dt = data[0].dt
    n_sub = max(_n_substeps(s["start"], k, dt, sharp, chosen) for s in setup)
    hold = "zoh" if all(d.hold == "zoh" for d in data) else "linear"
    if hold == "linear" and any(d.hold == "zoh" for d in data):
        warnings.append("logs mix zero-order-hold and interpolated effort; using linear "
                        "interpolation for all")
    problem, X0 = _stack(win, setup, names, chosen, sharp, g)
    solver = _Solver(problem, X0, names, fixed_names, chosen, hold, n_sub, win[0].L, method, dt)
    solver.lock(sharp)
    stages = [sharp / CONTINUATION_FACTOR**2, sharp / CONTINUATION_FACTOR, sharp] if continuation else [sharp]
    prog = _Progress(progress)
    history = []
    for i, s in enumerate(stages):
        last = i == len(stages) - 1
        solver.run(s, max_iter if last else STAGE_MAX_ITER, rtol if last else STAGE_RTOL,
                   prog, f"stage {i + 1}/{len(stages)} sharpness {s:.3g}", history)
    # re-check the substeps at the solution (C may have moved a lot from the start)
    finals = solver.values()
    need = max(_n_substeps(v, k, dt, sharp, chosen) for v in finals)
    if need > n_sub:
        warnings.append(f"substeps raised from {n_sub} to {need} for the fitted stiffness")
        solver = solver.with_substeps(need)
        solver.run(sharp, max_iter, rtol, prog, "refine (more substeps)", history)
        n_sub = need
    prog.done()
    from ._result import build_results

    results = build_results(
        solver=solver, groups=groups, setup=setup, windows=win, model=chosen, reason=reason,
        sharp=sharp, n_sub=n_sub, hold=hold, warnings=warnings, history=history, g=g,
        elapsed=time.perf_counter() - t_start, method=method,
        excitation=[modal_excitation(np.concatenate([d.dphi for d in gr]), gr[0].geometry)
                    for gr in groups],
    )
    return results if per_log else results[0]


def _setup(group: list[LogData], model, mass, fix, init, initial, effort_scale, bias, viscous,
           per_wheel_f, sharp, g, warnings, delay=False):
    """Free and fixed parameters and the starting values of one group of logs."""
    geo = group[0].geometry
    k = geo["R"] + geo["r"]
    fixed: dict[str, float] = {}
    if mass is not None:
        if mass == "metadata":
            ms = [d.mass for d in group]
            if any(m is None for m in ms):
                bad = next(d.name for d in group if d.mass is None)
                raise ValueError(f"{bad}: --mass metadata given but the log records no mass")
            m = float(np.mean(ms))
        else:
            try:
                m = float(mass)
            except (TypeError, ValueError) as e:
                raise ValueError(f"mass must be a number [kg] or 'metadata', got {mass!r}") from e
        if not (m > 0 and math.isfinite(m)):
            raise ValueError(f"mass must be positive, got {m}")
        fixed["A"] = m * k**2 / 8.0  # (3.9)
    for key, val in (fix or {}).items():
        if key not in ("A", "B", "C", "Nf", "f", "kt"):
            raise ValueError(f"--fix: unknown parameter {key!r} (use A, B, C, Nf, f or kt)")
        val = float(val)
        if not (val > 0 and math.isfinite(val)):
            raise ValueError(f"--fix: {key} must be positive, got {val}")
        if key == "f":
            if "A" not in fixed:
                raise ValueError("--fix f needs A known (--mass or --fix A=...); fix Nf instead")
            fixed["Nf"] = val * 2.0 * fixed["A"] * g / k**2  # N f with N = 2 A g / k^2 (3.47)
        else:
            fixed[key] = val
    current = any(d.effort_kind == "current" for d in group)
    fit_kt = current if effort_scale is None else bool(effort_scale)
    names = ["A", "B", "C"] + ([f"Nf{i}" for i in range(1, 5)] if per_wheel_f else ["Nf"])
    if fit_kt:
        names.append("kt")
    if bias:
        names += [f"bias{i}" for i in range(1, 5)]
        for d in group:
            for i in range(4):
                if np.all(d.dphi[:, i] > 0) or np.all(d.dphi[:, i] < 0):
                    warnings.append(f"{d.name}: wheel {i + 1} never reverses, so its effort bias "
                                    "is confounded with its friction")
    if viscous == "scalar":
        names.append("b")
    elif viscous == "wheel":
        names += [f"b{i}" for i in range(1, 5)]
    if delay:
        names.append("delay")
    if per_wheel_f and "Nf" in fixed:
        v = fixed.pop("Nf")
        for i in range(1, 5):
            fixed[f"Nf{i}"] = v
    if not fit_kt:
        fixed.setdefault("kt", 1.0)
    names = [n for n in names if n not in fixed]
    prior = dict(DEFAULT_PRIOR)
    prior.update(_init_values(init))
    if "f" in prior and "Nf" not in _init_values(init) and "A" in prior:
        prior["Nf"] = prior["f"] * 2.0 * prior["A"] * g / k**2
    for i in range(1, 5):
        prior.setdefault(f"Nf{i}", prior["Nf"])
    tau_rms = float(np.sqrt(np.mean(np.concatenate([d.tau for d in group]) ** 2)))
    rate_rms = float(np.sqrt(np.mean(np.concatenate([d.dphi for d in group]) ** 2)))
    scales = {f"bias{i}": tau_rms * prior.get("kt", 1.0) for i in range(1, 5)}
    scales.update({n: prior["Nf"] / max(rate_rms, 1e-9) for n in ["b"] + [f"b{i}" for i in range(1, 5)]})
    scales["delay"] = group[0].dt
    start = {n: (prior[n] if n in LOG_PARAMS else 0.0) for n in names}
    reg = None
    if initial == "regression":
        absolute = any(n in fixed for n in ("A", "B", "C", "Nf"))
        reg_names = [n for n in names if not (n == "kt" and not absolute) and n != "delay"]
        reg_fixed = dict(fixed)
        if "kt" in names and not absolute:
            reg_fixed["kt"] = prior["kt"]
            warnings.append("the torque constant scales A, B, C and Nf together: it cannot be "
                            "identified without --mass or --fix C=...")
        pri = {n: prior[n] for n in reg_names if n in LOG_PARAMS}
        for _ in range(2):  # second pass re-centres the ridge on the first pass's positive values
            reg = regression(group, model, sharp, tuple(reg_names), reg_fixed, pri, scales)
            val = reg.as_dict()
            pri = {n: (val[n] if val[n] > 0 and math.isfinite(val[n]) else pri[n]) for n in pri}
        for i, n in enumerate(reg.names):
            v = reg.value[i]
            if n in LOG_PARAMS:
                if v > 0 and math.isfinite(v) and reg.rel_std[i] < REGRESSION_TRUST:
                    start[n] = float(v)
                elif v > 0 and math.isfinite(v):
                    start[n] = float(pri[n])
            elif math.isfinite(v):
                start[n] = float(v)
    return {"names": tuple(names), "fixed_names": tuple(fixed), "fixed": fixed,
            "start": {**start, **fixed}, "geometry": geo,
            "scales": scales, "regression": reg, "prior": prior}


def _stack(win, setup, names, model, sharp, g):
    """Stack the groups' windows (padded to equal counts) into one :class:`_lm.Problem`."""
    Wmax = max(w.y.shape[0] for w in win)
    fields = {k: [] for k in _lm.Problem._fields if k not in ("dt", "sharp")}
    X0s = []
    for w, s, in zip(win, setup, strict=True):
        n = w.y.shape[0]
        padn = Wmax - n

        def pad(a, n=n, padn=padn):
            return np.concatenate([a, np.zeros((padn,) + a.shape[1:])]) if padn else a

        fields["y"].append(pad(w.y))
        fields["tau"].append(pad(w.tau))
        fields["weight"].append(pad(w.weight))
        fields["pad"].append(np.concatenate([np.zeros(n), np.ones(padn)]))
        refs = np.array([s["start"][nm] if nm in LOG_PARAMS else s["scales"][nm] for nm in names])
        z0 = np.array([0.0 if nm in LOG_PARAMS else s["start"][nm] / s["scales"][nm] for nm in names])
        fields["refs"].append(refs)
        fields["z_prior"].append(z0)
        fields["prior_prec"].append(np.eye(len(names)) / _lm.PRIOR_LOG_STD**2)
        fields["fixed"].append(np.array([s["fixed"][nm] for nm in s["fixed"]], float))
        gm = s["geometry"]
        fields["geo"].append(np.array([gm["R"], gm["r"], gm["sx"], gm["sy"], g], float))
        X0 = pad(w.x0)
        if model == "rolling":
            X0 = np.stack([X0.sum(1), -X0[:, 0] + X0[:, 1] + X0[:, 2] - X0[:, 3],
                           -X0[:, 0] + X0[:, 1] - X0[:, 2] + X0[:, 3]], axis=1)
        X0s.append(X0)
    return fields, X0s


# The jitted updates live at module level, keyed on the static Spec, so a second fit with the
# same structure and shapes reuses the compiled code (the "warm" case of the benchmark).
def _ne_one(z, X0, pr, spec):
    r, J = _lm.linearize(z, X0, pr, spec)
    return _lm.normal_equations(z, r, J, pr, len(spec.names)), r, J


def _solve_one(ne, lam):
    dz, dX = _lm.schur_solve(ne, lam)
    return dz, dX, _lm.predicted_decrease(ne, dz, dX)


_solve_batched = jax.jit(jax.vmap(_solve_one))


@functools.partial(jax.jit, static_argnames="spec")
def _ne_batched(z, X0, pr, spec):
    return jax.vmap(functools.partial(_ne_one, spec=spec))(z, X0, pr)


@functools.partial(jax.jit, static_argnames="spec")
def _cost_batched(z, X0, pr, spec):
    return jax.vmap(functools.partial(_lm.cost, spec=spec))(z, X0, pr)


def _select(ok, a, b):
    """a where ok (per group, leading axis) else b."""
    return jnp.where(ok.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)


class _Solver:
    """Runs the optimiser on the stacked problem; holds the current iterate."""

    def __init__(self, fields, X0s, names, fixed_names, model, hold, n_sub, L, method, dt):
        self.fields, self.X0s = fields, X0s
        self.names, self.fixed_names = tuple(names), tuple(fixed_names)
        self.model, self.hold, self.n_sub, self.L, self.method = model, hold, n_sub, L, method
        self.dt = float(dt)
        self.spec = Spec(model, self.names, self.fixed_names, hold, n_sub, L)
        self.z = jnp.asarray(np.stack(fields["z_prior"]))
        self.X0 = jnp.asarray(np.stack(X0s))
        self.iterations = 0
        self.locked = [np.zeros((len(self.names), 0)) for _ in X0s]
        self.converged = False
        self._compile()

    def _problem(self, sharp) -> _lm.Problem:
        G = len(self.fields["y"])
        pr = {k: jnp.asarray(np.stack(v)) for k, v in self.fields.items()}
        return _lm.Problem(dt=jnp.full((G,), self.dt), sharp=jnp.full((G,), float(sharp)), **pr)

    def _compile(self):
        spec = self.spec
        self._ne_full = functools.partial(_ne_batched, spec=spec)
        self._ne = lambda z, X0, pr: self._ne_full(z, X0, pr)[0]  # noqa: E731
        self._lin = lambda z, X0, pr: self._ne_full(z, X0, pr)[1:]  # noqa: E731
        self._cost = functools.partial(_cost_batched, spec=spec)

    def lock(self, sharp) -> np.ndarray:
        """Lock the directions the log does not determine at the start; returns (G,) counts."""
        pr = self._problem(sharp)
        ne = self._ne(self.z, self.X0, pr)
        P = len(self.names)
        precs, counts, self.locked = [], [], []
        for gi in range(self.z.shape[0]):
            Hll = np.asarray(ne.Hll[gi])
            Hgl = np.asarray(ne.Hgl[gi])
            info = (np.asarray(ne.Hgg[gi]) - np.asarray(pr.prior_prec[gi])
                    - np.einsum("wpx,wxq->pq", Hgl, np.linalg.solve(Hll, np.swapaxes(Hgl, 1, 2))))
            prec, weak, V = _lm.lock_precision(info, P, _lm.LOCK_REL_STD, _lm.LOCK_STD)
            precs.append(prec)
            self.locked.append(V[:, weak])
            counts.append(int(np.sum(np.asarray(weak))))
        self.fields["prior_prec"] = precs
        return np.array(counts)

    def with_substeps(self, n_sub):
        new = _Solver.__new__(_Solver)
        new.__dict__.update(self.__dict__)
        new.n_sub = n_sub
        new.spec = Spec(self.model, self.names, self.fixed_names, self.hold, n_sub, self.L)
        new._compile()
        return new

    def values(self) -> list[dict[str, float]]:
        """Physical values of all parameters of each group (NumPy)."""
        out = []
        z = np.asarray(self.z)
        for gi in range(z.shape[0]):
            refs = self.fields["refs"][gi]
            v = {n: float(refs[i] * (np.exp(z[gi, i]) if lg else z[gi, i]))
                 for i, (n, lg) in enumerate(zip(self.names, self.spec.is_log, strict=True))}
            v.update({n: float(self.fields["fixed"][gi][j]) for j, n in enumerate(self.fixed_names)})
            out.append(v)
        return out

    def run(self, sharp, max_iter, rtol, prog, label, history):
        if self.method == "lm":
            self._run_lm(sharp, max_iter, rtol, prog, label, history)
        else:
            self._run_optax(sharp, max_iter, rtol, prog, label, history)

    def _run_lm(self, sharp, max_iter, rtol, prog, label, history):
        pr = self._problem(sharp)
        G = self.z.shape[0]
        z, X0 = self.z, self.X0
        lam = jnp.full((G,), LAMBDA0)
        ne = self._ne(z, X0, pr)
        done = np.zeros(G, bool)
        self.converged = False
        for it in range(1, max_iter + 1):
            # the trial point is linearised at once: accepted steps (the usual case) need no
            # second pass, and one compiled function serves both the cost and the Jacobian
            dz, dX, pred = _solve_batched(ne, lam)
            ne_t = self._ne(z + dz, X0 + dX, pr)
            c_old, c_new = ne.cost, ne_t.cost
            ok = np.asarray(jnp.isfinite(c_new) & (c_new < c_old)) & ~done
            rel = np.asarray((c_old - c_new) / jnp.maximum(c_old, 1e-300))
            rho = np.asarray((c_old - c_new) / jnp.maximum(pred, 1e-300))
            okj = jnp.asarray(ok)
            z = jnp.where(okj[:, None], z + dz, z)
            X0 = jnp.where(okj[:, None, None], X0 + dX, X0)
            ne = jax.tree.map(functools.partial(_select, okj), ne_t, ne)
            lam_np = np.asarray(lam)
            # Nielsen's update on success, fourfold on failure
            shrink = np.maximum(1.0 / 3.0, 1.0 - (2.0 * np.clip(rho, 0, 1) - 1.0) ** 3)
            lam_np = np.where(ok, np.maximum(lam_np * shrink, 1e-12), np.where(done, lam_np, lam_np * 4.0))
            lam = jnp.asarray(lam_np)
            self.iterations += 1
            step_small = np.asarray(jnp.max(jnp.abs(dz), axis=1)) < 1e-12
            done |= (ok & (rel < rtol)) | (lam_np > 1e10) | (~ok & step_small)
            c = float(np.sum(np.asarray(ne.cost)))
            history.append(c)
            prog.update(label, it, max_iter, c, float(np.max(lam_np)))
            if done.all():
                self.converged = True
                break
        self.z, self.X0 = z, X0

    def _run_optax(self, sharp, max_iter, rtol, prog, label, history):
        import optax

        pr = self._problem(sharp)
        G, P = self.z.shape
        shapeX = self.X0.shape[1:]

        def loss(x):
            z = x[:, :P]
            X0 = x[:, P:].reshape((G,) + shapeX)
            return jnp.sum(self._cost(z, X0, pr))

        x = jnp.concatenate([self.z, self.X0.reshape(G, -1)], axis=1)
        c0 = float(loss(x))
        scale = max(c0, 1e-300)
        f = lambda x: loss(x) / scale  # noqa: E731
        opt = optax.lbfgs() if self.method == "lbfgs" else optax.adam(1e-2)
        state = opt.init(x)
        vg = optax.value_and_grad_from_state(f) if self.method == "lbfgs" else jax.value_and_grad(f)

        @jax.jit
        def update(x, state):
            if self.method == "lbfgs":
                v, gr = vg(x, state=state)
                u, state = opt.update(gr, state, x, value=v, grad=gr, value_fn=f)
            else:
                v, gr = vg(x)
                u, state = opt.update(gr, state, x)
            return optax.apply_updates(x, u), state, v

        prev = None
        self.converged = False
        for it in range(1, max_iter + 1):
            x, state, v = update(x, state)
            v = float(v) * scale
            self.iterations += 1
            history.append(v)
            prog.update(label, it, max_iter, v, 0.0)
            if prev is not None and abs(prev - v) < rtol * max(abs(prev), 1e-300):
                self.converged = True
                break
            prev = v
        self.z = x[:, :P]
        self.X0 = x[:, P:].reshape((G,) + shapeX)
