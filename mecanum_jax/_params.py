"""Physical and lumped parameters of the robot, eqs. (3.7)-(3.11) and (3.47) of [HR2017].

Both classes are JAX pytrees: every number is a data leaf, so ``jax.grad``, ``jax.vmap`` and
optax act on any field. No validation happens in ``__init__`` (JAX rebuilds these objects from
tracers); [`ModelParams.checked`][mecanum_jax.ModelParams.checked],
[`PhysicalParams.checked`][mecanum_jax.PhysicalParams.checked] and `check_params` check concrete values where Python
values enter, and let traced values pass.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._checks import check_positive, check_shape

ArrayLike = Any
"""A number of the model: a Python float, a NumPy or a JAX array (a tracer under ``jit``), in the field's unit."""

GEOMETRY = ("R", "r", "sx", "sy")  # the geometry fields of both classes [m], as result files store them
_NON_NEGATIVE = ("f", "r", "b")  # may be 0 (no friction, no rollers); every other field must be > 0
_PER_WHEEL = ("f", "b")  # a scalar or one value per wheel, shape (4,); every other field is a scalar


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class PhysicalParams:
    """Physical parameters of Section 4 of [HR2017].

    Attributes:
        m_p: platform mass [kg].
        m_k: mass of one mecanum wheel [kg].
        I_k: wheel inertia about its own axle [kg m^2].
        I_pzp: platform inertia about the vertical axis through S [kg m^2].
        I_kzp: one wheel's inertia about the vertical axis through S [kg m^2].
        f: rolling-friction arm [m], scalar or one per wheel (3.16).
        R: hub radius [m]; R + r is the rolling radius.
        r: roller radius [m].
        sx: half wheelbase [m].
        sy: half track [m].
        g: gravity [m/s^2] (the paper does not state it).
    """

    m_p: ArrayLike
    m_k: ArrayLike
    I_k: ArrayLike
    I_pzp: ArrayLike
    I_kzp: ArrayLike
    f: ArrayLike
    R: ArrayLike
    r: ArrayLike
    sx: ArrayLike
    sy: ArrayLike
    g: ArrayLike = 9.81

    @classmethod
    def checked(cls, **fields: Any) -> PhysicalParams:
        """Build from Python numbers, raising ``OptionError`` naming any bad field.

        Raises:
            OptionError: a field that is not finite, not > 0 (``f`` and ``r`` may be 0), or of
                the wrong shape (``f`` is a scalar or one per wheel, every other field a scalar).
        """
        return check_params(cls(**_arrays(fields)), prefix="")

    @classmethod
    def paper(cls) -> PhysicalParams:
        """The values of Section 4 of [HR2017], with g = 9.81 m/s^2."""
        return cls(
            m_p=2.0, m_k=0.4, I_k=5e-4, I_pzp=0.0178, I_kzp=0.0139, f=0.002,
            R=0.035, r=0.015, sx=0.095, sy=0.158, g=9.81,
        )

    def to_model(self) -> ModelParams:
        """Lumped parameters by eqs. (3.7)-(3.11)."""
        k = self.R + self.r
        s = self.sx + self.sy
        m_pc = self.m_p + 4.0 * self.m_k  # (3.7)
        I_pc = self.I_pzp + 4.0 * self.I_kzp  # (3.8)
        return ModelParams(
            A=m_pc * k**2 / 8.0,  # (3.9)
            B=I_pc * k**2 / (16.0 * s**2),  # (3.10)
            C=self.I_k,  # (3.11)
            f=self.f, R=self.R, r=self.r, sx=self.sx, sy=self.sy, g=self.g,
        )


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class ModelParams:
    """Lumped parameters (3.9)-(3.11) of [HR2017] plus geometry.

    Attributes:
        A: m_pc (R+r)^2 / 8, eq. (3.9) [kg m^2].
        B: I_pc (R+r)^2 / (16 (sx+sy)^2), eq. (3.10) [kg m^2].
        C: I_k, eq. (3.11) [kg m^2].
        f: rolling-friction arm [m]; a scalar, or shape (4,) for one value per wheel (3.16).
        R: hub radius [m].
        r: roller radius [m]; R + r is the rolling radius k.
        sx: half wheelbase [m].
        sy: half track [m]; sx + sy is the half-sum s.
        g: gravity [m/s^2].
        b: optional viscous wheel friction [N m s/rad], scalar or (4,); ``None`` (the
            default) means none and costs nothing. An extension beyond the paper.

    The normal force per wheel is derived, ``N = m_pc g / 4`` (3.47) with
    ``m_pc = 8 A / (R+r)^2``; see [`normal_force`][mecanum_jax.normal_force].
    """

    A: ArrayLike
    B: ArrayLike
    C: ArrayLike
    f: ArrayLike
    R: ArrayLike
    r: ArrayLike
    sx: ArrayLike
    sy: ArrayLike
    g: ArrayLike = 9.81
    b: ArrayLike | None = None

    @classmethod
    def paper(cls) -> ModelParams:
        """Lumped parameters of the paper's robot (Section 4): A=1.125e-3, B=1.7917e-4, C=5e-4."""
        return PhysicalParams.paper().to_model()

    @classmethod
    def checked(cls, **fields: Any) -> ModelParams:
        """Build from Python numbers, raising ``OptionError`` naming any bad field.

        Raises:
            OptionError: a field that is not finite, not > 0 (``f``, ``r`` and ``b`` may be 0),
                or of the wrong shape (``f`` and ``b`` are scalars or one per wheel, every other
                field a scalar).
        """
        return check_params(cls(**_arrays(fields)), prefix="")

    def astype(self, dtype: Any) -> ModelParams:
        """All leaves cast to ``dtype``."""
        return jax.tree.map(lambda x: jnp.asarray(x, dtype=dtype), self)

    def replace(self, **changes: Any) -> ModelParams:
        """A copy with some fields replaced."""
        return dataclasses.replace(self, **changes)


def _arrays(fields: dict[str, Any]) -> dict[str, Any]:
    """Lists and tuples of numbers (a per-wheel ``f = [..]`` from a file) made NumPy arrays, so
    that a traced kernel can multiply them."""
    return {k: np.asarray(v, dtype=float) if isinstance(v, (list, tuple)) else v for k, v in fields.items()}


def check_params(p: Any, prefix: str = "p.") -> Any:
    """Check every field of a [`ModelParams`][mecanum_jax.ModelParams] or
    [`PhysicalParams`][mecanum_jax.PhysicalParams]; return ``p``.

    Shapes are checked always (a traced leaf has its shape at trace time; under ``vmap`` each
    robot sees its own, unbatched shape); values only where they are concrete.

    Args:
        p: the parameters.
        prefix: how messages name a field (``"p."`` gives ``p.A = -1.0: ...``).

    Raises:
        OptionError: a field that is not finite, not > 0 (``f``, ``r`` and ``b`` may be 0), or of
            the wrong shape.
    """
    for field in dataclasses.fields(p):
        value, name = getattr(p, field.name), prefix + field.name
        if value is None and field.default is None:
            continue
        check_shape(name, value, (), (4,)) if field.name in _PER_WHEEL else check_shape(name, value, ())
        check_positive(name, value, allow_zero=field.name in _NON_NEGATIVE)
    return p


def rolling_radius(p: ModelParams) -> ArrayLike:
    """k = R + r, the effective rolling radius (R and r enter the model only through it)."""
    return p.R + p.r


def half_sum(p: ModelParams) -> ArrayLike:
    """s = sx + sy, which always appears as a sum."""
    return p.sx + p.sy


def platform_mass(p: ModelParams) -> ArrayLike:
    """Platform mass with the wheels, m_pc = 8 A / (R+r)^2, inverting (3.9).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        m_pc [kg].
    """
    return 8.0 * p.A / rolling_radius(p) ** 2


def normal_force(p: ModelParams) -> ArrayLike:
    """Normal force per wheel N = G_r / 4 = m_pc g / 4, eq. (3.47).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        N [N].
    """
    return platform_mass(p) * p.g / 4.0


def effective_mass(p: ModelParams) -> ArrayLike:
    """Effective mass m_e = m_pc + 4 I_k / (R+r)^2 = 4 (2A + C) / (R+r)^2, left side of (3.48)-(3.49).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        m_e [kg].
    """
    return 4.0 * (2.0 * p.A + p.C) / rolling_radius(p) ** 2


def effective_inertia(p: ModelParams) -> ArrayLike:
    """Effective inertia I_e = I_pc + 4 I_k s^2 / (R+r)^2 = 4 s^2 (4B + C) / (R+r)^2, left side of (3.50).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        I_e [kg m^2].
    """
    s = half_sum(p)
    return 4.0 * s**2 * (4.0 * p.B + p.C) / rolling_radius(p) ** 2


