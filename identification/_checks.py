"""Checks of the logs that a fit cannot make up for: units, duplicates, overrides of metadata.

A fit of bad data would give a confident answer: a velocity field in rpm scales A, B, C by
~9.5 and the model still fits; an effort override contradicting the log's metadata (current
read as torque) scales them by the torque constant; the same log passed twice narrows every
interval by sqrt(2). So, before fitting:

* the velocity field is checked against the rate of the positions (``Log.rate_check``, computed
  by the reader): a disagreement is a ``DataError`` naming the factor;
* logs with the same content (``Log.digest``) are refused in a shared fit (a warning in fleet
  mode, where each log is fitted alone);
* an effort kind that contradicts the log's metadata marks the fit unreliable (the verdict
  says so, naming both).

The reader computes all three (``mecanum_jax.logs``: ``Log.rate_check``, ``Log.digest``,
``Log.meta_effort`` and its warnings on options contradicting the metadata); a log built in
memory (``synthetic_log``) carries none of them, and only its arrays are compared.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mecanum_jax import DataError
from mecanum_jax.logs import Log

CONFLICT = "contradicts the log's metadata"  # how the reader words an option against the metadata


@dataclasses.dataclass(frozen=True)
class LogCheck:
    """What the checks found.

    Attributes:
        warnings: messages for the user.
        unreliable: per log, why its estimates cannot be trusted (empty when nothing is wrong).
    """

    warnings: list[str]
    unreliable: list[list[str]]


def _same(a: Log, b: Log) -> bool:
    """Same wheel data: equal digests (the reader's), or equal arrays for logs built in memory."""
    if a.digest and b.digest:
        return a.digest == b.digest
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in
               ((a.t, b.t), (a.phi, b.phi), (a.dphi, b.dphi), (a.tau, b.tau)))


def check_logs(logs: list[Log], per_log: bool) -> LogCheck:
    """Run the checks of the module docstring.

    Raises:
        DataError: a velocity field that disagrees with the positions; the same content twice
            in a shared fit.
    """
    warnings: list[str] = []
    unreliable: list[list[str]] = []
    for j, lg in enumerate(logs):
        name = lg.source or "log"
        rc = lg.rate_check
        if rc is not None and not rc.consistent:
            raise DataError(f"{name}: {rc.message or 'the velocity field disagrees with the positions'}")
        first = next((o for o in logs[:j] if _same(o, lg)), None)
        if first is not None:
            text = (f"{name} holds the same data as {first.source or 'log'}: passing a log twice "
                    "would narrow every interval by sqrt(2)")
            if not per_log:
                raise DataError(text + "; pass each log once")
            warnings.append(text)
        why = [f"{name}: {w}" for w in lg.warnings if CONFLICT in w]
        meta = lg.meta_effort
        if (not any("effort" in w for w in why) and meta in ("torque", "current")
                and lg.effort_kind in ("torque", "current") and meta != lg.effort_kind):
            why.append(f"{name}: the effort was read as {lg.effort_kind} but the log's metadata "
                       f"says {meta}")
        if any("effort" in w for w in why):
            why.append("A, B, C and N f scale with the effort: with its unit wrong they are off "
                       "by that factor (a torque constant)")
        unreliable.append(why)
    return LogCheck(warnings, unreliable)
