"""``CalibrationResult``: estimates with intervals and verdicts, validation, table, JSON, figure.

JSON layout (that of ``identify``'s, ``kind: "calibration"``; read back by
``mecanum_jax.internal.read_result_file``, so ``--geometry calib.json`` works everywhere)::

    {"kind": "calibration",
     "geometry": {"R": k - r_nom, "r": r_nom, "sx": s - sy_nom, "sy": sy_nom},   # R+r = k, sx+sy = s
                                              # (k, s: their nominal values where not identified)
     "geometry_identified": {"R": bool, "r": bool, "sx": bool, "sy": bool},
     "units": {name: unit},
     "params": {name: {"value", "std", "ci95", "identified", "nominal"[, "truth"]}},
     "covariance": {"names", "matrix"},       # identified parameters, physical units
     "calibration": {"logs", "verdict", "notes", "encoder", "metrics"},
     "validation": [{"log", "nominal": {...}, "calibrated": {...}}],
     "warnings": [...]}
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

from mecanum_jax.internal import write_text

from .._result import Estimate, jsonable
from .._uncertainty import t_quantile
from ._data import prepare
from ._model import SCALE, UNITS
from ._validate import dead_reckoning, summarize

LABEL = {"k": "k = R + r", "k1": "k1 (FL)", "k2": "k2 (FR)", "k3": "k3 (RL)", "k4": "k4 (RR)",
          "s": "s = sx + sy", "lateral": "lateral scale", "heading_offset":
         "heading offset", "lever_x": "lever arm x", "lever_y": "lever arm y", "time_offset":
         "time offset", "velocity_scale": "velocity scale", "velocity_lag": "velocity lag",
         "wheel_e2": "radius mode e2", "wheel_e3": "radius mode e3", "wheel_e4": "radius mode e4"}
HELD = 0.05  # moved less than 5% of its starting uncertainty (scaled): held where it started
SHOW = {"heading_offset": (math.degrees(1.0), "deg"), "lever_x": (1e3, "mm"),
        "lever_y": (1e3, "mm"), "time_offset": (1e3, "ms"), "velocity_lag": (1e3, "ms")}


@dataclasses.dataclass
class CalibrationResult:
    """A kinematic calibration (``identification.calibrate``).

    Attributes:
        params: name -> [`Estimate`][identification.Estimate] (physical units, ``UNITS``).
        nominal: name -> the nominal value each parameter started from.
        geometry: R, r, sx, sy [m] with R + r = k and sx + sy = s (for ``--geometry``); where
            k or s is not identified, its nominal value (the fitted one is in ``params``).
        geometry_identified: R, r, sx, sy -> whether the calibration identified the value
            behind it (k for R and r, s for sx and sy).
        covariance_names: the identified parameters, in the order of ``covariance``.
        covariance: their covariance (physical units).
        verdict: one-line verdicts (what is identified, what is not and why).
        notes: what was dropped or repaired while reading the data, and the encoder's
            combinations.
        warnings: wheels that look swapped or reversed, a misfit.
        metrics: fit statistics (noise levels, windows, blocks, iterations).
        validation: per validation log, the nominal and calibrated dead-reckoning errors.
        logs: the logs fitted.
        plot_data: what [`plot`][identification.CalibrationResult.plot] draws (residuals, validation runs).
    """

    params: dict[str, Estimate]
    nominal: dict[str, float]
    geometry: dict[str, float]
    covariance_names: list[str]
    covariance: np.ndarray
    verdict: list[str]
    notes: list[str]
    warnings: list[str]
    metrics: dict[str, Any]
    logs: list[str]
    validation: list[dict] = dataclasses.field(default_factory=list)
    geometry_identified: dict[str, bool] = dataclasses.field(default_factory=dict)
    plot_data: dict = dataclasses.field(default_factory=dict, repr=False)
    _fit: dict = dataclasses.field(default_factory=dict, repr=False)

    # -- validation --------------------------------------------------------------------------
    def validate(self, logs, *, horizon: float = 10.0, every: float = 1.0) -> list[dict]:
        """Dead-reckon ``logs`` with the nominal and the calibrated parameters
        (``_validate``); the results are kept in `validation` and returned."""
        logs = list(logs) if isinstance(logs, list | tuple) else [logs]
        f = self._fit
        out = []
        for lg in logs:
            pr = prepare(lg, f["nominal"], f["max_gap"])
            off = float(self.params["time_offset"].value)
            z_nom = np.zeros_like(f["z"])
            z_nom[f["names"].index("time_offset")] = f["z"][f["names"].index("time_offset")]
            runs = {n: dead_reckoning(pr, z, f["nominal"], horizon, every, off)
                    for n, z in (("nominal", z_nom), ("calibrated", f["z"]))}
            out.append({"log": pr.name, "horizon_s": horizon, "every_s": every,
                        **{n: summarize(d) for n, d in runs.items()}})
            self.plot_data.setdefault("validation", []).append((pr, runs))
        self.validation = out
        return out

    # -- presentation ------------------------------------------------------------------------
    def summary(self) -> str:
        """The table, the verdict, notes and the validation (what the CLI prints)."""
        m = self.metrics
        has_truth = any(e.truth is not None for e in self.params.values())
        lines = [f"calibration of {len(self.logs)} log(s): {', '.join(self.logs)}; "
                 f"{m['windows']} windows of {m['window_s']:g} s, {m['blocks']} jackknife blocks",
                 f"{'':22s}{'value':>12s}{'std':>11s}{'95% interval':>26s}{'nominal':>11s}"
                 f"{'truth':>11s}  identified" if has_truth else
                 f"{'':22s}{'value':>12s}{'std':>11s}{'95% interval':>26s}{'nominal':>11s}  identified",
                 "-" * (107 if has_truth else 96)]
        for n, e in self.params.items():
            f, unit = SHOW.get(n, (1.0, UNITS.get(n, "")))
            ci = f"[{e.ci95[0] * f:10.5g}, {e.ci95[1] * f:10.5g}]" if e.ci95 else "-"
            nom = self.nominal.get(n)
            lines.append(f"{LABEL.get(n, n) + ' [' + unit + ']':22s}{e.value * f:12.6g}"
                         f"{(e.std * f if e.std is not None else float('nan')):11.3g}{ci:>26s}"
                         f"{(nom * f if nom is not None else float('nan')):11.5g}"
                         + (f"{(e.truth * f if e.truth is not None else float('nan')):11.5g}"
                            if has_truth else "")
                         + f"  {'yes' if e.identified else 'no'}")
        lines += [f"verdict: {v}" for v in self.verdict]
        lines += [f"note: {v}" for v in self.notes]
        lines += [f"warning: {v}" for v in self.warnings]
        for v in self.validation:
            lines.append(f"validation on {v['log']} ({v['horizon_s']:g} s windows every "
                         f"{v['every_s']:g} s, {v['calibrated']['windows']} windows; path "
                         f"{v['calibrated']['path_m']:.1f} m):")
            lines.append(f"  {'':28s}{'nominal':>12s}{'calibrated':>12s}")
            for key, label in (("mean_m", "window end error, mean [m]"), ("p95_m", "window end error, p95 [m]"),
                               ("mean_pct", "  mean [% of path]"), ("p95_pct", "  p95 [% of path]"),
                               ("final_m", "whole run, final error [m]"), ("final_pct", "  [% of path]")):
                lines.append(f"  {label:28s}{v['nominal'][key]:12.4g}{v['calibrated'][key]:12.4g}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def to_json(self) -> str:
        """The result as JSON (layout in the module docstring)."""
        units = {n: UNITS.get(n, "") for n in self.params}
        params = {n: {"value": e.value, "std": e.std, "ci95": e.ci95, "identified": e.identified,
                      "nominal": self.nominal.get(n), **({"truth": e.truth} if e.truth is not None else {})}
                  for n, e in self.params.items()}
        d = {"kind": "calibration", "geometry": self.geometry,
             "geometry_identified": self.geometry_identified, "units": units, "params": params,
             "covariance": {"names": self.covariance_names, "matrix": self.covariance},
             "calibration": {"logs": self.logs, "verdict": self.verdict, "notes": self.notes,
                             "metrics": self.metrics},
             "validation": self.validation, "warnings": self.warnings}
        return json.dumps(jsonable(d), indent=2)

    def write_json(self, path) -> None:
        """Write [`to_json`][identification.CalibrationResult.to_json] atomically."""
        write_text(path, self.to_json() + "\n")

    def plot(self, path) -> None:
        """Ground truth path, dead reckoning with nominal and calibrated parameters, residuals."""
        from ._plot import plot

        plot(self, path)


def _physical(name, zi, nominal):
    sc = SCALE[name]
    if name in ("k", "s"):
        return nominal[("k", "s").index(name)] * math.exp(sc * zi)
    if name == "lateral":
        return math.exp(sc * zi)
    return sc * zi


def build_result(*, logs, preps, names, z, cov, cov_naive, std_free, locked, n_blocks, s2, sigma,
                 nominal, velocity, excitation, reasons, wheel_flags, iterations, window,
                 n_windows, encoder, identified_std, log_params, max_gap=0.1,
                 wheel_std=None, bounded=None, fit_notes=(), z_start=None) -> CalibrationResult:
    """Assemble the result from the fit's numbers (``_fit.calibrate``)."""
    truth = getattr(logs[0], "truth", None) or {}
    q = t_quantile(0.975, max(n_blocks - 1, 1))
    params, verdict_yes, verdict_no = {}, [], []
    nominal_vals = {"k": nominal[0], "s": nominal[1], "lateral": 1.0, "heading_offset": 0.0,
                    "lever_x": 0.0, "lever_y": 0.0, "time_offset": 0.0}
    std_z = np.sqrt(np.maximum(np.diag(cov), 0))
    bounded = bounded or {}
    z_start = np.zeros(len(names)) if z_start is None else np.asarray(z_start)
    for i, n in enumerate(names):
        v = _physical(n, float(z[i]), nominal)
        # identified: narrowed five-fold, not held, not at a bound, and the motion can see it
        ident = bool(std_z[i] < identified_std and not locked[i] and n not in bounded
                     and n not in reasons)
        sc = SCALE[n]
        if n in log_params:
            std = abs(v) * sc * std_z[i]
            ci = [v * math.exp(-q * sc * std_z[i]), v * math.exp(q * sc * std_z[i])]
        else:
            std = sc * std_z[i]
            ci = [v - q * std, v + q * std]
        tv = truth.get(n) if isinstance(truth.get(n), int | float) else None
        f, unit = SHOW.get(n, (1, UNITS[n]))
        if ident:
            params[n] = Estimate(v, float(std), ci, True, tv)
            rel = f"+-{100 * std / abs(v):.2g}%" if n in log_params else f"+-{std * f:.2g} {unit}"
            verdict_yes.append(f"{n} ({rel})")
        else:
            params[n] = Estimate(v, None, None, False, tv)
            if n in bounded:
                why = bounded[n]
            elif reasons.get(n):
                why = reasons[n]
            elif locked[i]:
                why = ("the log determines it only together with other parameters (a combination "
                       f"of them it leaves wider than +-{identified_std:g} of their starting "
                       "uncertainty)")
            else:  # the jackknife's std, the one that decided (at least the threshold)
                why = (f"the log determines it only to +-{sc * std_z[i] * f:.2g} {unit} (std; "
                       f"identified needs +-{sc * identified_std * f:.2g} {unit})")
            if locked[i]:
                start = "nominal" if abs(z_start[i]) < 1e-12 else "starting (coarse)"
                fitted = f"{v * f:.4g}" + (f" {unit}" if unit not in ("", "1") else "")
                why += (f"; held at its {start} value to within {HELD:.0%} of its starting "
                        f"uncertainty (fitted {fitted})" if abs(z[i] - z_start[i]) < HELD
                        else f"; fitted {fitted}, moved off its {start} value with the "
                             "parameters it is tied to")
            verdict_no.append(f"{n}: {why}")
    ver = ["identified: " + (", ".join(verdict_yes) or "nothing")]
    ver += [f"not identified: {v}" for v in verdict_no]
    E = np.array([[-1.0, 1.0, 1.0, -1.0], [-1.0, 1.0, -1.0, 1.0], [1.0, 1.0, -1.0, -1.0]])
    if "wheel_e2" in names:  # per-wheel radii k_i = k exp(SCALE/2 (q . E)_i): delta method
        i0 = names.index("wheel_e2")
        ids = [names.index("k"), i0, i0 + 1, i0 + 2]
        ok = all(params[names[i]].identified for i in ids)
        for w in range(4):
            g = np.array([SCALE["k"], *(0.5 * SCALE["wheel_e2"] * E[:, w])])
            lv = math.log(params["k"].value) + 0.5 * SCALE["wheel_e2"] * float(E[:, w] @ z[i0:i0 + 3])
            sd = float(np.sqrt(g @ cov[np.ix_(ids, ids)] @ g))
            v = math.exp(lv)
            tw = (truth["k"] * float(np.asarray(truth["wheel"])[w])
                  if "wheel" in truth and "k" in truth else None)
            params[f"k{w + 1}"] = Estimate(v, v * sd if ok else None,
                                           [v * math.exp(-q * sd), v * math.exp(q * sd)] if ok else None,
                                           ok, tw)
    elif wheel_std is not None:
        rel = 0.5 * SCALE["wheel_e2"] * float(np.max(np.abs(E).T @ wheel_std))  # a bound per wheel
        ok = bool(np.all(wheel_std < identified_std))
        ver.append(f"per-wheel radii: {'supported' if ok else 'not supported'} (the log would give "
                   f"each wheel's radius relative to k to about +-{100 * rel:.2g}%)"
                   + (": fit them with per_wheel=True (--per-wheel)" if ok else "; one common k"))
    notes = [n for pr in preps for n in pr.notes] + list(fit_notes)
    vel_names = []
    if velocity is not None:
        qv = t_quantile(0.975, max(velocity["dof"], 1))
        for n in ("velocity_scale", "velocity_lag"):
            v, sd = velocity[n]
            ok = bool(np.isfinite(sd) and sd < (0.02 * abs(v) if n == "velocity_scale" else 0.01))
            params[n] = Estimate(v, sd if ok else None, [v - qv * sd, v + qv * sd] if ok else None, ok,
                                 truth.get(n) if n == "velocity_lag" else None)
            vel_names.append(n)
        pw = ", ".join(f"{x:.4f}" for x in velocity["per_wheel"])
        notes.append(f"velocity field / positions' rate per wheel: {pw}")
    N_nom, T_nom = encoder
    if N_nom:
        kpt = params["k"].value * 2 * math.pi / (N_nom * (T_nom or 1.0))
        notes.append(f"encoder: the position ticks determine k/(N T) (here {kpt:.5g} m of rolling per "
                     f"count with N={N_nom:g}, T={T_nom or 1:g} as read; k above is for those)")
        if velocity is not None:
            a, sd = velocity["velocity_scale"]
            notes.append(f"encoder: a motor-speed velocity field determines k/T, the two together "
                         f"N = {N_nom / a:.4g} +- {N_nom * sd / a**2:.2g} counts per motor turn "
                         f"(nominal {N_nom:g})")
    warnings = list(wheel_flags) + [f"{n} not identified: {why}" for n, why in bounded.items()]
    if "k" in params and params["k"].identified and abs(params["k"].value / nominal[0] - 1) > 0.3:
        warnings.append("k is more than 30% from nominal: check the position unit (counts per "
                        "revolution, gear ratio, encoder side)")
    # covariance of the identified parameters, physical units
    ids = [i for i, n in enumerate(names) if params[n].identified]
    J = np.array([params[names[i]].value * SCALE[names[i]] if names[i] in log_params else SCALE[names[i]]
                  for i in ids])
    covp = cov[np.ix_(ids, ids)] * np.outer(J, J) if ids else np.zeros((0, 0))
    r_nom = nominal[0] / 2
    sy_nom = nominal[1] / 2
    g0 = getattr(logs[0], "geometry", None) or {}
    if all(n in g0 for n in ("r", "sy")):
        r_nom, sy_nom = float(g0["r"]), float(g0["sy"])
    k_used = params["k"].value if params["k"].identified else nominal[0]
    s_used = params["s"].value if params["s"].identified else nominal[1]
    geometry = {"R": k_used - r_nom, "r": r_nom, "sx": s_used - sy_nom, "sy": sy_nom}
    geometry_identified = {"R": params["k"].identified, "r": params["k"].identified,
                           "sx": params["s"].identified, "sy": params["s"].identified}
    for n, (sym, nom_v) in (("k", ("R + r", nominal[0])), ("s", ("sx + sy", nominal[1]))):
        if not params[n].identified:
            ver.append(f"geometry: {n} not identified: the geometry written keeps the nominal "
                       f"{sym} = {nom_v:.5g} m (the fitted {params[n].value:.5g} m is not "
                       "determined)")
    metrics = {"windows": n_windows, "window_s": window, "blocks": n_blocks, "iterations": iterations,
               "sigma_position_m": float(sigma[0]), "sigma_heading_rad": float(sigma[1]),
               "residual_variance": s2, "turn_deg": math.degrees(excitation["turn"]),
               "path_m": excitation["path"], "vx_rms": excitation["vx_rms"], "vy_rms": excitation["vy_rms"],
               "inflation": (np.diag(cov) / np.maximum(np.diag(cov_naive), 1e-300)).tolist()}
    nominal_vals.update(wheel_e2=0.0, wheel_e3=0.0, wheel_e4=0.0, k1=nominal[0], k2=nominal[0],
                        k3=nominal[0], k4=nominal[0])
    nominal_out = {n: nominal_vals[n] for n in params if n in nominal_vals}
    if velocity is not None:
        nominal_out.update(velocity_scale=1.0, velocity_lag=0.0)
    return CalibrationResult(params, nominal_out, geometry, [names[i] for i in ids], covp, ver, notes,
                             warnings, metrics, [pr.name for pr in preps],
                             geometry_identified=geometry_identified,
                             _fit={"z": z, "names": list(names), "nominal": nominal, "max_gap": max_gap,
                                   "preps": preps})
