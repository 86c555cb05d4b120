"""Wheel-space mass matrix M and its inverse, eqs. (3.13), (3.27) and (3.30) of [HR2017].

M is diagonalised by fixed vectors, independent of A, B, C (``tests/test_mass_matrix.py`` checks it):
``e1 = [1,1,1,1]`` and ``e2 = [-1,1,1,-1]`` with eigenvalue ``2A + C`` (forward, sideways),
``e3 = [-1,1,-1,1]`` with ``4B + C`` (rotation), ``e4 = [1,1,-1,-1]`` with ``C`` (the wheel
motion that moves no platform). Hence ``M = sum_i lambda_i e_i e_i^T / 4`` and applying
``M^-1`` costs a few multiply-adds: the hot path never solves a linear system.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._kinematics import from_modal, modal
from ._params import ModelParams
from ._types import Matrix4, Wheels


def eigenvalues(p: ModelParams):
    """Eigenvalues of M for e1, e2, e3, e4: (2A+C, 2A+C, 4B+C, C).

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        A tuple of the four eigenvalues [kg m^2], in the order of the modal vectors e1..e4.
    """
    lt = 2.0 * p.A + p.C
    return lt, lt, 4.0 * p.B + p.C, p.C


def mass_matrix(p: ModelParams) -> Matrix4:
    """Wheel-space mass matrix M, eq. (3.27) of [HR2017].

    Args:
        p: lumped parameters, eqs. (3.9)-(3.11).

    Returns:
        The symmetric positive-definite (4, 4) matrix M (trailing batch axes if A, B, C have them).
    """
    d = p.A + p.B + p.C  # diagonal of (3.27)
    a = p.A - p.B
    b = p.B
    return jnp.stack(
        [
            jnp.stack([d, -b, b, a]),
            jnp.stack([-b, d, a, b]),
            jnp.stack([b, a, d, -b]),
            jnp.stack([a, b, -b, d]),
        ]
    )


def mass_matrix_inv(p: ModelParams) -> Matrix4:
    """Closed-form inverse of M, eq. (3.30) of [HR2017].

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).

    Returns:
        The (4, 4) matrix M^-1 [1/(kg m^2)].

    Note:
        The denominator ``8AB + 2AC + 4BC + C^2`` of (3.30) equals ``(2A+C)(4B+C)``.
    """
    A, B, C = p.A, p.B, p.C
    den = (8.0 * A * B + 2.0 * A * C + 4.0 * B * C + C**2) * C  # (3.30)
    d = (2.0 * A * B + A * C + 3.0 * B * C + C**2) / den
    o = -(2.0 * A * B + A * C - B * C) / den
    b = B / ((4.0 * B + C) * C)
    return jnp.stack(
        [
            jnp.stack([d, b, -b, o]),
            jnp.stack([b, d, o, -b]),
            jnp.stack([-b, o, d, b]),
            jnp.stack([o, -b, b, d]),
        ]
    )


def apply_mass_matrix(p: ModelParams, x: Wheels) -> Wheels:
    """M x through the eigen-decomposition (no matrix formed)."""
    l1, l2, l3, l4 = eigenvalues(p)
    u1, u2, u3, u4 = modal(x)
    return from_modal(l1 * u1 / 4.0, l2 * u2 / 4.0, l3 * u3 / 4.0, l4 * u4 / 4.0)


def solve_mass_matrix(p: ModelParams, q: Wheels) -> Wheels:
    """M^-1 q through the eigen-decomposition, equal to (3.30) applied to q."""
    l1, l2, l3, l4 = eigenvalues(p)
    u1, u2, u3, u4 = modal(q)
    # multiply by per-robot reciprocals: a division inside the fusion runs per element (4 vector
    # divisions per stage in a sharded rollout, benchmarks/RESULTS.md)
    return from_modal(u1 * (0.25 / l1), u2 * (0.25 / l2), u3 * (0.25 / l3), u4 * (0.25 / l4))
