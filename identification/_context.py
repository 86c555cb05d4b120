"""What a fit keeps of itself for [`FitResult.validate`][identification.FitResult.validate]: the fit's settings and its
logs.

The fit (``_fit``) builds these records, the result (``_result``) holds them, and the held-out
checks (``_held_out``) and the validation (``_validate``) read them.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence

import numpy as np

from mecanum_jax.logs import Log

from ._params import GEOMETRY_KEYS


@dataclasses.dataclass(frozen=True)
class LogIdentity:
    """What a held-out log is compared against: one training log, summarised.

    Attributes:
        name: its source.
        digest: the reader's content hash ('' for logs built in memory).
        content: SHA-256 of its sample period and wheel arrays (any log).
        geometry: as recorded.
        mass: as recorded [kg].
        effort_kind: 'torque' or 'current'.
        start_ns: its clock at its first sample [ns] (0 for a log built in memory).
        dt: its sample period [s].
        t: its times [s from its first sample] (for ``_overlap``), or None.
        dphi: its wheel rates [rad/s] (for ``_overlap``), or None.
    """

    name: str
    digest: str
    content: str
    geometry: dict[str, float]
    mass: float | None
    effort_kind: str
    start_ns: int = 0
    dt: float = 0.0
    t: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)
    dphi: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)

    @classmethod
    def of(cls, log: Log) -> LogIdentity:
        return cls(log.source or "log", log.digest or "", content_digest(log),
                   {k: float(v) for k, v in (log.geometry or {}).items() if k in GEOMETRY_KEYS},
                   None if log.mass is None else float(log.mass), log.effort_kind,
                   int(log.start_ns or 0), float(log.dt), np.asarray(log.t), np.asarray(log.dphi))


@dataclasses.dataclass(frozen=True)
class FitContext:
    """What [`FitResult.validate`][identification.FitResult.validate] needs of the fit (kept on the result, not in the
    JSON).

    Attributes:
        model: as fitted.
        sharpness: as fitted.
        n_sub: RK4 substeps per sample at ``dt``.
        dt: the fit's sample period [s].
        g: gravity [m/s^2].
        geometry: R, r, sx, sy [m] fitted with.
        override: geometry given to the fit (``geometry=``), applied to held-out logs too.
        values: identified values of every parameter (free and fixed).
        nominal: the nominal robot's (the fit's prior centre, the paper's robot unless ``init``
            says otherwise, with the known values ``mass`` and ``fix``).
        mass: the known mass [kg], if given.
        training: the fitted logs (`LogIdentity`).
    """

    model: str
    sharpness: float
    n_sub: int
    dt: float
    g: float
    geometry: dict[str, float]
    override: dict[str, float] | None
    values: dict[str, float]
    nominal: dict[str, float]
    mass: float | None
    training: tuple[LogIdentity, ...]


def content_digest(log: Log) -> str:
    """SHA-256 (hex) of a log's sample period and wheel arrays (t, phi, dphi, tau)."""
    h = hashlib.sha256(np.float64(log.dt).tobytes())
    for a in (log.t, log.phi, log.dphi, log.tau):
        if a is not None:
            h.update(np.ascontiguousarray(a, np.float64).tobytes())
    return h.hexdigest()


def resolve_mass(mass, logs: Sequence[Log]) -> float | None:
    """The known mass of a fit's ``mass=`` argument [kg] (None when not given)."""
    if mass is None:
        return None
    if mass == "metadata":
        ms = [lg.mass for lg in logs if lg.mass is not None]
        return float(np.mean(ms)) if ms else None
    return float(mass)
