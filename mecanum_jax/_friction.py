"""Rolling-friction torques, eqs. (3.20)-(3.23), (3.47) and the sigmoid (4.2) of [HR2017].

``smoothing`` selects the approximation of ``sgn(dphi)``:

* ``"paper"`` (default): the bipolar sigmoid (4.2), ``2 / (1 + exp(-10 dphi)) - 1``;
* ``"sign"``: the exact sign function (its derivative is zero, also at dphi = 0);
* a number ``k`` (Python float or traced array): the same sigmoid with sharpness ``k``,
  ``2 / (1 + exp(-k dphi)) - 1 = tanh(k dphi / 2)``. Raising ``k`` makes the fourth wheel
  mode stiff (rate about ``N f k / (2 C)``): shrink the step accordingly.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax.numpy as jnp

from ._errors import OptionError
from ._params import ModelParams, normal_force
from ._types import Wheels

PAPER_SHARPNESS = 10.0  # the constant 10 of (4.2)

Smoothing = Any  # "paper" | "sign" | float | array
"""The approximation of ``sgn(dphi)`` in the friction torques: ``"paper"`` (the sigmoid (4.2), sharpness
10), ``"sign"`` (the exact sign) or a sharpness ``k`` [s/rad] (a float or a traced array): ``tanh(k dphi / 2)``.
"""


def split_smoothing(smoothing: Smoothing) -> tuple[str, Any]:
    """(kind, sharpness): kind is static ("sign" or "sigmoid"), sharpness may be traced.

    Raises:
        OptionError: a string other than 'paper' or 'sign' (a number is checked where it
            enters, by ``simulate`` and ``step``: a kernel may run under ``jit``).
    """
    if isinstance(smoothing, str):
        if smoothing == "paper":
            return "sigmoid", PAPER_SHARPNESS
        if smoothing == "sign":
            return "sign", None
        raise OptionError("smoothing", smoothing, "must be 'paper', 'sign' or a sharpness > 0")
    return "sigmoid", smoothing


def sgn(dphi: Wheels, smoothing: Smoothing = "paper") -> Wheels:
    """The sign of dphi or its sigmoid approximation (4.2).

    Args:
        dphi: wheel rates [rad/s].
        smoothing: 'paper' (the sigmoid (4.2), sharpness 10 s/rad), 'sign' (exact), or a
            sharpness k [s/rad] for ``tanh(k dphi / 2)``.

    Returns:
        Values in [-1, 1], the shape of ``dphi``.
    """
    kind, k = split_smoothing(smoothing)
    if kind == "sign":
        return jnp.sign(dphi)
    # 2 / (1 + exp(-k x)) - 1 == tanh(k x / 2): same function as (4.2), no overflow.
    return jnp.tanh(0.5 * k * dphi)


class FrictionTerm(NamedTuple):
    """One friction term of the dynamics: torque ``N_i * field_i * shape(dphi_i)`` per wheel.

    Attributes:
        key: the name of the term's torque in the regressor's theta (``THETA_NAMES``).
        field: the ``ModelParams`` field that scales it (scalar or per wheel).
        shape: ``shape(dphi, smoothing)``, the torque per unit of ``N * field`` [1]; also the
            term's regressor column.
    """

    key: str
    field: str
    shape: Callable[[Wheels, Smoothing], Wheels]


FRICTION_TERMS = (FrictionTerm("Nf", "f", sgn),)  # rolling friction N_i f_i sgn(dphi_i), (3.47)
"""The friction terms of both models, in the order of their regressor columns."""


def friction_torque(p: ModelParams, dphi: Wheels, smoothing: Smoothing = "paper") -> Wheels:
    """Resisting wheel torques ``N_i f_i sgn(dphi_i) (+ b_i dphi_i)``, (3.20)-(3.23), (3.47).

    Args:
        p: parameters; ``f`` scalar or per wheel (leading axis 4); optional viscous ``b``.
        dphi: wheel rates, leading axis 4.
        smoothing: see the module docstring.

    Returns:
        The torques that (3.28) adds to ``M ddphi``; the generalised forces are
        ``Q = tau - friction_torque``.

    Note:
        The viscous term ``b dphi`` is an extension beyond the paper; with ``b=None`` it costs
        nothing.
    """
    out = None
    for t in FRICTION_TERMS:  # N_i f_i sgn(dphi_i), (3.47)
        term = normal_force(p) * getattr(p, t.field) * t.shape(dphi, smoothing)
        out = term if out is None else out + term
    if p.b is not None:
        out = out + p.b * dphi
    return out
