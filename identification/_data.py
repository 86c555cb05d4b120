"""From logs to fitting data: validation, zero-phase smoothing, noise level, shooting windows.

NumPy only; everything here runs once, before any JAX tracing, and raises ``DataError`` (a
``ValueError``) naming the log and the problem (tier 1 of STYLE.md section 6).

Smoothing is a Savitzky-Golay filter (cubic, centred window): a symmetric FIR filter, hence
zero-phase, whose first-derivative coefficients give the accelerations for the closed-form
regression. The sensor-noise level of the wheel rates is estimated from their differences of
order k = ``NOISE_DIFF_ORDER`` (a model-free, difference-based variance estimator): for white
noise of variance ``sigma^2`` the k-th difference has variance ``C(2k, k) sigma^2``, while a
motion band-limited well below the sample rate contributes ``(2 pi f dt)^(2k)`` of its own
power, nothing at 200 Hz. (The Savitzky-Golay residual used before read the motion's own
curvature and the kinks of the friction sigmoid at zero crossings as noise: 0.012 rad/s on a
noise-free log, 0.016 on one with 0.01 rad/s noise; the 4th differences read 0.0006 and 0.0108.)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mecanum_jax import DataError
from mecanum_jax.internal import E
from mecanum_jax.logs import Log

from ._params import GEOMETRY_KEYS

SG_WINDOW_S = 0.1  # Savitzky-Golay window [s]: passes the < 5 Hz content of a robot's motion
SG_ORDER = 3  # cubic: a second-order-accurate derivative with zero phase
NOISE_DIFF_ORDER = 4  # differences of this order estimate the noise (module docstring)
MIN_DURATION_S = 1.0  # shorter logs cannot separate inertia from friction
NOISE_FLOOR_REL = 1e-4  # noise-free logs: weigh (and judge identifiability) as if the rates
# had noise of 1e-4 x their RMS, so sensitivities at rounding level never count as information


def savgol_coefficients(half_width: int, order: int = SG_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """Savitzky-Golay smoothing and first-derivative coefficients (per sample).

    Args:
        half_width: m, the window is 2m+1 samples.
        order: polynomial order (< 2m+1).

    Returns:
        ``(h0, h1)``: correlate a signal with h0 to smooth it, with h1 / dt to differentiate it.
    """
    x = np.arange(-half_width, half_width + 1, dtype=float)
    V = np.vander(x, order + 1, increasing=True)
    P = np.linalg.pinv(V)  # rows: polynomial coefficients as linear maps of the samples
    return P[0], P[1]


def savgol(x: np.ndarray, dt: float, window_s: float = SG_WINDOW_S) -> tuple[np.ndarray, np.ndarray, int]:
    """Zero-phase Savitzky-Golay smoothing and derivative of x along axis 0 ('valid' part only).

    Args:
        x: (T, ...) samples at period ``dt``, in any unit u.
        dt: sample period [s].
        window_s: length of the smoothing window [s].

    Returns:
        ``(xs, dxs, m)``: smoothed signal and derivative at samples ``m .. T-m-1``, and m.
    """
    m = max(SG_ORDER, int(round(window_s / dt / 2)))
    h0, h1 = savgol_coefficients(m)
    T = x.shape[0]
    if T < 2 * m + 1:
        raise DataError(f"log too short to smooth: {T} samples, need {2 * m + 1}")
    idx = np.arange(m, T - m)[:, None] + np.arange(-m, m + 1)[None, :]
    win = x[idx]  # (T-2m, 2m+1, ...)
    xs = np.tensordot(win, h0, axes=([1], [0])) if x.ndim == 1 else np.einsum("twc,w->tc", win, h0)
    dxs = (np.einsum("twc,w->tc", win, h1) if x.ndim > 1 else np.tensordot(win, h1, axes=([1], [0]))) / dt
    return xs, dxs, m


def smoothed_at(x: np.ndarray, dt: float, rows: np.ndarray) -> np.ndarray:
    """[`savgol`][identification.savgol]'s smoothed signal at the samples ``rows`` alone (the raw samples where
    its window does not fit, as window starts take them: ``make_windows``).

    Args:
        x: (T, C) samples at period ``dt``.
        dt: sample period [s].
        rows: (n,) sample indices in ``0 .. T-1``.
    """
    m = max(SG_ORDER, int(round(SG_WINDOW_S / dt / 2)))
    h0, _ = savgol_coefficients(m)
    rows = np.asarray(rows)
    inner = (rows >= m) & (rows < x.shape[0] - m)
    out = np.array(x[rows], float)
    if inner.any():
        win = x[rows[inner][:, None] + np.arange(-m, m + 1)[None, :]]  # (n, 2m+1, C)
        out[inner] = np.einsum("twc,w->tc", win, h0)
    return out


def noise_std(dphi: np.ndarray, dt: float) -> float:
    """Sensor-noise standard deviation of the wheel rates, from their 4th differences.

    Args:
        dphi: (T, 4) wheel rates [rad/s] at period ``dt`` (or any (T, C) signal, e.g. the effort).
        dt: sample period [s] (the estimate does not need it: the samples are uniform).

    Returns:
        The noise standard deviation [rad/s], pooled over the wheels.
    """
    d = np.diff(np.asarray(dphi, float), n=NOISE_DIFF_ORDER, axis=0)
    if d.shape[0] == 0:
        return 0.0
    return float(np.sqrt(np.mean(d**2) / math.comb(2 * NOISE_DIFF_ORDER, NOISE_DIFF_ORDER)))


@dataclasses.dataclass
class LogData:
    """One validated log, as the fit uses it.

    Attributes:
        name: the log's source (for messages).
        t, phi, dphi, tau: arrays of the log (tau in the log's effort units).
        dt: sample period [s].
        hold: 'zoh' or 'linear' (linear when the log did not say).
        geometry: R, r, sx, sy [m].
        sigma: estimated wheel-rate noise std [rad/s] (floored, see ``NOISE_FLOOR_REL``).
        sigma_raw: the estimate before the floor.
        tau_sigma: estimated effort noise std (same filter on the effort) [effort units].
        truth: the log's true parameters, if simulated.
        warnings: messages for the user.
    """

    name: str
    t: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    tau: np.ndarray
    dt: float
    hold: str
    geometry: dict[str, float]
    sigma: float
    sigma_raw: float
    tau_sigma: float
    truth: dict | None
    mass: float | None
    effort_kind: str
    metadata: dict
    warnings: list[str]


def _finite(name: str, what: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argwhere(bad)[0][0])
        raise DataError(f"{name}: {what} has NaN or infinite values (first at sample {i})")


def validate_log(log: Log, geometry: dict[str, float] | None = None) -> LogData:
    """Check a Log and turn it into `LogData`.

    Args:
        log: what ``read_log`` returned (or a synthetic log).
        geometry: R, r, sx, sy overriding the log's metadata.

    Raises:
        DataError: effort missing, NaN values, wrong shapes, a non-uniform or too short log,
            or unknown geometry; the message names the log.
    """
    name = log.source or "log"
    warnings = list(log.warnings)
    if log.tau is None or log.effort_kind == "absent":
        raise DataError(f"{name}: effort missing: this log cannot identify dynamics")
    t = np.asarray(log.t, float)
    arrays = {}
    for field in ("phi", "dphi", "tau"):
        a = np.asarray(getattr(log, field), float)
        if a.ndim != 2 or a.shape[1] != 4 or a.shape[0] != t.shape[0]:
            raise DataError(f"{name}: {field} must have shape ({t.shape[0]}, 4), got {a.shape}")
        _finite(name, "effort" if field == "tau" else field, a)
        arrays[field] = a
    _finite(name, "time", t)
    if not np.any(arrays["tau"] != 0):
        raise DataError(f"{name}: effort is zero throughout: this log cannot identify dynamics")
    dt = float(log.dt)
    if not (dt > 0 and math.isfinite(dt)):
        raise DataError(f"{name}: sample period must be positive, got {dt}")
    if len(t) > 1 and np.max(np.abs(np.diff(t) - dt)) > 1e-3 * dt:  # float32 stamps pass
        raise DataError(f"{name}: samples must be uniform in time with period dt = {dt}")
    duration = dt * (len(t) - 1)
    if duration < MIN_DURATION_S:
        raise DataError(f"{name}: log is {duration:.3g} s long; identification needs at least "
                         f"{MIN_DURATION_S:g} s of motion")
    geo = dict(log.geometry or {})
    if geometry:
        for k, v in geometry.items():
            if k in geo and abs(geo[k] - v) > 1e-12 * max(1.0, abs(v)):
                warnings.append(f"{name}: geometry {k}={v:g} from the command line overrides "
                                f"the log's {geo[k]:g}")
            geo[k] = float(v)
    missing = [k for k in GEOMETRY_KEYS if k not in geo]
    if missing:
        raise DataError(f"{name}: geometry unknown ({', '.join(missing)} missing): pass "
                         f"--geometry R=...,r=...,sx=...,sy=... (metres)")
    for k in GEOMETRY_KEYS:
        if not (geo[k] > 0 or (k == "r" and geo[k] == 0)) or not math.isfinite(geo[k]):
            raise DataError(f"{name}: geometry {k} must be positive, got {geo[k]}")
    hold = log.hold
    if hold not in ("zoh", "linear"):
        hold = "linear"
        warnings.append(f"{name}: the log does not say how the effort was held between samples; "
                        "using linear interpolation")
    raw = noise_std(arrays["dphi"], dt)
    rms = float(np.sqrt(np.mean(arrays["dphi"] ** 2)))
    if rms == 0:
        raise DataError(f"{name}: the wheels never move: this log cannot identify dynamics")
    sigma = max(raw, NOISE_FLOOR_REL * rms)
    return LogData(
        name=name, t=t, phi=arrays["phi"], dphi=arrays["dphi"], tau=arrays["tau"], dt=dt,
        hold=hold, geometry={k: float(geo[k]) for k in GEOMETRY_KEYS}, sigma=sigma,
        sigma_raw=raw, tau_sigma=noise_std(arrays["tau"], dt), truth=log.truth,
        mass=log.mass, effort_kind=log.effort_kind,
        metadata=dict(log.metadata or {}), warnings=warnings,
    )


@dataclasses.dataclass
class Windows:
    """Shooting windows of equal length L samples, stacked over logs.

    Attributes:
        y: (W, L, 4) measured wheel rates. tau: (W, L + 1, 4) effort samples, the first being
            the sample before the window (the log's first sample for the first window).
        weight: (W, L) residual weight ``1 / sigma`` of the window's log.
        start: (W,) index of each window's first sample in its log. log_index: (W,).
        x0: (W, 4) smoothed wheel rates at each window's start.
    """

    y: np.ndarray
    tau: np.ndarray
    weight: np.ndarray
    start: np.ndarray
    log_index: np.ndarray
    x0: np.ndarray
    L: int


def make_windows(logs: list[LogData], window_s: float) -> Windows:
    """Cut each log into windows of ``window_s`` seconds (the trailing partial window is dropped).

    Raises:
        DataError: logs with different sample periods, or a window longer than a log.
    """
    dt = logs[0].dt
    for lg in logs[1:]:
        if abs(lg.dt - dt) > 1e-9 * dt:
            raise DataError(f"{lg.name}: sample period {lg.dt:g} s differs from {logs[0].name}'s "
                             f"{dt:g} s; resample the logs to one rate")
    L = int(round(window_s / dt))
    if L < 4:
        raise DataError(f"window of {window_s:g} s is under 4 samples at {1 / dt:g} Hz")
    ys, taus, ws, starts, idxs, x0s = [], [], [], [], [], []
    for i, lg in enumerate(logs):
        n = len(lg.t) // L
        if n == 0:
            raise DataError(f"{lg.name}: shorter than one window ({window_s:g} s)")
        xs, _, m = savgol(lg.dphi, dt)
        smooth = lg.dphi.copy()
        smooth[m:-m] = xs
        for w in range(n):
            s = w * L
            ys.append(lg.dphi[s:s + L])
            prev = lg.tau[s - 1] if s > 0 else lg.tau[0]  # the sample before (for a delay)
            taus.append(np.concatenate([prev[None], lg.tau[s:s + L]]))
            ws.append(np.full(L, 1.0 / lg.sigma))
            starts.append(s)
            idxs.append(i)
            x0s.append(smooth[s])
    return Windows(np.stack(ys), np.stack(taus), np.stack(ws), np.array(starts),
                   np.array(idxs), np.stack(x0s), L)


def modal_excitation(dphi: np.ndarray) -> dict[str, float]:
    """RMS of the modal wheel rates (e1 forward, e2 sideways, e3 rotation, e4 null mode) [rad/s],
    in the orthonormal basis E / 2 (``mecanum_jax.internal.E``)."""
    u = dphi @ (np.array(E) / 2.0).T
    rms = np.sqrt(np.mean(u**2, axis=0))
    return dict(zip(("forward", "sideways", "rotation", "null"), rms.tolist(), strict=True))
