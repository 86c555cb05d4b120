"""Which held-out logs can validate a fit: not a training log, the same robot, the same effort.

A held-out log is compared with the training logs' summaries (``_context.LogIdentity``): equal
content is refused, and so is a part of a training log (shared samples, the same stretch of
time: ``_overlap``), a held-out log given twice, and a recorded geometry, a recorded mass or an
effort kind that differs from the training logs' (or, where they record none, from what the
fit was given).
"""

from __future__ import annotations

from collections.abc import Sequence

from mecanum_jax import DataError
from mecanum_jax.logs import Log

from ._context import LogIdentity, content_digest, resolve_mass
from ._inputs import as_logs
from ._overlap import check_distinct, overlap_message
from ._params import GEOMETRY_KEYS

GEOMETRY_TOL = 1e-9  # m: as the fit's check of logs pooled in one fit
MASS_RTOL = 1e-6  # relative: masses recorded in metadata as decimal text


def check_held_out(held_out: Log | Sequence[Log], training: Log | Sequence[Log], *,
                   geometry: dict[str, float] | None = None, mass: float | str | None = None) -> None:
    """Refuse held-out logs that cannot validate a fit of ``training``.

    Args:
        held_out: the logs to validate on (logs or paths, as [`fit`][identification.fit] takes them).
        training: the logs fitted (or to be fitted).
        geometry: the geometry given to the fit [m] (``fit(geometry=...)``), if any.
        mass: the known mass given to the fit [kg] or 'metadata', if any.

    Raises:
        TypeError: ``held_out`` or ``training`` is neither logs nor paths.
        DataError: a held-out log with the same content as a training log (equal digests), one
            that shares samples or a stretch of time with a training log (``_overlap``), one
            given twice, or one whose recorded geometry, recorded mass or effort kind differs
            from the training logs' (the message names both logs and the value).
    """
    held_out = as_logs(held_out, "held_out")
    training = as_logs(training, "training")
    ids = tuple(LogIdentity.of(lg) for lg in training)
    check_distinct([lg.source or "log" for lg in held_out], [content_digest(lg) for lg in held_out])
    for lg in held_out:
        check_against(lg, ids, geometry, resolve_mass(mass, training))


def check_against(log: Log, training: Sequence[LogIdentity], fitted_geometry: dict | None,
                  known_mass: float | None) -> None:
    """Refuse one held-out ``log`` against the training logs' summaries
    ([`check_held_out`][identification.check_held_out]).

    Raises:
        DataError: as [`check_held_out`][identification.check_held_out].
    """
    me = LogIdentity.of(log)
    for t in training:
        same = (me.digest == t.digest) if (me.digest and t.digest) else (me.content == t.content)
        if same:
            raise DataError(f"{me.name}: holds the same data as the training log {t.name} (equal "
                            "digests): validate on a log the fit has not seen")
        part = overlap_message(me.name, me.t, me.dphi, me.start_ns, t)
        if part is not None:
            raise DataError(part)
    ref = next((t for t in training if set(t.geometry) >= set(GEOMETRY_KEYS)), None)
    if set(me.geometry) >= set(GEOMETRY_KEYS):
        against = ref.geometry if ref is not None else fitted_geometry
        for k in GEOMETRY_KEYS:
            if against is not None and k in against and abs(me.geometry[k] - against[k]) > GEOMETRY_TOL:
                who = f"the training log {ref.name}'s" if ref is not None else "the fit's"
                raise DataError(f"{me.name}: geometry {k}={me.geometry[k]:g} m differs from {who} "
                                f"{against[k]:g} m: validate on a log of the same robot")
    if me.mass is not None:
        tm = next((t for t in training if t.mass is not None), None)
        ref_mass, who = ((tm.mass, f"the training log {tm.name}'s") if tm is not None
                         else (known_mass, "the known mass"))
        if ref_mass is not None and abs(me.mass - ref_mass) > MASS_RTOL * abs(ref_mass):
            raise DataError(f"{me.name}: mass {me.mass:g} kg differs from {who} {ref_mass:g} kg: "
                            "validate on a log of the same robot")
    kinds = {t.effort_kind for t in training}
    if me.effort_kind not in kinds:
        raise DataError(f"{me.name}: effort is a {me.effort_kind} but the training logs' is a "
                        f"{'/'.join(sorted(kinds))}: read it with the same --effort")
