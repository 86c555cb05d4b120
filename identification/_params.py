"""The quantities a fit knows about: their kind, coordinates and units, in one table.

A quantity's kind is a field of `Quantity`, never read from its name:

* ``"physical"``: the lumped parameters A, B, C of eqs. (3.9)-(3.11) and the friction arm f
  (3.39);
* ``"combination"``: what a log determines even when it cannot separate A, B, C (the eigenvalues of M, (3.27)):
  2A+C, 4B+C and the friction torque N f (the regressor's fourth column, ``mecanum_jax.regressor``);
* ``"nuisance"``: what describes the sensors or the drive, not the robot: the torque constant
  ``kt``, effort biases, viscous friction ``b``, the effort delay.

``wheel`` (1-4) marks the per-wheel variants (``Nf1``.., ``f1``.., ``bias1``.., ``b1``..,
``gain1``..: the relative effort gains of ``per_wheel_gain``, their product 1).
``positive`` quantities are fitted in log coordinates (``value = ref * exp(z)``) and get
log-normal intervals; signed ones are fitted as ``value = ref * z``.

The friction terms are a table too ([`FRICTION`][identification.FRICTION], one
[`FrictionTerm`][identification.FrictionTerm] each): the fit's modules read a term's keys, units and scaling from it and
never spell them out, so a new term is its entry here (and, in the core, its ``ModelParams`` field, its torque and its
regressor column).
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


@dataclasses.dataclass(frozen=True)
class FrictionTerm:
    """One friction term of the model: its fitted torque and the ``ModelParams`` field it sets.

    The fit's coordinate is the torque the term applies (linear in the regressor's column of the
    same name, ``mecanum_jax.THETA_NAMES``); the core's field is that torque over the normal
    force per wheel ``N = m_pc g / 4 = 2 A g / k^2``, (3.47) of [HR2017].

    Attributes:
        key: the fitted torque's name (``fix=``, ``FitResult.combinations``, the JSON).
        field: the ``ModelParams`` field, ``key`` over N (``FitResult.params``).
        unit: unit of ``key``.
        field_unit: unit of ``field``.
        label: what the term is, in words.
    """

    key: str
    field: str
    unit: str
    field_unit: str
    label: str

    @property
    def wheel_keys(self) -> tuple[str, ...]:
        """The per-wheel torques, wheels 1-4 (``per_wheel_f``)."""
        return tuple(f"{self.key}{i}" for i in range(1, 5))

    @property
    def wheel_fields(self) -> tuple[str, ...]:
        """The per-wheel fields, wheels 1-4."""
        return tuple(f"{self.field}{i}" for i in range(1, 5))

    def torque(self, field_value, N):
        """The torque ``field_value * N`` [N m] of a field value and the normal force N [N]."""
        return field_value * N

    def of_torque(self, torque, N):
        """The field value ``torque / N`` of a torque and the normal force N [N]."""
        return torque / N


FRICTION: tuple[FrictionTerm, ...] = (
    FrictionTerm("Nf", "f", "N m", "m", "rolling friction: arm f (3.39), torque N f"),
)
"""The friction terms the fit reports, one [`FrictionTerm`][identification.FrictionTerm] each
(the same terms, in the same order, as the core's friction torque and regressor columns)."""
ROLLING = FRICTION[0]  # the rolling friction of the sigmoid (4.2): stiffness and viscous scales
FRICTION_KEYS = tuple(t.key for t in FRICTION)  # the fitted friction torques
FRICTION_FIELDS = tuple(t.field for t in FRICTION)  # their ModelParams fields
INERTIAS = ("A", "B", "C")  # the lumped inertias (3.9)-(3.11)
MODAL = ("2A+C", "4B+C")  # the eigenvalues of M a log determines, (3.27)
PHYSICAL = (*INERTIAS, *FRICTION_FIELDS)  # ``FitResult.params``' model parameters, in order
COMBINATIONS = (*MODAL, *FRICTION_KEYS)  # ``FitResult.combinations``, in order
THETA = (*INERTIAS, *FRICTION_KEYS)  # the regressor's parameters (``mecanum_jax.THETA_NAMES``)


def _table() -> dict[str, Quantity]:
    q = [Quantity(n, "physical", True, "kg m^2") for n in INERTIAS]
    q += [Quantity(t.field, "physical", True, t.field_unit) for t in FRICTION]
    q += [Quantity(n, "combination", True, "kg m^2") for n in MODAL]
    q += [Quantity(t.key, "combination", True, t.unit) for t in FRICTION]
    q += [Quantity("kt", "nuisance", True, "N m per effort unit"),
          Quantity("b", "nuisance", False, "N m s/rad"), Quantity("delay", "nuisance", False, "s")]
    for i in range(1, 5):
        q += [Quantity(t.wheel_fields[i - 1], "physical", True, t.field_unit, i) for t in FRICTION]
        q += [Quantity(t.wheel_keys[i - 1], "combination", True, t.unit, i) for t in FRICTION]
        q += [Quantity(f"bias{i}", "nuisance", False, "N m", i),
              Quantity(f"b{i}", "nuisance", False, "N m s/rad", i),
              Quantity(f"gain{i}", "nuisance", True, "1", i)]
    return {x.name: x for x in q}


QUANTITIES: dict[str, Quantity] = _table()
GAINS = ("gain1", "gain2", "gain3")  # the fitted relative effort gains; gain4 = 1 / (gain1 gain2 gain3)
FIXABLE = (*INERTIAS, *FRICTION_KEYS, *FRICTION_FIELDS, "kt")
"""The quantities a fit may be told (``fit(fix=...)``, ``identify --fix NAME=VALUE``): A, B, C
[kg m^2], the friction torque Nf [N m], its arm f [m], the torque constant kt."""
UNITS = {**{n: QUANTITIES[n].unit for n in (*PHYSICAL, *COMBINATIONS, "kt")}, "bias": "N m",
         "b": "N m s/rad", "delay": "s", "geometry": "m"}


def friction_of(name: str) -> FrictionTerm | None:
    """The friction term whose torque, field or per-wheel variant ``name`` is (None if none)."""
    for t in FRICTION:
        if name in (t.key, t.field, *t.wheel_keys, *t.wheel_fields):
            return t
    return None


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
    out = {k: float(getattr(p, k)) for k in INERTIAS}
    out.update({t.key: float(t.torque(getattr(p, t.field), mj.normal_force(p))) for t in FRICTION})
    out["kt"] = 1.0
    return out


def fixed_quantities(fixed: tuple[str, ...]) -> set[str]:
    """The reported quantities a fit holds at known values, given its fixed parameters: the
    fixed inertias and kt, a friction term whose coefficient is fixed (and its coefficient where
    A is fixed too), and a combination whose both parts are fixed."""
    out = {n for n in fixed if n in (*INERTIAS, "kt")}
    for t in FRICTION:
        if t.key in fixed or t.wheel_keys[0] in fixed:
            out.add(t.key)
            if "A" in fixed:
                out.add(t.field)
    if "A" in fixed and "C" in fixed:
        out.add("2A+C")
    if "B" in fixed and "C" in fixed:
        out.add("4B+C")
    return out
