"""The optimiser: several random starts, Adam (optax) on exact gradients, limits made exact.

1. Starts: ``u ~ N(0, 1)`` (the path family's O(1) coordinates) from ``numpy``'s generator
   seeded with ``seed``, each scaled (:func:`scale_to_limits`) to 90% of its first active limit.
2. All starts run together (vmapped) for ``steps`` Adam steps on criterion + limit penalty
   (``_problem.loss``), gradients by reverse-mode AD through the sensitivities of the fit's
   simulation. The best iterate of each start that keeps every limit is kept.
3. Each start's result is shrunk until no limit is exceeded at any sample (the penalty keeps it
   near, not inside), and the best criterion wins.

:func:`scale_to_limits` is also the baseline's "scaled until one limit is active": the path is
linear in ``u``, so scaling ``u`` scales the pose excursion; the largest scale keeping every
limit is found by bisection (usage grows with the scale; the bisection assumes no more).
"""

from __future__ import annotations

import numpy as np

from ._problem import Data, Static, batched_loss_and_grad, batched_max_usage

BISECTION_STEPS = 30
START_FRACTION = 0.9  # random starts begin at this fraction of their largest feasible scale


def scale_to_limits(us: np.ndarray, d: Data, st: Static, *, grow: bool = True) -> np.ndarray:
    """The largest factors ``c`` (B,) with every limit kept by ``c u`` at every sample.

    Args:
        us: (B, 3, 2, K) coordinates. d, st: the problem.
        grow: look for factors above 1 too (else only shrink: ``c <= 1``).
    """
    B = us.shape[0]

    def ok(c):
        m = np.asarray(batched_max_usage(us * c[:, None, None, None], d, st))
        return np.all(m <= 1.0, axis=1)

    lo = np.zeros(B)
    hi = np.ones(B)
    if grow:
        for _ in range(30):
            good = ok(hi)
            if not np.any(good):
                break
            lo = np.where(good, hi, lo)
            hi = np.where(good, 2.0 * hi, hi)
    good = ok(hi)
    lo = np.where(good, hi, lo)
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    return lo


def optimize(u0: np.ndarray, d: Data, st: Static, steps: int, learning_rate: float):
    """Adam from every start in ``u0`` (B, 3, 2, K); returns the feasible results and their
    criteria ``(us (B, ...), crit (B,), history (steps, B))``."""
    import optax

    opt = optax.adam(learning_rate)
    u = np.asarray(u0)
    state = opt.init(u)
    best_u = u.copy()
    best_c = np.full(u.shape[0], np.inf)
    history = []
    for _ in range(steps):
        val, crit, peak, g = (np.asarray(a) for a in batched_loss_and_grad(u, d, st))
        history.append(val)
        feasible = np.all(peak <= 1.0, axis=1)
        better = feasible & (crit < best_c)
        best_u[better], best_c[better] = u[better], crit[better]
        g = np.where(np.isfinite(g), g, 0.0)
        upd, state = opt.update(g, state, u)
        u = np.asarray(optax.apply_updates(u, upd))
    # the last iterate, shrunk inside the limits, competes with the best feasible one
    c = scale_to_limits(u, d, st, grow=False)
    last = u * c[:, None, None, None]
    last_c = np.asarray(batched_loss_and_grad(last, d, st)[1])
    take = last_c < best_c
    best_u[take], best_c[take] = last[take], last_c[take]
    return best_u, best_c, np.array(history)
