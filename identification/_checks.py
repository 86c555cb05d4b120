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

Until the reader attaches ``rate_check``, ``digest`` and ``meta_effort``, the small fallbacks
below stand in for them (used only where the attribute does not exist at all).
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

from mecanum_jax import DataError
from mecanum_jax.logs import Log

RATE_RTOL = 0.05  # fallback: a velocity field within 5% of the positions' rate is consistent


@dataclasses.dataclass(frozen=True)
class LogCheck:
    """What the checks found.

    Attributes:
        warnings: messages for the user.
        unreliable: per log, why its estimates cannot be trusted (empty when nothing is wrong).
    """

    warnings: list[str]
    unreliable: list[list[str]]


def _rate_check_fallback(log: Log):
    """Median ratio per wheel of the velocity field to the central-difference rate of the
    positions, on samples where the wheel moves; (ratio (4,), consistent, message)."""
    phi, dphi = np.asarray(log.phi, float), np.asarray(log.dphi, float)
    if phi.shape[0] < 5 or not np.all(np.isfinite(phi)):
        return None
    rate = np.gradient(phi, float(log.dt), axis=0)
    ratio = np.ones(4)
    for i in range(4):
        moving = np.abs(rate[:, i]) > 0.2 * np.sqrt(np.mean(rate[:, i] ** 2))
        if np.count_nonzero(moving) > 10:
            ratio[i] = float(np.median(dphi[moving, i] / rate[moving, i]))
    ok = bool(np.all(np.abs(ratio - 1.0) < RATE_RTOL))
    msg = "" if ok else (f"the velocity field is {np.round(ratio, 3).tolist()} x the rate of the "
                         "positions per wheel (another unit, e.g. rpm = 9.55 x rad/s?)")
    return ratio, ok, msg


def _digest_fallback(log: Log) -> str:
    h = hashlib.sha256()
    for a in (log.t, log.phi, log.dphi, log.tau):
        if a is not None:
            h.update(np.ascontiguousarray(np.asarray(a, float)).tobytes())
    return h.hexdigest()


def _meta_effort_fallback(log: Log) -> str | None:
    rec = (log.metadata or {}).get("robot")
    return rec.get("effort") if isinstance(rec, dict) else None


def _rate(log: Log) -> tuple[bool, str]:
    if hasattr(log, "rate_check"):
        rc = log.rate_check
        return (True, "") if rc is None else (bool(rc.consistent), rc.message)
    out = _rate_check_fallback(log)
    return (True, "") if out is None else out[1:]


def check_logs(logs: list[Log], per_log: bool) -> LogCheck:
    """Run the checks of the module docstring.

    Raises:
        DataError: a velocity field that disagrees with the positions; the same content twice
            in a shared fit.
    """
    warnings: list[str] = []
    unreliable: list[list[str]] = []
    seen: dict[str, str] = {}
    for lg in logs:
        name = lg.source or "log"
        ok, msg = _rate(lg)
        if not ok:
            raise DataError(f"{name}: {msg or 'the velocity field disagrees with the positions'}; "
                            "fix the velocity unit (or its scale) when reading the log")
        digest = getattr(lg, "digest", None) or _digest_fallback(lg)
        if digest in seen:
            text = (f"{name} holds the same data as {seen[digest]}: passing a log twice would "
                    "narrow every interval by sqrt(2)")
            if not per_log:
                raise DataError(text + "; pass each log once")
            warnings.append(text)
        seen.setdefault(digest, name)
        meta = getattr(lg, "meta_effort", None) if hasattr(lg, "meta_effort") else _meta_effort_fallback(lg)
        why = []
        if meta in ("torque", "current") and lg.effort_kind in ("torque", "current") and meta != lg.effort_kind:
            why.append(f"{name}: the effort was read as {lg.effort_kind} but the log's metadata "
                       f"says {meta}: A, B, C and N f are off by the unknown torque constant")
        unreliable.append(why)
    return LogCheck(warnings, unreliable)
