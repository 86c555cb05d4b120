"""Time base of a log: which clock, sanity checks, and the uniform grid the samples go on.

* Clock: ``header.stamp`` (when the driver sampled) after a sanity check (nanosec < 1e9,
  not all zero, strictly increasing), else the recorder's log time (strictly increasing).
* Grid: the period is the median spacing. Samples that sit on a grid ``t0 + k dt`` up to a
  small jitter are snapped to it (exact for our own logs); otherwise (``resample="linear"``,
  or jitter above 5% of the period) they are interpolated onto it. Missing grid points (dropped
  messages, NaN samples) shorter than ``max_gap`` are filled by interpolation (wheel angles and
  rates linearly, effort by the log's hold); longer gaps split the log into segments.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._errors import LogError
from .._nd import median

_SNAP_JITTER = 0.05  # RMS jitter, as a fraction of the period, up to which 'auto' snaps


def monotonic_problem(t_ns: np.ndarray, what: str) -> str:
    d = np.diff(t_ns)
    if np.any(d < 0):
        i = int(np.argmax(d < 0)) + 1
        return f"{what} goes backwards at message {i} ({(t_ns[i] - t_ns[i - 1]) * 1e-9:+.6g} s)"
    if np.any(d == 0):
        i = int(np.argmax(d == 0)) + 1
        n = int(np.sum(d == 0))
        return f"{what} repeats at message {i} ({n} duplicate timestamps)"
    return ""


def choose_clock(stamp_ns, stamp_bad, log_ns, clock, path, warnings) -> tuple[np.ndarray, str]:
    """The timestamps to use [ns] and the clock's name ('header' or 'log')."""
    header = stamp_bad or monotonic_problem(stamp_ns, "header.stamp")
    log = monotonic_problem(log_ns, "log time")
    if clock == "header" or (clock == "auto" and not header):
        if header:
            raise LogError(path, f"unusable timestamps: {header}")
        return stamp_ns, "header"
    if log:
        why = f"{header}; {log}" if clock == "auto" else log
        raise LogError(path, f"unusable timestamps: {why}")
    if clock == "auto":
        warnings.append(f"header.stamp rejected ({header}): using log time")
    return log_ns, "log"


@dataclasses.dataclass
class Segment:
    """One gap-free stretch on the uniform grid: ``t = t0 + dt * arange(n)`` [s from start]."""

    t0: float
    dt: float
    values: dict[str, np.ndarray]


def _period(t: np.ndarray, path) -> float:
    d = np.diff(t)
    dt = median(d)
    if not dt > 0:
        raise LogError(path, "cannot find a sample period: the timestamps do not advance")
    return dt


_FIELD_WORDS = {"phi": "wheel angles", "dphi": "wheel rates", "tau": "effort"}  # messages' words


def to_grid(t, values, holds, *, resample, max_gap, path, warnings) -> list[Segment]:
    """Put samples (times ``t`` [s], arrays in ``values``, NaN rows = missing) on a grid.

    Args:
        t: (n,) strictly increasing times [s].
        values: name -> (n, ...) arrays; rows with any NaN in any array count as missing.
        holds: name -> 'linear' or 'zoh': how to fill missing points of that array.
        resample: 'auto', 'snap' or 'linear'.
        max_gap: longest gap [s] that is filled; longer ones split segments.
        path, warnings: for messages.
    """
    if len(t) < 2:
        raise LogError(path, f"only {len(t)} usable sample(s)")
    good = np.ones(len(t), bool)
    for v in values.values():
        good &= np.all(np.isfinite(v.reshape(len(t), -1)), axis=1)
    n_bad = int(np.sum(~good))
    if n_bad == len(t):
        raise LogError(path, "no sample has finite wheel angles, rates and effort")
    if n_bad:
        which = [_FIELD_WORDS.get(k, k) for k, v in values.items()
                 if not np.all(np.isfinite(v.reshape(len(t), -1)))]
        warnings.append(f"{n_bad} sample(s) with NaN/inf values ({', '.join(which)}) treated as dropped")
    t_all = t
    if n_bad:
        t, values = t[good], {k: v[good] for k, v in values.items()}
    dt = _period(t_all, path)
    # slot numbers counted step by step (robust to a slightly wrong median period), then the
    # period refined by least squares on them (exact stamps give dt exactly)
    k = np.concatenate([[0], np.cumsum(np.maximum(np.round(np.diff(t) / dt), 1))]).astype(np.int64)
    if k[-1] > 0:
        kc = k - k.mean()
        dt_ls = float(np.sum(kc * (t - t.mean())) / np.sum(kc * kc))
        if abs(dt_ls - dt) < 0.01 * dt:
            dt = dt_ls
    ns = dt * 1e9
    if abs(ns - round(ns)) < 1e-3:  # a whole number of nanoseconds, up to rounding
        dt = round(ns) * 1e-9
    resid = t - t[0] - k * dt
    resid -= resid.mean()
    jitter = float(np.sqrt(np.mean(resid**2)))
    snap_ok = np.all(np.diff(k) > 0) and np.max(np.abs(resid)) < 0.3 * dt
    mode = resample
    if mode == "auto":
        mode = "snap" if snap_ok and jitter <= _SNAP_JITTER * dt else "linear"
    if mode == "snap" and not snap_ok:
        raise LogError(path, f"timestamps are not on a grid (jitter {jitter * 1e3:.3g} ms RMS "
                             f"at a {dt * 1e3:.4g} ms period); use resample='linear' (CLI: --resample linear)")
    if mode == "snap":
        if jitter > 1e-9 * max(1.0, dt * 1e3):
            warnings.append(f"timestamps jitter {jitter * 1e3:.3g} ms RMS about a "
                            f"{dt * 1e3:.6g} ms grid: snapped to the grid")
        slots = k
    else:
        warnings.append(f"timestamps jitter {jitter * 1e3:.3g} ms RMS at a {dt * 1e3:.6g} ms "
                        "period: resampled onto a uniform grid by interpolation")
        slots = (t - t[0]) / dt  # fractional slot positions
    max_slots = max(1.0, float(np.floor(max_gap / dt + 1e-9)))  # a float: a huge max_gap gives inf
    jumps = np.diff(slots)
    cut = np.nonzero(jumps > max_slots + (0.5 if mode == "linear" else 0))[0]
    bounds = np.split(np.arange(len(t)), cut + 1)
    if len(cut):
        warnings.append(f"{len(cut)} gap(s) longer than max_gap={max_gap:g} s split the log into "
                        f"{len(bounds)} segments")
    segs, filled = [], 0
    for idx in bounds:
        s = slots[idx] - slots[idx[0]]
        n = int(np.floor(s[-1] + 1e-9)) + 1
        grid = np.arange(n, dtype=float)
        out = {}
        if mode == "snap" and n == len(idx):  # no missing slot: the samples are the grid
            sl = slice(int(idx[0]), int(idx[-1]) + 1)
            segs.append(Segment(float(t[idx[0]] - t[0]), dt, {k: v[sl] for k, v in values.items()}))
            continue
        for name, v in values.items():
            v = v[idx]
            flat = v.reshape(len(idx), -1)
            cols = []
            for c in range(flat.shape[1]):
                if holds.get(name) == "zoh":
                    j = np.clip(np.searchsorted(s, grid + 1e-9, side="right") - 1, 0, len(s) - 1)
                    cols.append(flat[j, c])
                else:
                    cols.append(np.interp(grid, s, flat[:, c]))
            out[name] = np.stack(cols, -1).reshape((n,) + v.shape[1:])
        if mode == "snap":
            filled += n - len(idx)
        segs.append(Segment(float(t[idx[0]] - t[0]), dt, out))
    if filled:
        warnings.append(f"{filled} missing sample(s) (dropped messages) filled by interpolation")
    return segs
