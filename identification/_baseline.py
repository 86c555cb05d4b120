"""The baseline a validation sets beside the identified parameters: the nominal robot, or given values.

The nominal robot is the fit's prior centre (``_context.FitContext.nominal``); a dict of values
or a [`mecanum_jax.ModelParams`][mecanum_jax.ModelParams] overrides the values it names.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError

from ._context import FitContext
from ._params import FRICTION, FRICTION_KEYS, INERTIAS, ROLLING, friction_of, normal_force


def baseline_values(ctx: FitContext, baseline: Any) -> tuple[dict[str, float], str]:
    """The baseline's value of every parameter the fit has, and its label.

    ``None``: the nominal robot. A dict (``A, B, C`` [kg m^2], a friction field ``f`` [m] or
    its torque ``Nf`` [N m], ``kt``, nuisance names) or a [`mecanum_jax.ModelParams`][mecanum_jax.ModelParams] overrides
    the nominal values it names; parameters it lacks keep the nominal ones (nuisance parameters 0).
    """
    nominal = dict(ctx.nominal)
    label = "nominal"
    given: dict[str, float] = {}
    if baseline is not None:
        label = "baseline"
        if isinstance(baseline, mj.ModelParams):
            given = {k: float(np.mean(np.asarray(getattr(baseline, k)))) for k in INERTIAS}
            for t in FRICTION:
                torque = t.torque(getattr(baseline, t.field), mj.normal_force(baseline))
                given[t.key] = float(np.mean(np.asarray(torque)))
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
        bad = [k for k in (*INERTIAS, *(k for t in FRICTION for k in (t.field, t.key)), "kt") if k in given
               and not (given[k] > 0 and math.isfinite(given[k]))]
        if bad:
            raise OptionError("baseline", bad[0], f"must be a finite number > 0, got {given[bad[0]]!r}")
        geo = ctx.geometry
        for t in FRICTION:  # a field given: its torque (per wheel: each, and their mean as the torque)
            if t.key not in given and t.field in given:
                A = given.get("A", nominal["A"])
                given[t.key] = t.torque(given[t.field], float(normal_force(A, geo["R"], geo["r"], ctx.g)))
            fw = [given[k] for k in t.wheel_fields if k in given]
            if len(fw) == 4:
                N = float(normal_force(given.get("A", nominal["A"]), geo["R"], geo["r"], ctx.g))
                for kf, kq in zip(t.wheel_fields, t.wheel_keys, strict=True):
                    given.setdefault(kq, t.torque(given[kf], N))
                given.setdefault(t.key, t.torque(float(np.mean(fw)), N))
    out = {}
    for k in ctx.values:
        t = friction_of(k)
        per_wheel = t is not None and k in t.wheel_keys
        if k in given:
            out[k] = given[k]
        elif per_wheel and t.key in given:
            out[k] = given[t.key]
        elif k in (*INERTIAS, *FRICTION_KEYS, "kt") or (per_wheel and k in nominal):
            out[k] = float(nominal.get(k, nominal.get((t or ROLLING).key, 0.0)))
        else:  # effort bias, viscous friction, delay: none in the nominal robot
            out[k] = float(nominal.get(k, 0.0)) if k in nominal else 0.0
    return out, label
