"""The baseline a design is judged against: non-optimised plans of the same family.

``n`` random coordinate sets ``u ~ N(0, 1)`` (the same harmonics, duration, start and limits as
the design), each scaled until one limit is active (``_optimize.scale_to_limits``), and the
median over them of each target's predicted relative standard deviation and 95% interval.
"""

from __future__ import annotations

import numpy as np

from ._optimize import scale_to_limits
from ._prediction import Prediction
from ._problem import jitted_signals


def baseline(rng_seed: int, n: int, K: int, d, st, predict) -> dict[str, Prediction]:
    """Median prediction of ``n`` seeded random plans scaled to their first active limit.

    Args:
        rng_seed: seeds ``numpy.random.default_rng``.
        n: number of plans.
        K: harmonics.
        d: the design problem's traced part (``_problem.Data``).
        st: its static part (``_problem.Static``).
        predict: signals -> {target: Prediction}.
    """
    rng = np.random.default_rng(rng_seed)
    us = rng.standard_normal((n, 3, 2, K))
    c = scale_to_limits(us, d, st)
    preds = []
    for i in range(n):
        _, sig = jitted_signals(us[i] * c[i], d, st)
        preds.append(predict(sig))
    out = {}
    for name in preds[0]:
        sd = np.array([p[name].rel_std for p in preds])
        lo = np.array([p[name].interval[0] for p in preds])
        hi = np.array([p[name].interval[1] for p in preds])
        out[name] = Prediction(preds[0][name].value, float(np.median(sd)),
                               [float(np.median(lo)), float(np.median(hi))])
    return out
