"""Explicit Runge-Kutta steps of a pytree state: ``"rk4"`` (classical, 4th order), ``"heun"``
(2nd order), ``"euler"`` (1st order).

Used by ``simulate``, ``step`` and the batched rollouts of ``montecarlo``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._checks import is_traced

TABLEAU = {  # (stage times c, weights b); explicit methods whose stage i uses stage i-1 only
    "euler": ((0.0,), (1.0,)),
    "heun": ((0.0, 1.0), (0.5, 0.5)),
    "rk4": ((0.0, 0.5, 0.5, 1.0), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
}
"""Stage times and weights of each integrator, by name."""


def _axpy(a, x, y):
    return jax.tree.map(lambda xi, yi: yi + a * xi, x, y)


def explicit_step(rates, y, n, dt, integrator: str, static_c: bool = False):
    """One explicit Runge-Kutta step; also returns the aux of the first stage (at y).

    ``rates(y, n, c)`` is called through one inner ``jax.jit`` with the stage's time fraction
    ``c`` as an argument: traced (one trace of ``rates`` serves every stage), or static with
    ``static_c`` for a ``rates`` that needs its value (RK4's two stages at c = 1/2 share one
    trace). So the dynamics is traced and lowered once, not once per stage; XLA inlines the
    calls, and the compiled step and its results are those of the stages written out.
    Compiling a 1000-step simulate gradient takes ~20-30% less. Outside a trace (an eager
    ``step``) the stages are called as they are: a new inner jit would compile each call.

    Args:
        rates: ``rates(y, n, c) -> (dy/dt, aux)``, the right-hand side at the stage time
            fraction ``c`` of step ``n``.
        y: the state, a pytree.
        n: the step's index (passed to ``rates`` as it is).
        dt: step [s].
        integrator: 'rk4', 'heun' or 'euler' (a key of `TABLEAU`).
        static_c: pass ``c`` to ``rates`` as a Python float (a static argument of its jit).

    Returns:
        ``(y_next, aux0)``: the state after the step and the aux of the first stage.
    """
    cs, bs = TABLEAU[integrator]
    if not is_traced(y):
        stage, at = rates, lambda c: c
    elif static_c:
        stage, at = jax.jit(rates, static_argnums=2), lambda c: c
    else:
        dtype = jax.tree.leaves(y)[0].dtype
        stage, at = jax.jit(rates), lambda c: jnp.asarray(c, dtype)
    k, aux0 = stage(y, n, at(cs[0]))
    acc = jax.tree.map(lambda ki: bs[0] * ki, k)
    for c, b in zip(cs[1:], bs[1:], strict=True):
        k, _ = stage(_axpy(c * dt, k, y), n, at(c))
        acc = _axpy(b, k, acc)
    return _axpy(dt, acc, y), aux0
