"""The optimiser: several random starts, Adam (optax) on exact gradients, limits made exact.

1. Starts: ``u ~ N(0, 1)`` (the path family's O(1) coordinates) from ``numpy``'s generator
   seeded with ``seed``, each scaled (`scale_to_limits`) to 90% of its first active limit.
2. All starts run together for ``steps`` Adam steps on criterion + limit penalty
   (``_problem.loss``, on the optimisation grid), gradients by reverse-mode AD through the
   sensitivities of the fit's simulation, in one compiled loop (``_problem.adam``). The best
   iterate of each start that keeps every limit is kept, beside its last iterate.
3. Each of those is shrunk until no limit is exceeded at any sample of the log-rate grid (the
   penalty keeps it near, not inside), and the caller picks the best by the full prediction.

`scale_to_limits` is also the baseline's "scaled until one limit is active": the path is
linear in ``u``, so scaling ``u`` scales the pose excursion; the largest scale keeping every
limit is found on a grid of ``GRID`` factors at a time (one compiled call per plan and round):
a geometric grid about 1, or else about the linear estimate ``c / usage(c u)``, brackets it
(moved by factors of 4 until it does), then ``ROUNDS``
rounds of ``GRID`` evenly spaced factors inside the bracket narrow it to a relative width of
about ``0.2 / (GRID + 1)^ROUNDS``. That search runs on the optimisation grid (every ``q``-th
sample, ``_problem``), whose samples are some of the log's, so the full grid's factor is at
most the one found; ``GRID`` factors down to ``FINAL_SPAN`` below it and one round between the
kept and the next are then evaluated on every sample (a full search below, if none kept the
limits). The result is always a factor that was evaluated on every sample and kept every
limit; usage is assumed to grow with the scale (as a bisection assumes).
"""

from __future__ import annotations

import numpy as np

from ._problem import Data, Static, adam, scaled_max_usage

GRID = 8  # factors evaluated per plan and call
ROUNDS = 3  # refinement rounds inside the bracket
FINAL_SPAN = 0.02  # the full grid's factor is looked for within 2% below the coarse grid's
BRACKET_TRIES = 40  # geometric grids tried (each moves the bracket by a factor of 4)
START_FRACTION = 0.9  # random starts begin at this fraction of their largest feasible scale
_RATIOS = 2.0 ** ((np.arange(GRID) - GRID // 2) / 4.0)  # 2^-1 .. 2^0.75 about the estimate


def _ok(u, cs, d: Data, st: Static, q: int) -> np.ndarray:
    return np.all(np.asarray(scaled_max_usage(u, cs, d, st, q)) <= 1.0, axis=1)


def _largest_ok(u, d: Data, st: Static, grow: bool) -> float:
    """The largest factor keeping every limit at every sample for one plan (module docstring)."""
    c_q = _search(u, d, st, grow, st.q)
    if st.q == 1 or c_q == 0.0:
        return c_q
    # the optimisation grid's samples are some of the log's: the full grid's factor is at most
    # c_q; look just below it on every sample, then search below that if none keeps the limits
    cs = c_q * (1.0 - FINAL_SPAN * np.arange(GRID) / (GRID - 1))
    ok = _ok(u, cs, d, st, 1)
    if not ok.any():
        return _search(u, d, st, False, 1, top=cs[-1])
    i = int(np.argmax(ok))
    if i == 0:
        return float(cs[0])
    return _refine(u, d, st, 1, cs[i], cs[i - 1], 1)


def _refine(u, d: Data, st: Static, q: int, lo: float, hi: float, rounds: int) -> float:
    for _ in range(rounds):
        cs = lo + (hi - lo) * np.arange(1, GRID + 1) / (GRID + 1)
        ok = _ok(u, cs, d, st, q)
        first_bad = int(np.argmin(ok)) if not ok.all() else GRID
        if first_bad > 0:
            lo = cs[first_bad - 1]
        if first_bad < GRID:
            hi = cs[first_bad]
    return float(lo)


def _search(u, d: Data, st: Static, grow: bool, q: int, top: float = 1.0) -> float:
    """The largest factor keeping every limit on every ``q``-th sample (at most ``top`` unless
    ``grow``)."""
    centre = 1.0
    lo, hi = 0.0, None
    for i in range(BRACKET_TRIES):
        cs = centre * _RATIOS
        if not grow:
            cs = np.minimum(cs, top)
        m = np.asarray(scaled_max_usage(u, cs, d, st, q)).max(axis=1)
        ok = m <= 1.0
        if i == 0 and not (ok[0] and not ok.all()):
            # not bracketed about 1: about the linear estimate next (usage ~ factor)
            good = np.isfinite(m) & (m > 0)
            centre = float(np.median(cs[good] / m[good])) if good.any() else 1.0
            if not grow:
                centre = min(centre, top)
            if ok.all():
                lo = cs[-1]
                if not grow:
                    return float(top)
            continue
        if not ok[0]:  # every factor fails: look below
            hi, centre = cs[0], centre / 4.0
            continue
        first_bad = int(np.argmin(ok)) if not ok.all() else GRID
        lo = max(lo, cs[first_bad - 1])
        if first_bad < GRID:
            hi = cs[first_bad]
            break
        if not grow and cs[-1] >= top:
            return float(top)
        centre *= 4.0  # every factor keeps the limits: look above
        hi = None
    if hi is None or hi <= lo:
        return float(lo)
    return _refine(u, d, st, q, lo, hi, ROUNDS)


def scale_to_limits(us: np.ndarray, d: Data, st: Static, *, grow: bool = True) -> np.ndarray:
    """The largest factors ``c`` (B,) with every limit kept by ``c u`` at every sample.

    Args:
        us: (B, 3, 2, K) coordinates.
        d: the problem's traced part.
        st: its static part.
        grow: look for factors above 1 too (else only shrink: ``c <= 1``).

    Returns:
        The factors (B,), each one at which every limit was evaluated and kept.
    """
    return np.array([_largest_ok(np.asarray(u), d, st, grow) for u in us])


def optimize(u0: np.ndarray, d: Data, st: Static, steps: int, learning_rate: float):
    """Adam from every start in ``u0`` (B, 3, 2, K); returns the candidates (2B, 3, 2, K):
    each start's best iterate that kept the limits on the optimisation grid (its last if none
    did) and its last iterate, each shrunk inside every limit at every sample of the log-rate
    grid (the penalty leaves the last iterate near the limits, at times just outside)."""
    best_u, best_c, last = (np.asarray(a) for a in adam(u0, d, st, steps, learning_rate))
    best_u = np.where(np.isfinite(best_c)[:, None, None, None], best_u, last)
    cand = np.concatenate([best_u, last])
    c = scale_to_limits(cand, d, st, grow=False)
    return cand * c[:, None, None, None]
