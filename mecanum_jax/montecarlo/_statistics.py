"""Statistics of a study over its robots: quantiles with bootstrap errors, counts per status.

A status is a flag per robot, not an exclusion: robots that reached the torque limit (``LIMIT``)
are counted with the ``OK`` ones (a torque limit is a regime the study asks about). Only draws
whose outcome is meaningless are left out: ``DIVERGED`` (a non-finite state or a runaway wheel)
and ``INVALID`` (a non-positive parameter drawn).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

# per-robot status codes
OK = 0
"""Status of a robot whose run completed within the limits."""
DIVERGED = 1
"""Status of a robot whose state became non-finite or whose wheel rate ran away (left out of the statistics)."""
LIMIT = 2
"""Status of a robot whose peak torque reached the controller's ``tau_max`` (counted in the statistics)."""
INVALID = 3
"""Status of a robot that drew a non-positive parameter (left out of the statistics)."""
STATUS_NAMES = {OK: "ok", DIVERGED: "diverged", LIMIT: "torque_limit", INVALID: "invalid_params"}
"""The status codes' names, as the summary and ``summary.json`` print them."""
EXCLUDED = (DIVERGED, INVALID)  # left out of the statistics
QUANTILES = (0.05, 0.5, 0.95, 0.99)


def quantiles(x, qs: Sequence[float] = QUANTILES, n_boot: int = 200, seed: int = 0) -> dict:
    """Quantiles of the finite values of x, each with a bootstrap standard error.

    Args:
        x: (n,) values of one outcome, in its unit.
        qs: the quantile levels in [0, 1].
        n_boot: bootstrap resamples for the standard errors.
        seed: seed of the resampling.

    Returns:
        ``{"n": count, "mean": m, "q05": [value, stderr], ...}`` (NaN when x has no finite value).
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    out: dict[str, Any] = {"n": int(x.size), "mean": float(np.mean(x)) if x.size else math.nan}
    if x.size == 0:
        return out | {f"q{round(100 * q):02d}": [math.nan, math.nan] for q in qs}
    rng = np.random.default_rng(seed)
    boots = np.empty((n_boot, len(qs)))
    for i in range(n_boot):
        boots[i] = np.quantile(x[rng.integers(0, x.size, x.size)], qs)
    for j, q in enumerate(qs):
        out[f"q{round(100 * q):02d}"] = [float(np.quantile(x, q)), float(np.std(boots[:, j], ddof=1))]
    return out


def summarise(robots: dict, names: Sequence[str], n_boot: int = 200) -> dict:
    """Quantiles of each outcome over every robot that neither diverged nor had invalid draws.

    Args:
        robots: ``{name: (N,) array}`` per robot, with ``status`` (see
            [`STATUS_NAMES`][mecanum_jax.montecarlo.STATUS_NAMES]).
        names: the outcomes to summarise (keys of ``robots``).
        n_boot: bootstrap resamples for the standard errors.

    Returns:
        ``{outcome: quantiles(...) | {"n_by_status": {status: n}}, ...,
        "status_counts": {status: n}, "excluded": {status: n}}`` (``excluded``: the robots
        left out, by status; ``status_counts``: every robot).
    """
    status = np.asarray(robots["status"])
    used = ~np.isin(status, EXCLUDED)
    out = {}
    for n in names:
        x = np.asarray(robots[n], dtype=float)
        q = quantiles(x[used], n_boot=n_boot)
        finite = np.isfinite(x) & used
        q["n_by_status"] = {STATUS_NAMES.get(int(s), str(int(s))): int(np.sum(finite & (status == s)))
                            for s in np.unique(status[used])}
        out[n] = q
    out["status_counts"] = {STATUS_NAMES.get(int(s), str(int(s))): int(np.sum(status == s))
                            for s in np.unique(status)}
    out["excluded"] = {STATUS_NAMES[s]: int(np.sum(status == s)) for s in EXCLUDED if np.any(status == s)}
    return out


def no_valid_robot(summary: dict) -> str:
    """One line when no robot could enter the statistics, else ``""``.

    Args:
        summary: a [`summarise`][mecanum_jax.montecarlo.summarise] result.

    Returns:
        The line (naming how many robots diverged or drew invalid parameters), or ``""``.
    """
    counts = summary.get("status_counts", {})
    excluded = summary.get("excluded", {})
    if sum(counts.values()) and sum(excluded.values()) == sum(counts.values()):
        why = ", ".join(f"{k}: {v}" for k, v in excluded.items())
        return f"no valid robot: all {sum(counts.values())} robots were left out ({why})"
    return ""
