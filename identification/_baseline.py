"""The baseline a validation sets beside the identified parameters: the nominal robot, or given values.

The nominal robot is the fit's prior centre (``_context.FitContext.nominal``); a dict of values
or a :class:`mecanum_jax.ModelParams` overrides the values it names.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError

from ._context import FitContext
from ._params import normal_force


def baseline_values(ctx: FitContext, baseline: Any) -> tuple[dict[str, float], str]:
    """The baseline's value of every parameter the fit has, and its label.

    ``None``: the nominal robot. A dict (``A, B, C`` [kg m^2], ``f`` [m] or ``Nf`` [N m],
    ``kt``, nuisance names) or a :class:`mecanum_jax.ModelParams` overrides the nominal values
    it names; parameters it lacks keep the nominal ones (nuisance parameters 0).
    """
    nominal = dict(ctx.nominal)
    label = "nominal"
    given: dict[str, float] = {}
    if baseline is not None:
        label = "baseline"
        if isinstance(baseline, mj.ModelParams):
            given = {k: float(np.mean(np.asarray(getattr(baseline, k)))) for k in ("A", "B", "C")}
            given["Nf"] = float(np.mean(np.asarray(mj.normal_force(baseline) * baseline.f)))
        elif isinstance(baseline, dict):
            given = {}
            for k, v in baseline.items():
                try:
                    given[str(k)] = float(v)
                except (TypeError, ValueError):
                    raise OptionError("baseline", k, f"must be a number, got {v!r}") from None
        else:
            raise OptionError("baseline", type(baseline).__name__,
                              "must be None, a dict of parameter values or a ModelParams")
        bad = [k for k in ("A", "B", "C", "f", "Nf", "kt") if k in given
               and not (given[k] > 0 and math.isfinite(given[k]))]
        if bad:
            raise OptionError("baseline", bad[0], f"must be a finite number > 0, got {given[bad[0]]!r}")
        if "Nf" not in given and "f" in given:
            geo = ctx.geometry
            A = given.get("A", nominal["A"])
            given["Nf"] = given["f"] * float(normal_force(A, geo["R"], geo["r"], ctx.g))
        fw = [given[f"f{i}"] for i in range(1, 5) if f"f{i}" in given]
        if len(fw) == 4:  # per-wheel friction arms: per-wheel N f_i, and their mean as N f
            geo = ctx.geometry
            N = float(normal_force(given.get("A", nominal["A"]), geo["R"], geo["r"], ctx.g))
            for i in range(1, 5):
                given.setdefault(f"Nf{i}", given[f"f{i}"] * N)
            given.setdefault("Nf", float(np.mean(fw)) * N)
    out = {}
    for k in ctx.values:
        if k in given:
            out[k] = given[k]
        elif k.startswith("Nf") and k != "Nf" and "Nf" in given:
            out[k] = given["Nf"]
        elif k in ("A", "B", "C", "Nf", "kt") or (k.startswith("Nf") and k in nominal):
            out[k] = float(nominal.get(k, nominal.get("Nf", 0.0)))
        else:  # effort bias, viscous friction, delay: none in the nominal robot
            out[k] = float(nominal.get(k, 0.0)) if k in nominal else 0.0
    return out, label


