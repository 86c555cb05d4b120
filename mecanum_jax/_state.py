"""State and trajectory pytrees, and the check of a state where it enters from Python."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp

from ._checks import check_finite, check_shape
from ._errors import OptionError
from ._params import ModelParams

_WHEEL_FIELDS = ("phi", "dphi")  # shape (4,), in wheel order; the pose fields are scalars


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class State:
    """State of one robot: wheel angles and rates (4,), pose of S in the world (scalars).

    The printed model has four degrees of freedom (3.14) and pose rates by (2.15), (3.31)-(3.32).
    The rolling model has three: its dphi stays in the range of J (``dphi = J v``), i.e. it is
    the body velocity in wheel coordinates.

    Attributes:
        phi: wheel angles [rad], (4,) in wheel order 1 FL, 2 FR, 3 RL, 4 RR.
        dphi: wheel rates [rad/s], (4,).
        x_S: x of the platform's centre S in the world [m].
        y_S: y of S in the world [m].
        beta: heading of the platform [rad], counter-clockwise positive.
    """

    phi: Any
    dphi: Any
    x_S: Any
    y_S: Any
    beta: Any

    @classmethod
    def zeros(cls, dtype=None) -> State:
        """The robot at rest at the origin.

        Args:
            dtype: float dtype of the leaves (default: JAX's default float).
        """
        z = jnp.zeros((), dtype)
        return cls(jnp.zeros(4, dtype), jnp.zeros(4, dtype), z, z, z)

    @classmethod
    def from_body(cls, p: ModelParams, v_body, x_S=0.0, y_S=0.0, beta=0.0, phi=None) -> State:
        """A state moving with body velocity ``[v_Sxp, v_Syp, dbeta]`` (wheel rates by (2.9)).

        Args:
            p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]); the geometry sets the rates.
            v_body: body velocity ``[v_Sxp, v_Syp, dbeta]`` [m/s, m/s, rad/s].
            x_S: initial x of S [m].
            y_S: initial y of S [m].
            beta: initial heading [rad].
            phi: initial wheel angles [rad], (4,); default zeros.

        Returns:
            The [`State`][mecanum_jax.State], in the dtype of ``v_body``.

        Raises:
            OptionError: ``v_body`` is not a 3-vector, ``phi`` not a 4-vector, the pose not
                scalars, or a concrete value is not finite.
        """
        from ._kinematics import inverse_kinematics

        check_finite("v_body", check_shape("v_body", v_body, (3,)))
        dphi = inverse_kinematics(p, jnp.asarray(v_body))
        dt = dphi.dtype
        phi = jnp.zeros_like(dphi) if phi is None else jnp.asarray(phi, dt)
        a = functools.partial(jnp.asarray, dtype=dt)
        return check_state(cls(phi, dphi, a(x_S), a(y_S), a(beta)), "")

    def check(self, name: str = "state") -> State:
        """Check shapes (always) and finiteness (of concrete values); returns ``self``.

        Raises:
            OptionError: a field of the wrong shape (phi, dphi (4,); x_S, y_S, beta scalars) or a
                concrete non-finite value, named ``name.field``.
        """
        return check_state(self, name)


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A simulated trajectory, time on the leading axis.

    Attributes:
        t: (T,) times [s].
        phi: (T, 4) wheel angles [rad].
        dphi: (T, 4) wheel rates [rad/s].
        ddphi: (T, 4) wheel accelerations [rad/s^2].
        tau: (T, 4) applied torques [N m] (the torque at each saved instant).
        x_S: (T,) x of S [m].
        y_S: (T,) y of S [m].
        beta: (T,) heading [rad].
        v_body: (T, 3) ``[v_Sxp, v_Syp, dbeta]`` [m/s, m/s, rad/s].
        v_world: (T, 3) ``[dx_S, dy_S, dbeta]`` [m/s, m/s, rad/s].
    """

    t: Any
    phi: Any
    dphi: Any
    ddphi: Any
    tau: Any
    x_S: Any
    y_S: Any
    beta: Any
    v_body: Any
    v_world: Any

    def final_state(self) -> State:
        """The last saved state (to continue a simulation)."""
        return State(self.phi[-1], self.dphi[-1], self.x_S[-1], self.y_S[-1], self.beta[-1])


def check_state(state: Any, name: str = "state0") -> Any:
    """Check a [`State`][mecanum_jax.State] at the Python boundary (see [`State.check`][mecanum_jax.State.check]);
    returns it."""
    if not isinstance(state, State):
        raise OptionError(name or "state", f"<{type(state).__name__}>", "must be a mecanum_jax.State")
    for field in dataclasses.fields(state):
        full = f"{name}.{field.name}" if name else field.name
        value = getattr(state, field.name)
        check_finite(full, check_shape(full, value, (4,) if field.name in _WHEEL_FIELDS else ()))
    return state
