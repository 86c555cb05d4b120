"""Fits that ran to an extreme: parameters driven to absurd values are not estimates.

A model that does not describe a log (the paper's model on a robot on the ground, or the other
way round) can drive a fitted parameter towards 0 or infinity: the solver's log coordinate runs
to hundreds (A = 2.5e-257, f = 1.1e+251) and the value's sensitivities underflow to 0, which
makes a naive interval look sharp. Such a value is a symptom, not a measurement: every quantity
that depends on a parameter more than ``EXTREME_FACTOR`` from its starting value (or that is
not finite, or whose derivatives are not) is reported as not identified, with the reason, and
without a value in the JSON.
"""

from __future__ import annotations

import math

import numpy as np

EXTREME_FACTOR = 1e6  # a fitted parameter this far from its starting value ran to an extreme
_EXTREME_LOG = math.log(EXTREME_FACTOR)
_FLOAT_LOG = 700.0  # |log value| above this: at the edge of float64 (1e+-304)
_DEPENDS = 1e-3  # |d log q / d z| above this: the quantity depends on the coordinate


def extreme_coordinates(z, names, is_log) -> dict[str, float]:
    """The positive parameters whose fit coordinate ran to an extreme.

    Args:
        z: the fit coordinates (log of value over starting value for positive parameters).
        names: the free parameters' names, in the order of ``z``.
        is_log: per name, whether it is fitted in log coordinates.

    Returns:
        Name -> log10 of the value over its starting value, for those beyond ``EXTREME_FACTOR``
        (or not finite).
    """
    z = np.asarray(z, float)
    return {n: float(zi / math.log(10.0)) for n, zi, lg in zip(names, z, is_log, strict=True)
            if lg and not (abs(zi) <= _EXTREME_LOG)}


def extreme_quantities(qnames, qv, Jq, z, names, is_log, positive) -> dict[str, str]:
    """The reported quantities that are no estimate, with the reason.

    Args:
        qnames: the reported quantities.
        qv: their values in the fit's coordinates (log for the positive ones).
        Jq: (Q, P) their derivatives with respect to ``z``, before non-finite entries are zeroed.
        z: the fit coordinates. names, is_log: as `extreme_coordinates`.
        positive: name -> whether the quantity is positive (reported in log coordinates).

    Returns:
        Quantity -> why it is not identified, for the quantities that depend on an extreme
        coordinate, or whose value or derivatives are not finite.
    """
    ext = extreme_coordinates(z, names, is_log)
    idx = [names.index(n) for n in ext]
    Jq = np.asarray(Jq, float)
    qv = np.asarray(qv, float)
    out = {}
    for i, q in enumerate(qnames):
        row = Jq[i]
        on = [names[j] for j in idx if not abs(row[j]) <= _DEPENDS or names[j] == q]
        if on:
            out[q] = "the fit ran to an extreme: " + ", ".join(
                f"{n} at 1e{ext[n]:+.0f} x its starting value" for n in on)
        elif not np.isfinite(qv[i]) or (positive(q) and abs(qv[i]) > _FLOAT_LOG):
            out[q] = "the fit ran to an extreme: its value is not finite"
        elif not np.all(np.isfinite(row)):
            out[q] = "the fit ran to an extreme: its sensitivity to the data is not finite"
    return out


def extreme_warning(z, names, is_log, model: str, others=()) -> str | None:
    """The warning of a fit that ran to an extreme (None when none did).

    Args:
        z, names, is_log: as `extreme_coordinates`.
        model: the model fitted.
        others: the other models the user could fit.
    """
    ext = extreme_coordinates(z, names, is_log)
    if not ext:
        return None
    what = ", ".join(f"{n} to 1e{e:+.0f} x its starting value" for n, e in ext.items())
    hint = f"; try --model {' or '.join(others)}" if others else ""
    return (f"the fit ran to an extreme ({what}): the {model!r} model does not describe this log "
            f"with physical values, and those quantities are reported as not identified{hint}")


def not_determined(rel_std: float, limit: float) -> str:
    """The reason of a quantity the log does not determine (its JSON ``reason``).

    Args:
        rel_std: its relative standard deviation [1] (inf where undetermined).
        limit: the identifiability threshold [1].
    """
    size = f"{rel_std:.2g}" if math.isfinite(rel_std) else "unbounded"
    return (f"not determined by the log (relative std {size}, above {limit:g}): the value is where "
            "the fit held it, not an estimate")
