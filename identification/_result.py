"""``FitResult``: estimates with intervals, the identifiability verdict, fit metrics, JSON, table.

JSON layout (issue 4; values and intervals in physical units)::

    {"model", "geometry", "units",
     "params": {"A": {"value", "std", "ci95", "identified"}, "B", "C", "f", [nuisance: "kt",
                "bias1".., "b".., per-wheel "f1".."f4"]},
     "combinations": {"2A+C", "4B+C", "Nf"},
     "covariance": {"names", "matrix"},   # identified fitted quantities only
     "fit": {metrics, verdict, truth, ...},
     "warnings": [...]}

Parameters not identified by the log carry ``"identified": false`` with ``std`` and ``ci95``
null: their value is the starting guess (or the prior's proportion), not an estimate.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import _lm
from ._model import model_of, values_of
from ._uncertainty import Z95, covariance, interval, t_quantile
from ._verdict import (
    IDENTIFIED_REL_STD,
    excitation_notes,
    misfit,
    principal_directions,
)

UNITS = {"A": "kg m^2", "B": "kg m^2", "C": "kg m^2", "f": "m", "2A+C": "kg m^2",
         "4B+C": "kg m^2", "Nf": "N m", "kt": "N m per effort unit", "bias": "N m",
         "b": "N m s/rad", "delay": "s", "geometry": "m"}


@dataclasses.dataclass
class Estimate:
    """One estimated quantity.

    Attributes:
        value: estimate (physical units). std: standard deviation, None if not identified.
        ci95: 95% interval [lo, hi], None if not identified. identified: bool.
        truth: true value when the log says (simulated logs). fixed: held at a given value.
        rel_std: std / |value| in the fit's coordinates (inf where undetermined).
    """

    value: float
    std: float | None
    ci95: list[float] | None
    identified: bool
    truth: float | None = None
    fixed: bool = False
    rel_std: float = math.inf

    def to_dict(self) -> dict[str, Any]:
        d = {"value": self.value, "std": self.std, "ci95": self.ci95, "identified": self.identified}
        if self.fixed:
            d["fixed"] = True
        return d

    def covers_truth(self) -> bool | None:
        if self.truth is None or self.ci95 is None:
            return None
        return bool(self.ci95[0] <= self.truth <= self.ci95[1])


@dataclasses.dataclass
class FitResult:
    """Result of :func:`identification.fit`.

    Attributes:
        model: the model fitted. model_reason: why it was chosen.
        geometry: R, r, sx, sy [m].
        params: A, B, C, f and nuisance parameters (``Estimate``).
        combinations: 2A+C, 4B+C, Nf (``Estimate``).
        covariance_names, covariance: covariance (physical units) of the identified fitted
            quantities.
        fit: metrics: rms_rate_error [rad/s], r2, noise_std [rad/s], residual_vs_noise,
            misfit, iterations, converged, time_s, windows, substeps, sharpness, ...
        verdict: human-readable identifiability and misfit statements.
        warnings: messages gathered on the way.
        model_params: the estimate as ``mecanum_jax.ModelParams`` (effort scale and bias
            excluded), ready for ``simulate``.
        regression: the closed-form initial estimate (names -> value), if computed.
        plot_data: times, measured and simulated wheel rates of every window (for ``plot``).
    """

    model: str
    model_reason: str
    geometry: dict[str, float]
    params: dict[str, Estimate]
    combinations: dict[str, Estimate]
    covariance_names: list[str]
    covariance: np.ndarray
    fit: dict[str, Any]
    verdict: list[str]
    warnings: list[str]
    model_params: Any
    regression: dict[str, float] | None
    plot_data: dict[str, np.ndarray]

    @property
    def misfit(self) -> bool:
        return bool(self.fit["misfit"])

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout of the module docstring, as Python objects."""
        return {
            "model": self.model,
            "geometry": self.geometry,
            "units": UNITS,
            "params": {k: v.to_dict() for k, v in self.params.items()},
            "combinations": {k: v.to_dict() for k, v in self.combinations.items()},
            "covariance": {"names": self.covariance_names,
                           "matrix": np.asarray(self.covariance).tolist()},
            "fit": _jsonable(self.fit),
            "warnings": list(self.warnings),
        }

    def to_json(self, indent: int = 2) -> str:
        """JSON text (``json.dumps`` of :meth:`to_dict`); no NaN or infinity in it."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def summary(self) -> str:
        """A table of the estimates, the verdict and the fit metrics."""
        has_truth = any(e.truth is not None for e in {**self.params, **self.combinations}.values())
        head = f"{'':6s} {'value':>12s} {'std':>10s} {'95% interval':>27s}"
        head += f" {'truth':>12s}" if has_truth else ""
        head += "  identified"
        lines = [f"model: {self.model} ({self.model_reason})", head, "-" * len(head)]

        def row(name, e: Estimate):
            std = f"{e.std:10.3e}" if e.std is not None else f"{'-':>10s}"
            ci = (f"[{e.ci95[0]:11.4e}, {e.ci95[1]:11.4e}]" if e.ci95 is not None else f"{'-':>27s}")
            s = f"{name:6s} {e.value:12.5e} {std} {ci:>27s}"
            if has_truth:
                s += f" {e.truth:12.5e}" if e.truth is not None else f" {'':12s}"
            s += "  " + ("fixed" if e.fixed else "yes" if e.identified else "NO")
            return s

        for k, e in self.params.items():
            lines.append(row(k, e))
        lines.append("-" * len(head))
        for k, e in self.combinations.items():
            lines.append(row(k, e))
        f = self.fit
        lines.append("")
        lines += [f"verdict: {v}" for v in self.verdict]
        lines.append(
            f"fit: RMS wheel-rate error {f['rms_rate_error']:.4g} rad/s, R^2 {f['r2']:.6f}, "
            f"residual/noise {f['residual_vs_noise']:.3g} (rate noise {f['noise_std']:.3g} rad/s, "
            f"effort noise through the model {f['effort_noise_response']:.3g} rad/s), "
            f"lag-1 autocorrelation {f['residual_autocorrelation']:.2f}")
        lines.append(
            f"     {f['iterations']} iterations ({f['method']}), {f['time_s']:.2f} s, "
            f"{f['windows']} windows of {f['window_s']:g} s, {f['substeps']} RK4 substeps/sample, "
            f"sharpness {f['sharpness']:g}, effort hold {f['hold']}, "
            f"intervals {f['covariance_method']}")
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def plot(self, path) -> None:
        """Figure of measured vs simulated wheel rates and the residuals."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        d = self.plot_data
        fig, axes = plt.subplots(4, 2, figsize=(12, 9), sharex=True)
        for i in range(4):
            for w in range(d["t"].shape[0]):
                t = d["t"][w]
                axes[i, 0].plot(t, d["measured"][w, :, i], ".", color="0.6", ms=1.5,
                                label="measured" if w == 0 else None)
                axes[i, 0].plot(t, d["simulated"][w, :, i], "-", color="C0", lw=1,
                                label="simulated" if w == 0 else None)
                axes[i, 1].plot(t, d["measured"][w, :, i] - d["simulated"][w, :, i], color="C3", lw=0.7)
            axes[i, 0].set_ylabel(f"dphi{i + 1} [rad/s]")
            axes[i, 1].set_ylabel("residual [rad/s]")
        axes[0, 0].legend(loc="upper right")
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        fig.suptitle(f"{self.model} model fit: RMS error {self.fit['rms_rate_error']:.3g} rad/s, "
                     f"R^2 {self.fit['r2']:.5f}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


def _derived(z, refs, fixed, geo, spec, names_out):
    """Physical quantities (log of the positive ones) as a function of z."""
    v = values_of(z, refs, fixed, spec)
    p, kt, bias = model_of(v, geo)
    k = geo[0] + geo[1]
    N = 2.0 * v["A"] * geo[4] / k**2
    f = jnp.atleast_1d(p.f)
    q = {"A": p.A, "B": p.B, "C": p.C, "f": jnp.mean(f), "2A+C": 2 * p.A + p.C,
         "4B+C": 4 * p.B + p.C, "Nf": jnp.mean(f) * N}
    if f.shape[0] == 4:
        for i in range(4):
            q[f"f{i + 1}"] = f[i]
    for n in v:
        if n.startswith("bias") or n.startswith("b") or n in ("kt", "delay"):
            q[n] = v[n]
    return jnp.stack([jnp.log(q[n]) if _is_log(n) else q[n] for n in names_out])


@functools.partial(jax.jit, static_argnames=("spec", "names_out"))
def _derived_and_jacobian(z, refs, fixed, geo, spec, names_out):
    f = lambda zz: _derived(zz, refs, fixed, geo, spec, names_out)  # noqa: E731
    return f(z), jax.jacfwd(f)(z)


def _model_params(v: dict, geo: dict, g: float):
    """The estimate as ModelParams (NumPy leaves), effort scale and bias left out."""
    import mecanum_jax as mj

    k = geo["R"] + geo["r"]
    N = 2.0 * v["A"] * g / k**2
    f = v["Nf"] / N if "Nf" in v else np.array([v[f"Nf{i}"] for i in range(1, 5)]) / N
    b = v.get("b", np.array([v[f"b{i}"] for i in range(1, 5)]) if "b1" in v else None)
    return mj.ModelParams(A=v["A"], B=v["B"], C=v["C"], f=f, R=geo["R"], r=geo["r"],
                          sx=geo["sx"], sy=geo["sy"], g=g, b=b)


def _is_log(name: str) -> bool:
    return not (name.startswith("bias") or name in ("b", "delay")
                or (name[:1] == "b" and name[1:].isdigit()))


def build_results(**kwargs) -> list[FitResult]:
    """Estimates, intervals, verdict and metrics of every group (see :class:`FitResult`)."""
    with np.errstate(all="ignore"):  # degenerate fits (a misfit model) give inf stds: fine
        return _build_results(**kwargs)


def _build_results(*, solver, groups, setup, windows, model, reason, sharp, n_sub, hold, warnings,
                  history, g, elapsed, method, excitation) -> list[FitResult]:
    pr = solver._problem(sharp)
    r_all, J_all = solver._lin(solver.z, solver.X0, pr)
    r_all, J_all = np.asarray(r_all), np.asarray(J_all)
    if not np.all(np.isfinite(J_all)):
        warnings = warnings + ["the Jacobian is not finite at the solution (parameters at extreme "
                               "values): its non-finite entries count as no information"]
        J_all = np.nan_to_num(J_all, nan=0.0, posinf=0.0, neginf=0.0)
    r_all = np.nan_to_num(r_all, nan=0.0, posinf=0.0, neginf=0.0)
    spec = solver.spec
    P = len(spec.names)
    out = []
    for gi, (gr, st, win) in enumerate(zip(groups, setup, windows, strict=True)):
        W = win.y.shape[0]
        r, J = r_all[gi, :W], J_all[gi, :W]
        pad = np.zeros(W)
        n_obs = r.size
        cv = covariance(r, J, pad, P, n_obs)
        refs = pr.refs[gi]
        fixed = pr.fixed[gi]
        geo = pr.geo[gi]
        z = solver.z[gi]
        base = ["A", "B", "C", "f"]
        per_wheel = "Nf1" in spec.names or "Nf1" in spec.fixed
        extra = [f"f{i}" for i in range(1, 5)] if per_wheel else []
        extra += [n for n in spec.names if n.startswith("bias") or n.startswith("b") or n in ("kt", "delay")]
        extra += [n for n in ("kt",) if n in spec.fixed and n not in extra and
                  any(d.effort_kind == "current" for d in gr)]
        combos = ["2A+C", "4B+C", "Nf"]
        qnames = base + extra + combos
        qv, Jq = _derived_and_jacobian(z, refs, fixed, geo, spec=spec, names_out=tuple(qnames))
        qv, Jq = np.asarray(qv), np.asarray(Jq)
        Jq = np.nan_to_num(Jq)
        covq = Jq @ np.nan_to_num(cv.cov, nan=np.inf) @ Jq.T if np.all(np.isfinite(cv.cov)) else (
            np.full((len(qnames), len(qnames)), np.inf))
        sd = np.sqrt(np.maximum(np.diag(covq), 0.0))
        truth = _truth(gr)
        fixed_q = _fixed_quantities(spec, st)
        rel_ids = _identifiability(cv, Jq, qnames, spec, refs)
        q95 = t_quantile(0.975, cv.t_dof)
        est = {}
        for i, n in enumerate(qnames):
            lg = _is_log(n)
            val = float(np.exp(qv[i])) if lg else float(qv[i])
            rel = float(sd[i]) if lg else float(sd[i] / max(abs(val), 1e-300))
            if n in fixed_q:
                est[n] = Estimate(val, 0.0, [val, val], True, truth.get(n), fixed=True, rel_std=0.0)
                continue
            ident = bool(rel_ids[i] < IDENTIFIED_REL_STD and rel < IDENTIFIED_REL_STD)
            if lg:
                std = val * float(sd[i])
            else:
                std = float(sd[i])
            if ident:
                est[n] = Estimate(val, std, interval(val, float(sd[i]) if lg else None, std, lg, q95), True,
                                  truth.get(n), rel_std=rel)
            else:
                est[n] = Estimate(val, None, None, False, truth.get(n), rel_std=rel)
        params = {n: est[n] for n in base + extra}
        comb = {n: est[n] for n in combos}
        # covariance (physical units) of the identified fitted quantities
        def phys_cov(names, qnames=qnames, est=est, covq=covq):
            idx = [qnames.index(n) for n in names]
            sc = np.array([est[n].value if _is_log(n) else 1.0 for n in names])
            return covq[np.ix_(idx, idx)] * np.outer(sc, sc)

        # the JSON's covariance holds model parameters only (what `montecarlo --from-fit`
        # samples); the nuisance parameters' joint covariance goes to fit["covariance_all"]
        cnames = [n for n in base if est[n].identified and not est[n].fixed]
        cov_phys = phys_cov(cnames)
        allnames = [n for n in base + extra + ["Nf"] if est[n].identified and not est[n].fixed]
        # metrics
        y = win.y
        wgt = win.weight
        res = r.reshape(W, -1, 4) / wgt[:, :, None]
        sim = y + res
        rms = float(np.sqrt(np.mean(res**2)))
        sst = float(np.sum((y - y.reshape(-1, 4).mean(0)) ** 2))
        r2 = 1.0 - float(np.sum(res**2)) / sst
        noise = float(np.sqrt(np.mean([d.sigma_raw**2 for d in gr])))
        ratio = rms / noise if noise > 0 else math.inf
        proc = _effort_noise_response(solver, pr, gi, W, gr, win)
        expected = math.sqrt(noise**2 + proc**2)
        ratio_exp = rms / expected if expected > 0 else math.inf
        rms_rate = float(np.sqrt(np.mean(y**2)))
        bad = misfit(ratio_exp, rms, rms_rate)
        notes = excitation_notes(excitation[gi], model)
        verdict = _verdict(est, notes, model, bad, ratio_exp, spec)
        info_dirs = _fisher_directions(cv.information, z, refs, fixed, geo, spec)
        t_win = np.stack([(win.start[w] + np.arange(win.L)) * gr[0].dt for w in range(W)])
        v = solver.values()[gi]
        p_est = _model_params(v, gr[0].geometry, g)
        fitd = {
            "rms_rate_error": rms, "r2": r2, "noise_std": noise, "residual_vs_noise": ratio,
            "effort_noise_response": proc, "residual_vs_expected": ratio_exp,
            "misfit": bad, "residual_variance_ratio": cv.s2,
            "residual_autocorrelation": cv.rho1, "covariance_method": cv.method,
            "interval_inflation": dict(zip(spec.names, cv.inflation.tolist(), strict=True)),
            "iterations": solver.iterations, "converged": solver.converged,
            "time_s": elapsed, "method": method, "windows": int(W),
            "window_s": win.L * gr[0].dt, "substeps": n_sub, "sharpness": sharp, "hold": hold,
            "logs": [d.name for d in gr], "samples": int(sum(len(d.t) for d in gr)),
            "fisher_directions": info_dirs, "verdict": verdict, "truth": truth or None,
            "initial": st["regression"].as_dict() if st["regression"] is not None else None,
            "fitted_values": v, "cost_history": [float(c) for c in history[-50:]],
            "excitation_rms": excitation[gi],
            "covariance_all": {"names": allnames, "matrix": phys_cov(allnames).tolist()},
        }
        out.append(FitResult(
            model=model, model_reason=reason, geometry=dict(gr[0].geometry), params=params,
            combinations=comb, covariance_names=cnames, covariance=cov_phys, fit=fitd,
            verdict=verdict, warnings=list(dict.fromkeys([w for d in gr for w in d.warnings] + warnings)),
            model_params=p_est,
            regression=fitd["initial"], plot_data={"t": t_win, "measured": y, "simulated": sim},
        ))
    return out


def _effort_noise_response(solver, pr, gi, W, group, win) -> float:
    """RMS wheel-rate error [rad/s] that the logged effort's own noise causes through the fitted
    model: the windows re-simulated with white noise of the estimated effort-noise level
    (``LogData.tau_sigma``) added to the effort, minus the clean simulation."""
    sig = np.array([group[i].tau_sigma for i in win.log_index], float)  # per window
    if not np.any(sig > 0):
        return 0.0
    rng = np.random.default_rng(0)
    tau = np.array(pr.tau)
    e = np.zeros_like(tau)
    e[gi, :W] = rng.normal(size=(W,) + tau.shape[2:]) * sig[:, None, None]
    r0 = np.asarray(solver._lin(solver.z, solver.X0, pr)[0][gi, :W])
    r1 = np.asarray(solver._lin(solver.z, solver.X0, pr._replace(tau=jnp.asarray(tau + e)))[0][gi, :W])
    d = (r1 - r0).reshape(W, -1, 4) / win.weight[:, :, None]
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
        if not _is_log(n) and n in spec.names:  # signed: relative to the parameter's scale
            rel[i] = rel[i] / abs(float(refs[spec.names.index(n)]))
    return rel


def _truth(group) -> dict[str, float]:
    truths = [d.truth for d in group]
    if not truths or any(t is None for t in truths):
        return {}
    t0 = truths[0]
    if any(t != t0 for t in truths[1:]):
        return {}
    out = {}
    for k in ("A", "B", "C", "f", "kt", "delay"):
        if k in t0:
            try:
                out[k] = float(t0[k])
            except (TypeError, ValueError):
                pass
    if all(k in out for k in ("A", "B", "C")):
        out["2A+C"] = 2 * out["A"] + out["C"]
        out["4B+C"] = 4 * out["B"] + out["C"]
    if "Nf" in t0:
        out["Nf"] = float(t0["Nf"])
    elif "A" in out and "f" in out:
        gm = group[0].geometry
        g = float(t0.get("g", 9.81)) if not isinstance(t0.get("g"), str) else 9.81
        out["Nf"] = out["f"] * 2.0 * out["A"] * g / (gm["R"] + gm["r"]) ** 2  # N = 2 A g / k^2
    return out


def _fixed_quantities(spec, st) -> set[str]:
    fx = set(spec.fixed)
    out = {n for n in fx if n in ("A", "B", "C", "kt")}
    if "Nf" in fx or "Nf1" in fx:
        out.add("Nf")
        if "A" in fx:
            out.add("f")
    if "A" in fx and "C" in fx:
        out.add("2A+C")
    if "B" in fx and "C" in fx:
        out.add("4B+C")
    return out


def _verdict(est, notes, model, bad, ratio, spec) -> list[str]:
    out = []
    ident = [n for n in ("A", "B", "C", "f", "2A+C", "4B+C", "Nf") if est[n].identified]
    nope = [n for n in ("A", "B", "C", "f", "2A+C", "4B+C", "Nf") if not est[n].identified]
    out.append("identified: " + (", ".join(
        f"{n} (+-{100 * Z95 * est[n].rel_std:.2g}%)" if not est[n].fixed else f"{n} (fixed)"
        for n in ident) or "nothing"))
    if nope:
        why = []
        for key in ("4B+C", "2A+C", "C"):
            if key in notes:
                why.append(notes[key])
        out.append("NOT identified: " + ", ".join(nope) + (" -- " + "; ".join(why) if why else
                   f" (relative std above {IDENTIFIED_REL_STD:g})"))
    if "kt" in est and not est["kt"].identified:
        out.append("NOT identified: kt (the torque constant scales A, B, C, Nf together: give "
                   "--mass or --fix C=...)")
    if bad:
        out.append(f"MISFIT: residuals are {ratio:.3g} x what the sensor noise explains: the {model!r} model "
                   "does not describe this log" + (
                       " (a robot on the ground follows the 'rolling' model)"
                       if model == "paper" else ""))
    else:
        out.append(f"model fits: residuals {ratio:.3g} x what the sensor noise explains")
    return out


def _fisher_directions(info, z, refs, fixed, geo, spec) -> list[dict]:
    """Principal directions of the information in the modal basis (or the free parameters)."""
    names = list(spec.names)
    core = ["A", "B", "C", "Nf"]
    idx = [names.index(n) for n in core if n in names]
    rest = [i for i in range(len(names)) if i not in idx]
    F = np.asarray(info)
    if rest:  # profile the nuisance parameters out
        Frr = F[np.ix_(rest, rest)] + 1e-12 * np.eye(len(rest))
        F = F[np.ix_(idx, idx)] - F[np.ix_(idx, rest)] @ np.linalg.solve(Frr, F[np.ix_(rest, idx)])
    else:
        F = F[np.ix_(idx, idx)]
    sub = [names[i] for i in idx]
    if sub == core:  # modal coordinates m = log(2A+C, 4B+C, C, Nf), z_i = log(theta_i / ref_i)
        th = np.exp(np.asarray(z)[idx]) * np.asarray(refs)[idx]
        A, B, C, _ = th
        # dm/dz: rows m, columns z (A, B, C, Nf)
        T = np.array([[2 * A / (2 * A + C), 0, C / (2 * A + C), 0],
                      [0, 4 * B / (4 * B + C), C / (4 * B + C), 0],
                      [0, 0, 1, 0], [0, 0, 0, 1]])
        Ti = np.linalg.inv(T)
        Fm = Ti.T @ F @ Ti
        return principal_directions(Fm, ["2A+C", "4B+C", "C", "Nf"])
    return principal_directions(F, sub)


_ = _lm  # kernels used through the solver
