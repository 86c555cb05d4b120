"""The reference path of a plan: a truncated Fourier series of the world pose, at rest at both ends.

With ``s = t / T`` over a plan of duration T, each pose coordinate ``q`` (x, y [m]; yaw [rad]) is

    q(s) = q_0 + sum_k a_k (1 - cos 2 pi k s) + b_k sin 2 pi k s,      k = 1..K,

which starts and ends at ``q_0``. Velocity and acceleration vanish at both ends when
``sum_k k b_k = 0`` and ``sum_k k^2 a_k = 0`` (the series is periodic, so one end's conditions
are the other's); `project` puts any coefficients on those two planes by the orthogonal
projection. The free coordinates ``u`` of the optimiser are O(1): ``a_k = u_k v T / (2 pi k)``
with ``v`` the coordinate's speed limit, so ``u_k = 1`` alone moves that coordinate at about its
speed limit whatever the duration, and harmonic k's coordinate means the same in a family of any
size (a smaller family's coordinates, padded with zeros, are a larger family's: the optimiser's
continuation over harmonics, ``_optimize``).

A family of K harmonics is computed on a wider array of ``Kmax`` columns (`family_width`)
with the first K active (``mask``): the coefficients beyond K are zero and the projection acts on
the active ones only, so families of different sizes share one compiled program.

`FourierPath` is a pytree with ``kinematics(t) -> (pose, vel, acc)``, the protocol of the
references of ``mecanum_jax.montecarlo`` (a computed-torque controller can track it).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp


@functools.partial(jax.tree_util.register_dataclass, data_fields=["a", "b", "pose0", "T"],
                   meta_fields=[])
@dataclasses.dataclass(frozen=True)
class FourierPath:
    """World pose ``[x, y, yaw]`` of time, a truncated Fourier series (module docstring).

    Attributes:
        a: (3, K) cosine coefficients [m, m, rad] (on the zero-acceleration plane).
        b: (3, K) sine coefficients [m, m, rad] (on the zero-velocity plane).
        pose0: (3,) start (and end) pose [m, m, rad].
        T: duration [s].
    """

    a: Any
    b: Any
    pose0: Any
    T: Any

    def _omega(self):
        K = self.a.shape[-1]
        return 2.0 * math.pi * jnp.arange(1, K + 1, dtype=self.a.dtype) / self.T  # [rad/s]

    def kinematics(self, t):
        """World pose, velocity and acceleration, each (3,), at time ``t`` [s] (a scalar).

        Outside [0, T] the robot rests at ``pose0``.
        """
        t = jnp.clip(jnp.asarray(t, self.a.dtype), 0.0, self.T)
        w = self._omega()
        c, s = jnp.cos(w * t), jnp.sin(w * t)
        pose = self.pose0 + self.a @ (1.0 - c) + self.b @ s
        inside = (t > 0) & (t < self.T)
        vel = jnp.where(inside, (self.a * w) @ s + (self.b * w) @ c, 0.0)
        acc = jnp.where(inside, (self.a * w**2) @ c - (self.b * w**2) @ s, 0.0)
        return pose, vel, acc

    def pose(self, t):
        """World pose (3,) at time ``t`` [s]."""
        return self.kinematics(t)[0]

    def sample(self, t):
        """Pose, velocity and acceleration on a grid ``t`` (N,): three (N, 3) arrays."""
        return self.sample_basis(basis(t, self.a.shape[-1], self.T))

    def sample_basis(self, cs):
        """`sample` from a grid's Fourier basis (the same three (N, 3) arrays).

        Args:
            cs: ``(cos, sin)`` of ``2 pi k t / T`` on the grid, each (N, K) (``_path.basis``).
        """
        c, s = cs
        w = self._omega()
        pose = self.pose0 + (1.0 - c) @ self.a.T + s @ self.b.T
        vel = s @ (self.a * w).T + c @ (self.b * w).T
        acc = c @ (self.a * w**2).T - s @ (self.b * w**2).T
        return pose, vel, acc


def basis(t, K: int, T):
    """``(cos, sin)`` of ``2 pi k t / T``, k = 1..K, on a grid ``t`` (N,): each (N, K).

    It does not depend on the coefficients: a design computes it once per grid, and every
    path of the family is then sampled by matrix products (`FourierPath.sample_basis`).
    """
    t = jnp.asarray(t)
    wt = t[:, None] * (2.0 * math.pi * jnp.arange(1, K + 1, dtype=t.dtype) / T)[None, :]
    return jnp.cos(wt), jnp.sin(wt)


FAMILY_WIDTH = 64  # the narrowest array of harmonics a family is computed on (module docstring)


def family_width(K: int) -> int:
    """The array width ``Kmax`` a family of ``K`` harmonics is computed on: ``FAMILY_WIDTH``, or
    the next power of two above it."""
    w = FAMILY_WIDTH
    while w < K:
        w *= 2
    return w


def coefficient_scale(K: int, T: float, speeds, dtype=jnp.float64):
    """(3, K) scale from the optimiser's O(1) coordinates to the coefficients (module docstring).

    Args:
        K: harmonics.
        T: duration [s].
        speeds: (3,) speed scale of x, y [m/s] and yaw [rad/s].
    """
    k = jnp.arange(1, K + 1, dtype=dtype)
    return jnp.asarray(speeds, dtype)[:, None] * T / (2.0 * math.pi * k[None, :])


def project(a, b, mask=None):
    """``(a, b)`` projected on ``sum k^2 a_k = 0`` and ``sum k b_k = 0`` (rest at both ends).

    Args:
        a: (..., K) cosine coefficients.
        b: (..., K) sine coefficients.
        mask: (K,) 1 for the active harmonics, 0 for the others (kept at zero); None: all.
    """
    K = a.shape[-1]
    k = jnp.arange(1, K + 1, dtype=a.dtype)
    ca, cb = k**2, k
    if mask is not None:
        ca, cb = ca * mask, cb * mask
    a = a - (a @ ca)[..., None] * ca / (ca @ ca)
    b = b - (b @ cb)[..., None] * cb / (cb @ cb)
    return a, b


def path_of(u, scale, pose0, T, mask=None) -> FourierPath:
    """The path of optimiser coordinates ``u`` (3, 2, K): ``a = scale u[:, 0]``, ``b = scale
    u[:, 1]``, projected (`project`); with ``mask`` (K,), only the active harmonics."""
    if mask is not None:
        u = u * mask
    a, b = project(scale * u[:, 0], scale * u[:, 1], mask)
    return FourierPath(a, b, jnp.asarray(pose0, a.dtype), jnp.asarray(T, a.dtype))
