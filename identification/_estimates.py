"""From the solver's solution to [`FitResult`][identification.FitResult]: estimates, intervals, metrics.

At the solution the residuals and exact Jacobian (``Solver.linearize``) give the covariance of
the fit coordinates (``_uncertainty``); every reported quantity (A, B, C, f, the combinations
2A+C, 4B+C, N f, the nuisance parameters) is a function of them, and its covariance follows by
the chain rule (forward-mode Jacobian of ``_derived``). Identifiability, the misfit test and
the per-wheel diagnosis are in ``_verdict`` and ``_diagnosis``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

from . import _lm
from ._assumption_verdict import assumption_verdict
from ._assumptions import assumptions_at
from ._data import LogData, Windows
from ._diagnosis import effort_channels
from ._extremes import extreme_quantities, extreme_warning, not_determined
from ._model import model_of, values_of
from ._noise_scores import effort_noise_residuals, excess, meat_for, wheel_effort_noise
from ._options import FitOptions
from ._params import (
    COMBINATIONS,
    FRICTION,
    FRICTION_KEYS,
    PHYSICAL,
    fixed_quantities,
    kind,
    normal_force,
    positive,
)
from ._residuals import amend_verdict, residual_tests
from ._result import Estimate, FitMetrics, FitResult
from ._setup import Setup
from ._solver import Solver
from ._uncertainty import covariance, interval, model_error_note, t_quantile
from ._verdict import IDENTIFIED_REL_STD, excitation_notes, fisher_directions, misfit, verdict

BASE = PHYSICAL  # A, B, C and the friction fields


@dataclasses.dataclass(frozen=True)
class Run:
    """Everything the fit's stages produced, handed to `build_results`.

    Attributes:
        solver: the solver at the solution. groups: validated logs per group.
        setups, windows: per group. model, reason: the model fitted and why.
        sharpness: friction sharpness fitted. hold: effort hold used.
        warnings: gathered messages. unreliable: per group, why its estimates are unreliable.
        history: cost per iteration. options: the settings. elapsed: seconds.
        excitation: per group, RMS of the modal wheel rates.
    """

    solver: Solver
    groups: list[list[LogData]]
    setups: list[Setup]
    windows: list[Windows]
    model: str
    reason: str
    sharpness: float
    hold: str
    warnings: list[str]
    unreliable: list[list[str]]
    history: list[float]
    options: FitOptions
    elapsed: float
    excitation: list[dict[str, float]]


def _derived(z, refs, fixed, geo, spec, names_out):
    """Reported quantities (log of the positive ones) as a function of z."""
    v = values_of(z, refs, fixed, spec)
    p, _, _ = model_of(v, geo)
    q = {"A": p.A, "B": p.B, "C": p.C, "2A+C": 2 * p.A + p.C, "4B+C": 4 * p.B + p.C}
    for t in FRICTION:  # each field (its mean over the wheels) and its torque
        f = jnp.atleast_1d(getattr(p, t.field))
        q[t.field] = jnp.mean(f)
        q[t.key] = t.torque(jnp.mean(f), normal_force(p.A, geo[0], geo[1], geo[4]))
        if f.shape[0] == 4:
            q.update(dict(zip(t.wheel_fields, (f[i] for i in range(4)), strict=True)))
    q.update({n: v[n] for n in v if kind(n) == "nuisance"})
    if "gain1" in v:  # the fourth relative gain: the four multiply to 1
        q["gain4"] = 1.0 / (v["gain1"] * v["gain2"] * v["gain3"])
    return jnp.stack([jnp.log(q[n]) if positive(n) else q[n] for n in names_out])


@functools.partial(jax.jit, static_argnames=("spec", "names_out"))
def _derived_and_jacobian(z, refs, fixed, geo, spec, names_out):
    f = lambda zz: _derived(zz, refs, fixed, geo, spec, names_out)  # noqa: E731
    return f(z), jax.jacfwd(f)(z)


def _derived_at(z, refs, fixed, geo, spec, names_out):
    return np.asarray(_derived_and_jacobian(z, refs, fixed, geo, spec=spec, names_out=names_out)[0])


def _model_params(v: dict, geo: dict, g: float) -> mj.ModelParams:
    """The estimate as ModelParams (NumPy leaves), effort scale and bias left out."""
    p, _, _ = model_of(v, (geo["R"], geo["r"], geo["sx"], geo["sy"], g))
    return jax.tree.map(np.asarray, p)


def build_results(run: Run) -> list[FitResult]:
    """Estimates, intervals, verdict and metrics of every group (see [`FitResult`][identification.FitResult])."""
    with np.errstate(all="ignore"):  # degenerate fits (a misfit model) give inf stds: fine
        return _build(run)


def _build(run: Run) -> list[FitResult]:
    solver = run.solver
    pr = solver.problem(run.sharpness)
    r_all, J_all = (np.asarray(a) for a in solver.linearize(pr))
    warnings = list(run.warnings)
    if not np.all(np.isfinite(J_all)):
        warnings.append("the Jacobian is not finite at the solution (parameters at extreme "
                        "values): its non-finite entries count as no information")
        J_all = np.nan_to_num(J_all, nan=0.0, posinf=0.0, neginf=0.0)
    r_all = np.nan_to_num(r_all, nan=0.0, posinf=0.0, neginf=0.0)
    noise_r = effort_noise_residuals(solver, pr, run.groups, run.windows)
    spec = solver.spec
    P = len(spec.names)
    values_all = solver.values()
    out = []
    for gi, (gr, st, win) in enumerate(zip(run.groups, run.setups, run.windows, strict=True)):
        W = win.y.shape[0]
        r, J = r_all[gi, :W], J_all[gi, :W]
        cv = covariance(r, J, np.zeros(W), P, effort_meat=meat_for(
            solver, pr, gi, W, np.array([wheel_effort_noise(gr[i]) for i in win.log_index])),
            excess=excess(r, None if noise_r is None else noise_r[gi, :W], win.weight,
                          float(np.sqrt(np.mean([d.sigma**2 for d in gr])))))
        refs, fixed, geo, z = (np.asarray(a)[gi] for a in (pr.refs, pr.fixed, pr.geo, solver.z))
        extra = [k for t in FRICTION if spec.has(t.wheel_keys[0]) for k in t.wheel_fields]
        extra += [n for n in spec.names if kind(n) == "nuisance"] + (["gain4"] if spec.has("gain1") else [])
        if "kt" in spec.fixed and "kt" not in extra and any(d.effort_kind == "current" for d in gr):
            extra.append("kt")
        qnames = list(BASE) + extra + list(COMBINATIONS)
        qv, Jq = (np.asarray(a) for a in _derived_and_jacobian(z, refs, fixed, geo, spec=spec,
                                                               names_out=tuple(qnames)))
        ext = extreme_quantities(qnames, qv, Jq, z, list(spec.names), spec.is_log, positive)
        Jq = np.nan_to_num(Jq)
        covq = (Jq @ cv.cov @ Jq.T if np.all(np.isfinite(cv.cov))
                else np.full((len(qnames), len(qnames)), np.inf))
        asm = assumptions_at(solver, pr, gi, W, cv, Jq, qv, qnames, run, functools.partial(
            _derived_at, z, refs, spec=spec, names_out=tuple(qnames)), Jl=J[..., P:])
        covq = covq + asm.added
        sd = np.sqrt(np.maximum(np.diag(covq), 0.0))
        truth = _truth(gr, run.options.g)
        fixed_q = fixed_quantities(spec.fixed)
        rel_ids = _identifiability(cv, Jq, qnames, spec, refs)
        q95 = t_quantile(0.975, cv.t_dof)
        est = {}
        for i, n in enumerate(qnames):
            lg = positive(n)
            val = float(np.exp(qv[i])) if lg else float(qv[i])
            rel = float(sd[i]) if lg else float(sd[i] / max(abs(val), 1e-300))
            if n in ext and n not in fixed_q:  # a symptom of the misfit, not an estimate
                est[n] = Estimate(math.nan, None, None, False, truth.get(n), reason=ext[n], extreme=True)
                continue
            if n in fixed_q:
                est[n] = Estimate(val, 0.0, [val, val], True, truth.get(n), fixed=True, rel_std=0.0)
                continue
            std = val * float(sd[i]) if lg else float(sd[i])
            if rel_ids[i] < IDENTIFIED_REL_STD and rel < IDENTIFIED_REL_STD:
                est[n] = Estimate(val, std, interval(val, float(sd[i]) if lg else None, std, lg, q95),
                                  True, truth.get(n), rel_std=rel)
            else:
                est[n] = Estimate(val, None, None, False, truth.get(n), rel_std=rel,
                                  reason=not_determined(max(rel, float(rel_ids[i])), IDENTIFIED_REL_STD))

        def phys_cov(names, qnames=qnames, est=est, covq=covq):
            idx = [qnames.index(n) for n in names]
            sc = np.array([est[n].value if positive(n) else 1.0 for n in names])
            return covq[np.ix_(idx, idx)] * np.outer(sc, sc)

        # the JSON's covariance holds model parameters only (what `montecarlo --from-fit`
        # samples); the nuisance parameters' joint covariance goes to fit["covariance_all"]
        cnames = [n for n in BASE if est[n].identified and not est[n].fixed]
        allnames = [n for n in list(BASE) + extra + list(FRICTION_KEYS) if est[n].identified and not est[n].fixed]
        gwarn = warnings + [w for w in [extreme_warning(z, list(spec.names), spec.is_log, run.model,
                                                        [m for m in mj.MODELS if m != run.model])] if w]
        y = win.y
        res = r.reshape(W, -1, 4) / win.weight[:, :, None]
        rms = float(np.sqrt(np.mean(res**2)))
        noise = float(np.sqrt(np.mean([d.sigma_raw**2 for d in gr])))
        proc = _noise_response(noise_r, r_all, gi, W, win)
        expected = math.sqrt(noise**2 + proc**2)
        tests = residual_tests(res, y, win.tau, gr[0].dt, noise, None if noise_r is None else (
            noise_r[gi, :W] - r_all[gi, :W]).reshape(W, -1, 4) / win.weight[:, :, None], run.sharpness)
        ratio_exp = rms / expected if expected > 0 else math.inf
        bad = misfit(ratio_exp, rms, float(np.sqrt(np.mean(y**2))))
        v = values_all[gi]
        channels = effort_channels(gr, run.model, run.sharpness, v) if bad else None
        lines = amend_verdict(verdict(est, excitation_notes(run.excitation[gi], run.model), run.model, bad,
                                      ratio_exp, channels.findings if channels else [], run.unreliable[gi]), tests)
        lines += model_error_note(cv)
        lines += assumption_verdict(asm, est, ratio_exp, bad)
        metrics = FitMetrics(
            rms_rate_error=rms,
            r2=1.0 - float(np.sum(res**2)) / float(np.sum((y - y.reshape(-1, 4).mean(0)) ** 2)),
            noise_std=noise, residual_vs_noise=rms / noise if noise > 0 else math.inf,
            effort_noise_response=proc, residual_vs_expected=ratio_exp, misfit=bad,
            residual_variance_ratio=cv.s2, residual_autocorrelation=cv.rho1,
            covariance_method=cv.method,
            interval_inflation=dict(zip(spec.names, cv.inflation.tolist(), strict=True)),
            iterations=solver.iterations, converged=solver.converged, time_s=run.elapsed,
            method=run.options.method, windows=int(W), window_s=win.L * gr[0].dt,
            substeps=spec.n_sub, smoothing=run.sharpness, hold=run.hold,
            logs=[d.name for d in gr], samples=int(sum(len(d.t) for d in gr)),
            fisher_directions=fisher_directions(cv.information, z, refs, spec),
            verdict=lines, truth=truth or None,
            initial=st.regression.as_dict() if st.regression is not None else None,
            fitted_values=v, cost_history=[float(c) for c in run.history[-50:]],
            excitation_rms=run.excitation[gi],
            covariance_all={"names": allnames, "matrix": phys_cov(allnames).tolist()},
            wheel_rms_error=np.sqrt(np.mean(res**2, axis=(0, 1))).tolist(),
            effort_channels=channels.to_dict() if channels else None,
            unreliable=list(run.unreliable[gi]),
            residual_tests=tests,
            assumptions=asm.to_dict(),
        )
        out.append(FitResult(
            model=run.model, model_reason=run.reason, geometry=dict(gr[0].geometry),
            params={n: est[n] for n in list(BASE) + extra},
            combinations={n: est[n] for n in COMBINATIONS}, covariance_names=cnames,
            covariance=phys_cov(cnames), fit=metrics, verdict=lines,
            warnings=list(dict.fromkeys([w for d in gr for w in d.warnings] + gwarn)),
            model_params=_model_params(v, gr[0].geometry, run.options.g),
            regression=metrics.initial,
            plot_data={"t": (win.start[:, None] + np.arange(win.L)[None, :]) * gr[0].dt,
                       "measured": y, "simulated": y + res},
        ))
    return out


def _noise_response(noise_r, r_all, gi, W, win) -> float:
    """RMS wheel-rate error [rad/s] that the logged effort's own noise causes through the fitted
    model: the noisy-effort simulation minus the clean one."""
    if noise_r is None:
        return 0.0
    d = (noise_r[gi, :W] - r_all[gi, :W]).reshape(W, -1, 4) / win.weight[:, :, None]
    return float(np.sqrt(np.mean(d**2)))


def _identifiability(cv, Jq, qnames, spec, refs) -> np.ndarray:
    """Relative standard deviation of each quantity for the identifiability verdict.

    Judged on the data's information at the solution, at no less than the (floored) sensor
    noise (a noise-free log's tiny residuals do not make a rounding-level sensitivity count),
    with every direction known to worse than ``_lm.LOCK_REL_STD`` (the directions the fit holds
    at their start) treated as unknown (its variance the weak prior's): a quantity is
    identified only if it does not lean on such a direction.
    """
    S = np.nan_to_num(np.asarray(cv.information) * cv.s2)  # whitened information, data only
    info = S / max(cv.s2, 1.0)
    ev, V = np.linalg.eigh(0.5 * (info + info.T))
    weak = ev < 1.0 / _lm.LOCK_REL_STD**2
    proj = Jq @ V  # (Q, P): components of each quantity's gradient on the eigen-directions
    var = (np.sum(proj[:, ~weak] ** 2 / ev[~weak], axis=1)
           + np.sum(proj[:, weak] ** 2, axis=1) * _lm.PRIOR_LOG_STD**2)
    rel = np.sqrt(var)
    for i, n in enumerate(qnames):
        if not positive(n) and n in spec.names:  # signed: relative to the parameter's scale
            rel[i] = rel[i] / abs(float(refs[spec.names.index(n)]))
    return rel


def _truth(group: list[LogData], g: float) -> dict[str, float]:
    truths = [d.truth for d in group]
    if not truths or any(t is None for t in truths) or any(t != truths[0] for t in truths[1:]):
        return {}
    t0 = truths[0]
    out = {}
    for k in (*PHYSICAL, "kt", "delay"):
        try:
            out[k] = float(t0[k])
        except (KeyError, TypeError, ValueError):
            pass
    if all(k in out for k in ("A", "B", "C")):
        out["2A+C"] = 2 * out["A"] + out["C"]
        out["4B+C"] = 4 * out["B"] + out["C"]
    for t in FRICTION:
        if t.key in t0:
            out[t.key] = float(t0[t.key])
        elif "A" in out and t.field in out:
            gm = group[0].geometry
            gt = t0.get("g", g)
            gt = float(gt) if not isinstance(gt, str) else g
            out[t.key] = t.torque(out[t.field], float(normal_force(out["A"], gm["R"], gm["r"], gt)))
    return out

