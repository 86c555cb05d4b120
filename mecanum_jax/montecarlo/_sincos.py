"""Vectorisable sin and cos, and the rotation (3.31)-(3.32) built on them.

XLA:CPU lowers ``jnp.sin`` / ``jnp.cos`` to scalar libm calls that do not vectorise
(benchmarks/RESULTS.md); in the batched rollout the rotation (3.31)-(3.32) of every robot's body
velocity by its angle beta then costs more than the dynamics. [`sincos`][mecanum_jax.montecarlo.sincos] (Cody-Waite
range reduction and the Cephes minimax polynomials) uses only multiply-adds, rounding and selects, so
XLA vectorises it over the batch. Accuracy: within 1 ulp of libm for |x| up to about 1e5
(tested to 2.3e-16 absolute in float64, 1e-7 in float32); the reduction loses accuracy for much
larger arguments, which a platform angle never reaches.

`to_body` and `to_world` are the core's ``world_to_body`` / ``body_to_world`` with
the sine and cosine given (computed once per stage and shared by the controller and the plant).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

# Cephes sin.c / sinf.c minimax coefficients on [-pi/4, pi/4] (S. Moshier, public domain).
_SIN64 = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
          -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_COS64 = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
          2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)
_SIN32 = (-1.9515295891e-4, 8.3321608736e-3, -1.6666654611e-1)
_COS32 = (2.443315711809948e-5, -1.388731625493765e-3, 4.166664568298827e-2)
# pi/2 split so that n * part is exact for the n that occur (Cody-Waite).
_PIO2_64 = (1.5707963267341256e00, 6.0771005065061922e-11, 2.0222662487959506e-21)
_PIO2_32 = (1.5703125, 4.837512969970703125e-4, 7.549789948768648e-8)


def _horner(coefs, z):
    acc = coefs[0]
    for c in coefs[1:]:
        acc = acc * z + c
    return acc


def sincos(x):
    """``(sin(x), cos(x))`` elementwise, in the dtype of ``x`` (float32 or float64).

    Args:
        x: angles [rad], any shape.

    Returns:
        ``(sin(x), cos(x))``, each the shape and dtype of ``x``.
    """
    x = jnp.asarray(x)
    wide = x.dtype == jnp.float64
    p1, p2, p3 = _PIO2_64 if wide else _PIO2_32
    n = jnp.round(x * (2.0 / math.pi))
    r = ((x - n * p1) - n * p2) - n * p3  # r in [-pi/4, pi/4]
    z = r * r
    s = r + r * z * _horner(_SIN64 if wide else _SIN32, z)
    c = 1.0 - 0.5 * z + z * z * _horner(_COS64 if wide else _COS32, z)
    q = n.astype(jnp.int32) & 3  # quadrant
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    return sin, cos


def sincos_of(beta, fast: bool = True):
    """``(sin, cos)`` of ``beta``: [`sincos`][mecanum_jax.montecarlo.sincos] with ``fast``, else
    ``jnp.sin``/``jnp.cos``."""
    return sincos(beta) if fast else (jnp.sin(beta), jnp.cos(beta))


def to_body(sc, w):
    """World ``[dx, dy]`` to body axes, (3.31)-(3.32), with ``sc = (sin beta, cos beta)``."""
    sn, cs = sc
    return w[0] * cs + w[1] * sn, -w[0] * sn + w[1] * cs


def to_world(sc, v):
    """Body ``[v_x, v_y]`` to world axes, the inverse of `to_body`."""
    sn, cs = sc
    return v[0] * cs - v[1] * sn, v[0] * sn + v[1] * cs
