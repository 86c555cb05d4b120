"""What is fitted for one group of logs: free and fixed parameters, starting values, scales.

The start comes from the closed-form regression (``_regression``) where it is trusted, else
from ``init``, else from the paper's robot (``_params.paper_prior``). Known values (``mass``,
``fix``) are resolved here, independently of the order they were given in.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

import mecanum_jax as mj
from mecanum_jax import DataError, OptionError

from ._data import LogData
from ._options import FitOptions
from ._params import FRICTION, FRICTION_FIELDS, GAINS, INERTIAS, ROLLING, THETA, normal_force, paper_prior, positive
from ._regression import RegressionResult, regression

REGRESSION_TRUST = 0.5  # use a regression value as start only when its rel. std is below this


@dataclasses.dataclass(frozen=True)
class Setup:
    """Free and fixed parameters and the start of one group of logs.

    Attributes:
        names: free parameters, in the order of the fit coordinates ``z``.
        fixed: parameters held at known values (name -> value).
        start: starting value of every parameter, free and fixed.
        geometry: R, r, sx, sy [m].
        scales: scale of each signed parameter (its ``ref``: value = ref * z).
        regression: the closed-form estimate, if computed.
        prior: centre of the weak prior (positive parameters).
    """

    names: tuple[str, ...]
    fixed: dict[str, float]
    start: dict[str, float]
    geometry: dict[str, float]
    scales: dict[str, float]
    regression: RegressionResult | None
    prior: dict[str, float]

    @property
    def fixed_names(self) -> tuple[str, ...]:
        return tuple(self.fixed)

    def ref(self, name: str) -> float:
        """``ref`` of a free parameter: its start (positive ones) or its scale (signed ones)."""
        return self.start[name] if positive(name) else self.scales[name]


def init_values(init: Any) -> dict[str, float]:
    """Starting values from ``init`` (a ModelParams or a dict of A, B, C, a friction torque
    (Nf) or field (f), kt)."""
    if init is None:
        return {}
    if isinstance(init, mj.ModelParams):
        d = {k: float(np.mean(np.asarray(getattr(init, k)))) for k in INERTIAS}
        for t in FRICTION:
            d[t.key] = float(np.mean(np.asarray(t.torque(getattr(init, t.field), mj.normal_force(init)))))
        return d
    return {k: float(v) for k, v in dict(init).items()}


def _known(group: list[LogData], mass, fix: dict[str, float] | None, g: float) -> dict[str, float]:
    """Known values from ``mass`` and ``fix``; a friction field (``f``) is turned into its
    torque (N f) once A is known, in whatever order they were given."""
    geo = group[0].geometry
    fixed: dict[str, float] = {}
    if mass is not None:
        if mass == "metadata":
            ms = [d.mass for d in group]
            if any(m is None for m in ms):
                bad = next(d.name for d in group if d.mass is None)
                raise DataError(f"{bad}: --mass metadata given but the log records no mass")
            m = float(np.mean(ms))
        else:
            m = float(mass)
        fixed["A"] = m * (geo["R"] + geo["r"]) ** 2 / 8.0  # (3.9)
    fix = dict(fix or {})
    fixed.update({k: float(v) for k, v in fix.items() if k not in FRICTION_FIELDS})
    for t in FRICTION:
        if t.field not in fix:
            continue
        if "A" not in fixed:
            raise OptionError("fix", t.field, f"needs A known (--mass or --fix A=...); fix {t.key} instead")
        if t.key in fix:
            raise OptionError("fix", t.field, f"and {t.key} both set the friction: give only one of them")
        fixed[t.key] = t.torque(float(fix[t.field]), float(normal_force(fixed["A"], geo["R"], geo["r"], g)))
    return fixed


def setup_group(group: list[LogData], model: str, smoothing: float, mass, fix, init,
                opts: FitOptions, warnings: list[str]) -> Setup:
    """Free and fixed parameters and the starting values of one group of logs."""
    geo = group[0].geometry
    g = opts.g
    fixed = _known(group, mass, fix, g)
    current = any(d.effort_kind == "current" for d in group)
    fit_kt = current if opts.effort_scale is None else bool(opts.effort_scale)
    names = list(INERTIAS)
    for t in FRICTION:
        names += list(t.wheel_keys) if opts.per_wheel_f else [t.key]
    if fit_kt:
        names.append("kt")
    if opts.bias:
        names += [f"bias{i}" for i in range(1, 5)]
        for d in group:
            for i in range(4):
                if np.all(d.dphi[:, i] > 0) or np.all(d.dphi[:, i] < 0):
                    warnings.append(f"{d.name}: wheel {i + 1} never reverses, so its effort bias "
                                    "is confounded with its friction")
    if opts.viscous == "scalar":
        names.append("b")
    elif opts.viscous == "wheel":
        names += [f"b{i}" for i in range(1, 5)]
    if opts.delay:
        names.append("delay")
    if opts.per_wheel_gain:
        names += list(GAINS)
    for t in FRICTION:
        if opts.per_wheel_f and t.key in fixed:
            v = fixed.pop(t.key)
            fixed.update({k: v for k in t.wheel_keys})
    given = init_values(init)
    if not fit_kt:
        if "kt" in given and "kt" not in fixed:
            raise OptionError("init", "kt", "is a start of the fitted torque constant, but kt is "
                              "not fitted (the effort is a torque): drop it or fit kt")
        fixed.setdefault("kt", 1.0)
    names = [n for n in names if n not in fixed]
    prior = paper_prior()
    prior.update({n: 1.0 for n in GAINS})
    prior.update(given)
    for t in FRICTION:
        if t.field in given and t.key not in given:
            prior[t.key] = t.torque(given[t.field], float(normal_force(prior["A"], geo["R"], geo["r"], g)))
        for k in t.wheel_keys:
            prior.setdefault(k, prior[t.key])
    tau_rms = float(np.sqrt(np.mean(np.concatenate([d.tau for d in group]) ** 2)))
    rate_rms = float(np.sqrt(np.mean(np.concatenate([d.dphi for d in group]) ** 2)))
    scales = {f"bias{i}": tau_rms * prior.get("kt", 1.0) for i in range(1, 5)}
    # viscous friction on the scale of the rolling friction's torque at the RMS wheel rate
    scales.update({n: prior[ROLLING.key] / max(rate_rms, 1e-9) for n in ["b"] + [f"b{i}" for i in range(1, 5)]})
    scales["delay"] = group[0].dt
    start = {n: (prior[n] if positive(n) else 0.0) for n in names}
    reg = None
    if opts.initial == "regression":
        reg = _regression_start(group, model, smoothing, names, fixed, prior, scales, start, warnings)
    return Setup(tuple(names), fixed, {**start, **fixed}, dict(geo), scales, reg, prior)


def _regression_start(group, model, smoothing, names, fixed, prior, scales, start, warnings):
    """Run the closed-form regression and take its trusted values into ``start`` (in place)."""
    absolute = any(n in fixed for n in THETA)
    reg_names = [n for n in names if not (n == "kt" and not absolute) and n != "delay" and n not in GAINS]
    reg_fixed = dict(fixed)
    if "kt" in names and not absolute:
        reg_fixed["kt"] = prior["kt"]
        warnings.append(f"the torque constant scales {', '.join(THETA[:-1])} and {THETA[-1]} together: "
                        "it cannot be identified without --mass or --fix C=...")
    pri = {n: prior[n] for n in reg_names if positive(n)}
    reg = None
    for _ in range(2):  # second pass re-centres the ridge on the first pass's positive values
        reg = regression(group, model, smoothing, tuple(reg_names), reg_fixed, pri, scales)
        val = reg.as_dict()
        pri = {n: (val[n] if val[n] > 0 and math.isfinite(val[n]) else pri[n]) for n in pri}
    for i, n in enumerate(reg.names):
        v = reg.value[i]
        if positive(n):
            if v > 0 and math.isfinite(v) and reg.rel_std[i] < REGRESSION_TRUST:
                start[n] = float(v)
            elif v > 0 and math.isfinite(v):
                start[n] = float(pri[n])
        elif math.isfinite(v):
            start[n] = float(v)
    return reg
