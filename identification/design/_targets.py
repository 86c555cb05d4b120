"""What a plan should make identifiable: the quantities ``identify`` can report for the model
and what is known, and why the others are not targets.

A plan is a reference path, so its wheel motion is kinematically consistent (``dphi = J v``,
(2.9)): the fourth wheel mode ``e4 = [1, 1, -1, -1]`` is not driven. That decides the targets
(the fit's own verdict, ``identification._verdict.excitation_notes``, says the same of a log):

* printed model ('paper'): M has the fixed eigenvectors of (3.27) with eigenvalues 2A+C (e1,
  e2), 4B+C (e3) and C (e4); a path reaches 2A+C, 4B+C and the friction torque N f only. A
  known mass fixes A (3.9), which separates C from 2A+C and B from 4B+C: then B, C and f.
* rolling model: the Coriolis terms ``m_pc w v`` (``m_pc = 8 A / k^2``) of translation mixed
  with rotation separate A from C: A, B, C and f; with a known mass, B, C and f.

Coordinates: the fit's ``z = log(theta / theta_nominal)`` over its free parameters (A, B, C,
N f; A dropped when the mass is known); the targets are logs of functions of them, and a
nuisance coordinate (C when only 2A+C and 4B+C are targets) completes them to a square,
invertible change of coordinates, so its information can be profiled out.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from mecanum_jax.internal import model_of

from .._params import FRICTION, FRICTION_FIELDS, FRICTION_KEYS


@dataclasses.dataclass(frozen=True)
class Targets:
    """The targets of a design, and why.

    Attributes:
        names: the target quantities (names as ``identify`` reports them).
        nuisance: coordinates profiled out (completing the targets to the free parameters).
        free: the fit's free parameters, in the order of ``z``.
        reason: why these are the targets.
        not_targets: quantity -> why a plan cannot identify it.
    """

    names: tuple[str, ...]
    nuisance: tuple[str, ...]
    free: tuple[str, ...]
    reason: str
    not_targets: dict[str, str] = dataclasses.field(default_factory=dict, hash=False,
                                                    compare=False)


def choose_targets(model: str, mass_known: bool) -> Targets:
    """The targets for ``model`` ('paper' or 'rolling') with or without a known mass."""
    if not model_of(model).coriolis:  # A and C apart only through the Coriolis terms
        e4 = ("a reference path moves the wheels kinematically consistently (dphi = J v), so "
              "the 4th wheel mode [1,1,-1,-1], whose inertia is C, is not excited")
        if mass_known:
            return Targets(("B", "C", *FRICTION_FIELDS), (), ("B", "C", *FRICTION_KEYS),
                           "printed model with a known mass: the mass fixes A (3.9), so 2A+C "
                           "gives C and 4B+C gives B; N f gives f", {"A": "known from the mass"})
        return Targets(("2A+C", "4B+C", *FRICTION_KEYS), ("C",), ("A", "B", "C", *FRICTION_KEYS),
                       "printed model: a path determines the eigenvalues 2A+C (translation) "
                       "and 4B+C (rotation) of M (3.27) and the friction torque N f",
                       {"A, B, C apart": e4 + "; give the mass (--mass) to separate them",
                        "f": "f = N f / N needs the mass (N = m_pc g / 4, (3.47))"})
    if mass_known:
        return Targets(("B", "C", *FRICTION_FIELDS), (), ("B", "C", *FRICTION_KEYS),
                       "rolling model with a known mass: the mass fixes A (3.9); 2A+C gives C, "
                       "4B+C gives B, N f gives f", {"A": "known from the mass"})
    return Targets(("A", "B", "C", *FRICTION_FIELDS), (), ("A", "B", "C", *FRICTION_KEYS),
                   "rolling model: the Coriolis terms m_pc w v of translation mixed with "
                   "rotation separate A from C", {})


def coordinates(z, nominal: dict[str, float], targets: Targets):
    """Logs of the targets then the nuisance coordinates, as a function of ``z``.

    Args:
        z: (P,) log of the free parameters over their nominal values.
        nominal: nominal values of A, B, C, Nf.
        targets: the `Targets`.
    """
    v = dict(nominal)
    for i, n in enumerate(targets.free):
        v[n] = nominal[n] * jnp.exp(z[i])
    q = {"A": v["A"], "B": v["B"], "C": v["C"], "2A+C": 2 * v["A"] + v["C"], "4B+C": 4 * v["B"] + v["C"],
         **{t.key: v[t.key] for t in FRICTION},
         **{t.field: v[t.key] / v["A"] for t in FRICTION}}  # f = N f / N, N proportional to A
    return jnp.log(jnp.stack([q[n] for n in targets.names + targets.nuisance]))
