"""The optimiser: L-BFGS on exact gradients with continuation over harmonics, limits made exact.

1. Starts: ``starts`` draws ``u ~ N(0, 1)`` of the first ``LEVELS[0]`` harmonics (the path
   family's O(1) coordinates) from ``numpy``'s generator seeded with ``seed``, each scaled
   (`scale_to_limits`) to ``START_FRACTION`` of its first active limit.
2. Each start runs ``FIRST_STEPS x steps`` L-BFGS iterations (optax, zoom line search; each
   later family ``LATER_STEPS x steps``: the continuation, not the starts, finds the fast plans
   that use the acceleration limit) on criterion + limit
   penalty (``_problem.loss``, on the optimisation grid), gradients by reverse-mode AD through
   the sensitivities of the fit's simulation, in one compiled loop (``_problem.lbfgs``); the last
   iterate is put on the rest planes and scaled until a limit is active at some sample of the
   log-rate grid and none exceeded (`scale_to_limits`, up or down), and judged by the
   caller's criterion (the full prediction).
3. Continuation over harmonics (`levels`: ``LEVELS[0]``, then 12, 24, 48, ... below the
   family's K, then K): the best plan so far, padded with zeros, starts the next family, which
   contains it, so what the next level finds is judged beside what it started from. Every
   level's plan is a candidate, and the caller keeps the best; since a family's levels are the
   smaller families' levels plus its own, and every family up to the width is computed by the
   same programs (``_problem``), a design with more harmonics considers every plan a design with
   fewer would, and its criterion is never worse.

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

from ._problem import Data, Static, lbfgs, scaled_max_usage

GRID = 8  # factors evaluated per plan and call
ROUNDS = 3  # refinement rounds inside the bracket
FINAL_SPAN = 0.02  # the full grid's factor is looked for within 2% below the coarse grid's
BRACKET_TRIES = 40  # geometric grids tried (each moves the bracket by a factor of 4)
START_FRACTION = 0.9  # random starts begin at this fraction of their largest feasible scale
LEVELS = (4, 12)  # the continuation's first families; then doubling (`levels`)
FIRST_STEPS = 0.5  # the starts' iterations on the first family, a fraction of ``steps``
LATER_STEPS = 1.5  # the continuation's iterations on each later family, a multiple of ``steps``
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


def levels(K: int) -> list[int]:
    """The continuation's families for ``K`` harmonics: ``LEVELS[0]``, then ``LEVELS[1]`` doubled
    and doubled again, each below ``K``, then ``K`` (``[K]`` for ``K <= LEVELS[0]``)."""
    out, k = [], LEVELS[0]
    while k < K:
        out.append(k)
        k = LEVELS[1] if k == LEVELS[0] else 2 * k
    return out + [K]


def on_rest_planes(u: np.ndarray, d: Data) -> np.ndarray:
    """The coordinates (3, 2, K) of the same path whose coefficients are on the rest planes
    (``_path.project``): padded with zeros, they give the same path in a larger family."""
    K = u.shape[-1]
    scale = np.asarray(d.scale)[:, :K]
    k = np.arange(1, K + 1, dtype=np.float64)
    out = []
    for x, c in ((scale * u[:, 0], k**2), (scale * u[:, 1], k)):  # _path.project, in NumPy (any K)
        out.append((x - (x @ c)[:, None] * c / (c @ c)) / scale)
    return np.stack(out, axis=1)


def pad(u: np.ndarray, K: int) -> np.ndarray:
    """``u`` (3, 2, k) padded with zeros to (3, 2, K)."""
    return np.pad(u, [(0, 0), (0, 0), (0, K - u.shape[-1])])


def _polish(u, d: Data, st: Static, steps: int) -> np.ndarray:
    """L-BFGS from ``u``, then on the rest planes and scaled to the limits on every sample."""
    u = on_rest_planes(lbfgs(u, d, st, steps)[0], d)
    return u * scale_to_limits(u[None], d, st)[0]


def optimize(u0: np.ndarray, K: int, d: Data, st: Static, steps: int, judge) -> list:
    """The candidates of a design (module docstring).

    Args:
        u0: (B, 3, 2, k) the starts, ``k = levels(K)[0]`` harmonics.
        K: the family's harmonics.
        d: the problem's traced part.
        st: its static part.
        steps: L-BFGS iterations (``FIRST_STEPS x steps`` per start on the first family,
            ``LATER_STEPS x steps`` on each later one).
        judge: coordinates (3, 2, k) -> the criterion (minimised) of the plan they give.

    Returns:
        ``[(criterion, u (3, 2, K), start, harmonics)]``, one per start at the first level, then one
        per further level (the best start's continuation); every plan keeps every limit at every
        sample of the log-rate grid.
    """
    lv = levels(K)
    out = []
    first, later = max(1, round(FIRST_STEPS * steps)), round(LATER_STEPS * steps)
    if steps == 0:
        first = later = 0
    for i, u in enumerate(np.asarray(u0)):
        v = _polish(u, d, st, first)
        out.append((float(judge(v)), v, i, lv[0]))
    crit, chain, start, _ = min(out, key=lambda c: c[0])
    for k in lv[1:]:
        v = _polish(pad(chain, k), d, st, later)
        c = float(judge(v))
        out.append((c, v, start, k))
        if c < crit:
            crit, chain = c, v
    return [(c, pad(v, K), i, k) for c, v, i, k in out]
