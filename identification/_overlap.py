"""Held-out logs that are part of a training log: shared samples, the same stretch of time.

Equal digests catch only a copy of a whole training log. A held-out log cut from a training log
(its first 10 s, a stretch of the middle) shares the training log's samples bit for bit; one
read again with other options (another clock, ``resample``) or re-recorded from the same run
covers the same stretch of the robot's time with the same wheel rates. Both are refused:

* shared samples: the wheel-rate rows of the held-out log are looked up among the training
  log's (a 64-bit hash per row); an offset that makes at least ``MIN_SHARED`` rows equal is a
  shared stretch;
* the same time: where both logs carry a clock (``Log.start_ns``, the epoch time of their first
  sample; in-memory logs count from 0) and their spans overlap by more than two samples, the
  held-out wheel rates are interpolated onto the training log's samples of the overlap, and
  an RMS difference under ``AGREE_REL`` of the training rates' RMS there (``AGREE_REL_OTHER``
  for a log of another file: another robot of a fleet may drive the same plan at the same time)
  says it is the same recording (two different runs at the same clock, such as two simulations
  from t = 0, differ by about the signal itself).

The horizons of [`FitResult.validate`][identification.FitResult.validate] are checked here too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mecanum_jax import DataError, OptionError

MIN_SHARED = 10  # equal wheel-rate rows at one offset: a shared stretch of samples
AGREE_REL = 0.2  # RMS rate difference over the time overlap / RMS rate: the same recording
AGREE_REL_OTHER = 0.02  # ... for a log of another file (another robot may drive the same plan)
_ANCHORS = 64  # held-out rows looked up in the training log
_MIX = np.array([0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0x27D4EB2F165667C5],
                dtype=np.uint64)


def row_hashes(a: np.ndarray) -> np.ndarray:
    """(T,) 64-bit hashes of the rows of a (T, 4) float array (equal rows, equal hashes)."""
    bits = np.ascontiguousarray(a, np.float64).view(np.uint64).reshape(len(a), -1)
    with np.errstate(over="ignore"):
        return np.bitwise_xor.reduce(bits * _MIX[: bits.shape[1]], axis=1)


def shared_samples(held: np.ndarray, train: np.ndarray) -> tuple[int, int, int] | None:
    """The longest-shared offset of two (T, 4) wheel-rate arrays.

    Returns:
        ``(n, i0, j0)``: ``n`` equal rows with the held-out row ``i0 + k`` equal to the training
        row ``j0 + k`` over their overlap, or None when no offset makes ``MIN_SHARED`` equal.
    """
    if len(held) < MIN_SHARED or len(train) < MIN_SHARED:
        return None
    hh, ht = row_hashes(held), row_hashes(train)
    moving = np.flatnonzero(np.any(np.asarray(held) != 0, axis=1) & np.all(np.isfinite(held), axis=1))
    if moving.size == 0:
        return None
    anchors = moving[np.linspace(0, moving.size - 1, min(_ANCHORS, moving.size)).astype(int)]
    order = np.argsort(ht, kind="stable")
    pos = np.searchsorted(ht[order], hh[anchors])
    found = (pos < len(ht)) & (ht[order][np.minimum(pos, len(ht) - 1)] == hh[anchors])
    best = None
    for off in {int(order[p]) - int(i) for p, i in zip(pos[found], anchors[found], strict=True)}:
        i0, j0 = max(0, -off), max(0, off)
        n = min(len(held) - i0, len(train) - j0)
        k = int(np.sum(hh[i0:i0 + n] == ht[j0:j0 + n]))
        if k >= MIN_SHARED and (best is None or k > best[0]):
            best = (k, i0, j0)
    return best


def same_time(held_t: np.ndarray, held_dphi: np.ndarray, train_t: np.ndarray,
              train_dphi: np.ndarray, offset_s: float, dt: float,
              agree: float = AGREE_REL) -> tuple[float, float] | None:
    """The stretch of the training log's time that the held-out log covers with the same rates.

    Args:
        held_t, held_dphi: the held-out log's times [s from its start] and wheel rates [rad/s].
        train_t, train_dphi: the training log's.
        offset_s: the held-out log's start on the training log's clock [s].
        dt: the training log's sample period [s].
        agree: the RMS rate difference, relative to the training rates' RMS, under which the
            rates agree [1].

    Returns:
        ``(start, end)`` [s of the training log] when they overlap by more than two samples with
        wheel rates that agree (see the module docstring), else None.
    """
    a, b = max(train_t[0], held_t[0] + offset_s), min(train_t[-1], held_t[-1] + offset_s)
    if not b - a > 2 * dt:
        return None
    sel = (train_t >= a) & (train_t <= b)
    ref = np.asarray(train_dphi, float)[sel]
    other = np.stack([np.interp(train_t[sel], held_t + offset_s, held_dphi[:, w]) for w in range(4)], axis=1)
    ok = np.all(np.isfinite(ref), axis=1) & np.all(np.isfinite(other), axis=1)
    if not np.any(ok):
        return None
    scale = float(np.sqrt(np.mean(ref[ok] ** 2)))
    diff = float(np.sqrt(np.mean((ref[ok] - other[ok]) ** 2)))
    if scale > 0 and diff < agree * scale:
        return float(a), float(b)
    return None


def overlap_message(name: str, t, dphi, start_ns: int, train) -> str | None:
    """Why a held-out log is part of the training log ``train`` (None when it is not).

    Args:
        name: the held-out log's name. t, dphi: its times [s] and wheel rates [rad/s].
        start_ns: its clock at ``t = 0`` [ns] (0 for an in-memory log).
        train: the training log's ``_context.LogIdentity`` (its ``t``, ``dphi``, ``start_ns``,
            ``dt``; skipped when it holds no samples).
    """
    if train.t is None or train.dphi is None or t is None or dphi is None:
        return None
    s = shared_samples(dphi, train.dphi)
    if s is not None:
        n, i0, j0 = s
        return (f"{name}: shares {n} samples with the training log {train.name} (its samples from "
                f"{i0} are that log's from {j0}, {n * train.dt:.3g} s): validate on a log the fit has not seen")
    off = (int(start_ns) - int(train.start_ns)) * 1e-9
    agree = AGREE_REL if name == train.name else AGREE_REL_OTHER
    span = same_time(np.asarray(t, float), np.asarray(dphi, float), np.asarray(train.t, float),
                     np.asarray(train.dphi, float), off, train.dt, agree)
    if span is not None:
        return (f"{name}: covers {span[0]:.3g}-{span[1]:.3g} s of the training log {train.name} with the same "
                "wheel rates (the same recording): validate on a log the fit has not seen")
    return None


def checked_horizons(horizons) -> list[float]:
    """The validation horizons [s], sorted and distinct.

    Args:
        horizons: a sequence of window lengths [s] (a single number is refused: pass ``(5.0,)``).

    Raises:
        OptionError: not a sequence of positive, finite numbers.
    """
    if isinstance(horizons, (str, bytes)) or not isinstance(horizons, Sequence | np.ndarray):
        raise OptionError("horizons", horizons, "must be a sequence of window lengths in seconds, "
                          "e.g. (1.0, 5.0), or (5.0,) for one")
    hs = []
    for h in horizons:
        if isinstance(h, bool) or not isinstance(h, int | float | np.integer | np.floating):
            raise OptionError("horizons", list(horizons), f"must be numbers of seconds ({h!r} is not)")
        hs.append(float(h))
    if not hs or not all(math.isfinite(h) and h > 0 for h in hs):
        raise OptionError("horizons", list(horizons), "must be positive numbers of seconds")
    return sorted(set(hs))


def check_distinct(names: Sequence[str], digests: Sequence[str]) -> None:
    """Refuse a held-out log given twice (equal content).

    Args:
        names: the held-out logs' names. digests: their content digests.

    Raises:
        DataError: two of them hold the same data (the message names both).
    """
    seen: dict[str, str] = {}
    for name, d in zip(names, digests, strict=True):
        if d in seen:
            raise DataError(f"{name}: holds the same data as the held-out log {seen[d]}: give each "
                            "held-out log once")
        seen[d] = name
