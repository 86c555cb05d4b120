"""How many RK4 substeps per log sample the fit and its validation integrate with.

The stiffest mode of the friction sigmoid (4.2) of [HR2017] decays at about
``lambda = N f k_s / (2 I)`` (``I`` the smallest modal inertia: ``C`` for the printed model,
min(2A + C, 4B + C) for the rolling one, (3.27)), plus ``b / I`` with viscous friction; the
substep ``h`` keeps ``h lambda <= H_LAMBDA``.
"""

from __future__ import annotations

import math

from mecanum_jax.internal import model_of

from ._params import ROLLING

H_LAMBDA = 0.25  # RK4 step x stiffest rate: local error ~ (0.25)^5 / 120 ~ 1e-5 of the mode
MAX_SUBSTEPS = 64


def n_substeps(values: dict, dt: float, sharp: float, model: str) -> int:
    """RK4 substeps per sample keeping ``h lambda <= H_LAMBDA`` for the stiffest friction mode."""
    t = ROLLING
    nf = max(values.get(t.key, 0.0), *(values.get(k, 0.0) for k in t.wheel_keys))
    # the smallest modal inertia among the model's states: 2A+C (e1, e2), 4B+C (e3), C (e4)
    modes = [2 * values["A"] + values["C"], 4 * values["B"] + values["C"], values["C"]]
    inertia = min(modes[:model_of(model).n_dof - 1])
    lam = nf * sharp / (2.0 * inertia)
    if "b" in values or "b1" in values:
        b = max(abs(values.get("b", 0.0)), *(abs(values.get(f"b{i}", 0.0)) for i in range(1, 5)))
        lam += b / inertia
    return int(min(MAX_SUBSTEPS, max(1, math.ceil(dt * lam / H_LAMBDA))))
