"""What the reader takes from a log's metadata records (``robot``, ``simulation``).

The records of every file are merged by name (a later file's keys win). ``robot`` gives the
geometry (R, r, sx, sy [m]), the mass and what the effort field holds; ``simulation`` gives the
true parameters of a simulated log and ``hold``, how its effort acted between samples.
"""

from __future__ import annotations

import numpy as np


def merged_metadata(files) -> dict[str, dict[str, str]]:
    """Record name -> its keys and values, over every file of the log in order."""
    metadata = {}
    for f in files:
        for name, rec in f.metadata:
            metadata.setdefault(name, {}).update(rec)
    return metadata


def hold_of(md) -> str | None:
    """The simulation's hold, 'zoh' or 'linear', or None when unknown."""
    h = md.get("simulation", {}).get("hold")
    return h if h in ("zoh", "linear") else None


def float_of(md, key, rec="robot") -> float | None:
    """``md[rec][key]`` as a float, or None when absent or not a number."""
    try:
        return float(md[rec][key])
    except (KeyError, ValueError):
        return None


def geometry_of(md) -> dict[str, float] | None:
    """R, r, sx, sy [m] of the ``robot`` record, or None when one is missing."""
    g = {k: float_of(md, k) for k in ("R", "r", "sx", "sy")}
    return None if any(v is None for v in g.values()) else g


def truth_of(md) -> dict | None:
    """The ``simulation`` record: numbers as floats (comma lists as arrays, e.g. a per-wheel
    f), 'None' as None, other text as is."""
    sim = md.get("simulation")
    if not sim:
        return None
    out = {}
    for k, v in sim.items():
        if v == "None":
            out[k] = None
            continue
        try:
            vals = [float(x) for x in v.split(",")]
            out[k] = vals[0] if len(vals) == 1 else np.array(vals)
        except ValueError:
            out[k] = v
    return out
