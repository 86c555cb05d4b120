"""State and trajectory pytrees."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp

from ._params import ModelParams


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["phi", "dphi", "x_S", "y_S", "beta"],
    meta_fields=[],
)
@dataclasses.dataclass(frozen=True)
class State:
    """State of one robot: wheel angles and rates (4,), pose of S in the world (scalars).

    The printed model has four degrees of freedom (3.14) and pose rates by (2.15), (3.31)-(3.32).
    The rolling model has three: its dphi stays in the range of J (``dphi = J v``), i.e. it is
    the body velocity in wheel coordinates.
    """

    phi: Any
    dphi: Any
    x_S: Any
    y_S: Any
    beta: Any

    @classmethod
    def zeros(cls, dtype=None) -> State:
        """The robot at rest at the origin."""
        z = jnp.zeros((), dtype)
        return cls(jnp.zeros(4, dtype), jnp.zeros(4, dtype), z, z, z)

    @classmethod
    def from_body(cls, p: ModelParams, v_body, x_S=0.0, y_S=0.0, beta=0.0, phi=None) -> State:
        """A state moving with body velocity ``[v_Sxp, v_Syp, dbeta]`` (wheel rates by (2.9))."""
        from ._kinematics import inverse_kinematics

        dphi = inverse_kinematics(p, jnp.asarray(v_body))
        dt = dphi.dtype
        phi = jnp.zeros_like(dphi) if phi is None else jnp.asarray(phi, dt)
        a = functools.partial(jnp.asarray, dtype=dt)
        return cls(phi, dphi, a(x_S), a(y_S), a(beta))


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["t", "phi", "dphi", "ddphi", "tau", "x_S", "y_S", "beta", "v_body", "v_world"],
    meta_fields=[],
)
@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A simulated trajectory, time on the leading axis.

    Attributes:
        t: (T,) times [s].
        phi, dphi, ddphi: (T, 4) wheel angles, rates, accelerations.
        tau: (T, 4) applied torques [N m] (the torque at each saved instant).
        x_S, y_S, beta: (T,) pose of S.
        v_body: (T, 3) ``[v_Sxp, v_Syp, dbeta]``; v_world: (T, 3) ``[dx_S, dy_S, dbeta]``.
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
