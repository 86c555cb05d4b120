"""The quantities a fit knows about: their kind, coordinates and units, in one table.

A quantity's kind is a field of :class:`Quantity`, never read from its name:

* ``"physical"``: the lumped parameters A, B, C of eqs. (3.9)-(3.11) and the friction arm f
  (3.39);
* ``"combination"``: what a log determines even when it cannot separate A, B, C (the eigenvalues of M, (3.27)):
  2A+C, 4B+C and the friction torque N f (the regressor's fourth column, ``mecanum_jax.regressor``);
* ``"nuisance"``: what describes the sensors or the drive, not the robot: the torque constant
  ``kt``, effort biases, viscous friction ``b``, the effort delay.

``wheel`` (1-4) marks the per-wheel variants (``Nf1``.., ``f1``.., ``bias1``.., ``b1``..).
``positive`` quantities are fitted in log coordinates (``value = ref * exp(z)``) and get
log-normal intervals; signed ones are fitted as ``value = ref * z``.
"""

from __future__ import annotations

import dataclasses

import mecanum_jax as mj

GEOMETRY_KEYS = ("R", "r", "sx", "sy")


@dataclasses.dataclass(frozen=True)
class Quantity:
    """One fitted or derived quantity.

    Attributes:
        name: its key in ``FitResult.params`` / ``combinations`` and the JSON.
        kind: 'physical', 'combination' or 'nuisance' (module docstring).
        positive: fitted in log coordinates; log-normal interval.
        unit: SI unit, for the JSON's ``units`` block.
        wheel: 1-4 for a per-wheel quantity, else None.
    """

    name: str
    kind: str
    positive: bool
    unit: str
    wheel: int | None = None


def _table() -> dict[str, Quantity]:
    q = [Quantity("A", "physical", True, "kg m^2"), Quantity("B", "physical", True, "kg m^2"),
         Quantity("C", "physical", True, "kg m^2"), Quantity("f", "physical", True, "m"),
         Quantity("2A+C", "combination", True, "kg m^2"),
         Quantity("4B+C", "combination", True, "kg m^2"), Quantity("Nf", "combination", True, "N m"),
         Quantity("kt", "nuisance", True, "N m per effort unit"),
         Quantity("b", "nuisance", False, "N m s/rad"), Quantity("delay", "nuisance", False, "s")]
    for i in range(1, 5):
        q += [Quantity(f"f{i}", "physical", True, "m", i),
              Quantity(f"Nf{i}", "combination", True, "N m", i),
              Quantity(f"bias{i}", "nuisance", False, "N m", i),
              Quantity(f"b{i}", "nuisance", False, "N m s/rad", i)]
    return {x.name: x for x in q}


QUANTITIES: dict[str, Quantity] = _table()
FIXABLE = ("A", "B", "C", "Nf", "f", "kt")  # what ``fix=`` / ``--fix`` may hold
UNITS = {"A": "kg m^2", "B": "kg m^2", "C": "kg m^2", "f": "m", "2A+C": "kg m^2",
         "4B+C": "kg m^2", "Nf": "N m", "kt": "N m per effort unit", "bias": "N m",
         "b": "N m s/rad", "delay": "s", "geometry": "m"}


def positive(name: str) -> bool:
    """Whether ``name`` is fitted in log coordinates."""
    return QUANTITIES[name].positive


def kind(name: str) -> str:
    """The kind of ``name`` ('physical', 'combination' or 'nuisance')."""
    return QUANTITIES[name].kind


def normal_force(A, R, r, g):
    """Normal force per wheel from A: ``mecanum_jax.normal_force`` (N = m_pc g / 4, eq. (3.47))
    of a robot whose mass m_pc = 8 A / (R+r)^2 (3.9); only A, R, r and g matter."""
    return mj.normal_force(mj.ModelParams(A=A, B=A, C=A, f=0.0, R=R, r=r, sx=R, sy=R, g=g))


def paper_prior() -> dict[str, float]:
    """The start of last resort: the paper's robot (``ModelParams.paper()``, Section 4), kt = 1."""
    p = mj.ModelParams.paper()
    out = {k: float(getattr(p, k)) for k in ("A", "B", "C")}
    out["Nf"] = float(mj.normal_force(p) * p.f)
    out["kt"] = 1.0
    return out
