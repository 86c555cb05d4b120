"""Validation of a fit on held-out logs: the simulation error of the fitted model.

A held-out log is simulated with the fit's model (``_model.simulate_rates``, the fit's window
kernel: the numbers of ``mecanum_jax.simulate`` to rounding, with the fitted model, friction sharpness, RK4
substeps, effort scale, bias and delay, integrating the wheel rates alone), driven by the log's
own measured effort, in windows restarted from the measured state (the Savitzky-Golay smoothed
wheel rates, as the fit's windows start, ``_data``), for each horizon (1 s and 5 s by default)
and in a free run from the first sample, with two parameter sets side by side: a baseline (the
nominal robot, or an earlier fit, ``_baseline``) and the identified one, on logs the checks of
``_held_out`` accepted.

All horizons run as lanes of one program, called once per log. The log is cut into consecutive
segments of the shortest horizon (overlapping by one sample: a segment's last simulated state
is the next one's start); a scan over the segments advances every lane (vmapped) by one segment
at a time, and a lane restarts from the measured state at the start of each of its windows
(every segment for the shortest horizon, every fifth for 5 s, only the first for the free run)
and otherwise carries its own simulated state on. The lanes are padded to a multiple of
`LANE_MULTIPLE` and the segments to a size of the fit's geometric series
(``_solver.SIZES``, at most 19% more): the program depends on the segment length, the
substeps, the model and that size, so logs of similar durations share it. The free run's
thousands of sequential RK4 steps set the time; the other lanes ride along in the same steps.

Errors (simulated minus measured) are reported for the wheel rates and for the body velocities
``v = J_od dphi`` (2.16)-(2.18) of [HR2017] of both: RMS and 95th percentile of the absolute
error, over the samples of complete windows (a trailing part shorter than a window is left
out). What the sensor noise explains: the measured rates carry white noise of the log's
estimated level ``sigma`` (``noise_std``), and the effort noise drives the simulation off by an
amount a third lane measures (the identified model driven by the effort plus white noise of
the log's estimated effort-noise level, minus the clean lane), as the fit's
``effort_noise_response`` is measured; their mean squares add up to the part of the residual's
mean square the noise explains.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax import DataError, OptionError
from mecanum_jax.internal import E as mj_internal_E
from mecanum_jax.internal import cached_jit, model_of
from mecanum_jax.logs import Log

from ._baseline import baseline_values
from ._context import FitContext, content_digest
from ._data import smoothed_at, validate_log
from ._held_out import check_against
from ._model import Spec, simulate_rates
from ._overlap import check_distinct, checked_horizons
from ._params import GEOMETRY_KEYS
from ._solver import SIZES
from ._substeps import n_substeps
from ._validation import (
    QUANTITIES,
    Errors,
    HorizonValidation,
    LogValidation,
    ValidationResult,
)

HORIZONS = (1.0, 5.0)  # s: the default restart horizons
MEMBERS = ("baseline", "identified", "noisy")  # parameter sets of the lanes ("noisy": effort noise)
LANE_MULTIPLE = 4  # lanes padded to a multiple: XLA:CPU runs 12 lanes' RK4 step in 0.75x the time of 9


def _lane(fixed_vals, x0, tau, geo, dt, sharp, spec: Spec):
    z = jnp.zeros((0,), fixed_vals.dtype)  # every parameter is 'fixed': no fit coordinates
    return simulate_rates(z, x0, tau, z, fixed_vals, geo, dt, sharp, spec)


@functools.partial(cached_jit, static_argnames=("spec",))
def _run(fixed_vals, x_meas, reset, tau, effort_of, geo, dt, sharp, spec):
    """Every lane over every segment of a log: (K, lanes, L - 1, 4) wheel rates.

    One scan over the K segments (``spec.L`` = segment + 1 samples); each lane restarts from
    the measured state where ``reset`` says and otherwise carries its own simulated state on
    (the last sample of a segment is the next one's start).

    Args:
        fixed_vals: (lanes, P) parameter values (``spec.fixed`` order). x_meas: (K, nx)
            measured states at the segments' starts. reset: (K, lanes) bool (all true at k = 0).
        tau: (2, K, L + 1, 4) the clean and the noisy effort of each segment, the sample before
            the segment first. effort_of: (lanes,) int, which of the two each lane is driven by.
    """
    run = jax.vmap(functools.partial(_lane, spec=spec), in_axes=(0, 0, 0, None, None, None))

    def segment(x, inputs):
        xm, rs, ta = inputs
        x = jnp.where(rs[:, None], xm[None, :], x)
        out = run(fixed_vals, x, ta[effort_of], geo, dt, sharp)  # (lanes, L, 4)
        return model_of(spec.model).state_coordinates(out[:, -1]), out[:, :-1]

    x0 = jnp.broadcast_to(x_meas[0], (fixed_vals.shape[0], x_meas.shape[1]))
    _, sims = jax.lax.scan(segment, x0, (x_meas, reset, jnp.swapaxes(tau, 0, 1)))
    return sims


def body_matrix(geometry: dict[str, float]) -> np.ndarray:
    """J_od (3, 4): body velocity (vx, vy [m/s], wz [rad/s]) from wheel rates, (2.16)-(2.18)
    (``mecanum_jax.forward_kinematics``, in NumPy: ``k = R + r``, ``s = sx + sy``)."""
    k = geometry["R"] + geometry["r"]
    s = geometry["sx"] + geometry["sy"]
    E = np.array(mj_internal_E)[:3]  # rows e1 (forward), e2 (sideways), e3 (rotation)
    return np.array([k / 4.0, k / 4.0, k / (4.0 * s)])[:, None] * E  # (2.16)-(2.18)


@dataclasses.dataclass
class _Raw:
    """One log's errors (every lane's simulated minus measured) on the kept samples."""

    name: str
    duration_s: float
    sigma: float
    tau_sigma: float
    err: dict[tuple[str, int], np.ndarray]  # (member, horizon index) -> (n, 4) rate errors
    noise_d: dict[int, np.ndarray]  # horizon index -> (n, 4) noisy minus identified
    windows: dict[int, int]
    plot: dict[str, np.ndarray]


def _simulate_log(ctx: FitContext, base: dict[str, float], log: Log, steps: tuple[int, ...],
                  L1: int, seed: int) -> _Raw:
    """Run every lane over one held-out log; ``steps[h]`` segments per window of horizon h
    (0: the free run)."""
    d = validate_log(log, ctx.override)
    delay = max(base.get("delay", 0.0), ctx.values.get("delay", 0.0))
    if delay > d.dt:
        raise DataError(f"{d.name}: the fitted effort delay {delay:g} s exceeds the log's sample "
                        f"period {d.dt:g} s: validate on logs of the training rate")
    names = tuple(ctx.values)
    n_sub = max(n_substeps(v, d.dt, ctx.sharpness, ctx.model) for v in (base, ctx.values))
    n_sub = max(n_sub, math.ceil(ctx.n_sub * d.dt / ctx.dt - 1e-9))
    spec = Spec(ctx.model, (), names, d.hold, int(n_sub), L1 + 1)
    T = len(d.t)
    K = T // L1
    rng = np.random.default_rng(seed)
    tau = d.tau
    noisy = tau + rng.normal(size=tau.shape) * d.tau_sigma
    H = len(steps)
    vals = np.array([[base[n] for n in names], [ctx.values[n] for n in names],
                     [ctx.values[n] for n in names]], float)
    n_lanes = -(-3 * H // LANE_MULTIPLE) * LANE_MULTIPLE  # padded: lane = member * H + horizon
    member_of = np.resize(np.repeat(np.arange(3), H), n_lanes)  # padding lanes repeat the first
    horizon_of = np.resize(np.tile(np.arange(H), 3), n_lanes)
    lanes_vals = vals[member_of]
    geo = np.array([ctx.geometry[k] for k in GEOMETRY_KEYS] + [ctx.g], float)

    Kp = next(c for c in SIZES if c >= K)  # segments padded to a bucket: fewer programs
    idx = np.arange(Kp)[:, None] * L1 + np.arange(L1 + 2)[None, :]  # into [before, tau, pad]
    taus = []
    for a in (tau, noisy):  # the sample before the first, the log, then its last (never used)
        a = np.concatenate([a[:1], a, np.repeat(a[-1:], max(0, Kp * L1 + 1 - T), axis=0)])
        taus.append(a[idx])  # (Kp, L1 + 2, 4)
    st = np.array([steps[h] for h in horizon_of])
    k = np.arange(Kp)[:, None]
    reset = np.where(st == 0, k == 0, k % np.maximum(st, 1) == 0)  # (Kp, lanes)
    starts = np.minimum(np.arange(Kp) * L1, T - 1)
    x_meas = model_of(ctx.model).state_coordinates(smoothed_at(d.dphi, d.dt, starts))
    args = (lanes_vals, x_meas, reset, np.stack(taus), (member_of == 2).astype(np.int32), geo,
            np.asarray(d.dt, float), np.asarray(ctx.sharpness, float))
    out = np.asarray(_run(*jax.device_put(args), spec=spec))  # (Kp, lanes, L1, 4)
    sims = np.swapaxes(out[:K], 0, 1).reshape(n_lanes, K * L1, 4)
    y = d.dphi[: K * L1]
    err, noise_d, windows = {}, {}, {}
    for h, st in enumerate(steps):
        n_win = 1 if st == 0 else K // st
        keep = K * L1 if st == 0 else n_win * st * L1
        windows[h] = n_win if keep > 0 else 0
        for mi, mbr in enumerate(MEMBERS[:2]):
            lane = mi * H + h
            err[(mbr, h)] = sims[lane, :keep] - y[:keep]
        noise_d[h] = sims[2 * H + h, :keep] - sims[1 * H + h, :keep]
    h5 = min(range(H), key=lambda h: abs(steps[h] * L1 * d.dt - 5.0) if steps[h] else math.inf)
    plot = {"t": d.t[: K * L1], "measured": y, "J": body_matrix(ctx.geometry), "horizon_s": steps[h5] * L1 * d.dt,
            "baseline": sims[0 * H + h5], "identified": sims[1 * H + h5],
            "free_baseline": sims[0 * H + H - 1], "free_identified": sims[1 * H + H - 1]}
    return _Raw(d.name, float(d.dt * (T - 1)), float(d.sigma_raw), float(d.tau_sigma), err,
                noise_d, windows, plot)


def _stats(e: np.ndarray) -> dict[str, Errors]:
    """Errors of the wheel rates (all wheels) and of each body velocity, from rate errors (n, 4)."""
    if e.size == 0:
        return {q: Errors(math.nan, math.nan) for q in QUANTITIES}
    rms = np.sqrt(np.mean(e**2))
    p95 = np.percentile(np.abs(e), 95)
    return {"dphi": Errors(float(rms), float(p95))}


def _horizon(label_s: float | None, raws: list[_Raw], h: int, Jod: np.ndarray) -> HorizonValidation:
    """Statistics of horizon ``h`` pooled over ``raws``."""
    errors: dict[str, dict[str, Errors]] = {}
    for mbr in MEMBERS[:2]:
        e = np.concatenate([r.err[(mbr, h)] for r in raws])
        out = _stats(e)
        if e.size:
            b = e @ Jod.T
            rms, p95 = np.sqrt(np.mean(b**2, axis=0)), np.percentile(np.abs(b), 95, axis=0)
            out.update({q: Errors(float(rms[i]), float(p95[i])) for i, q in enumerate(QUANTITIES[1:])})
        errors[mbr] = out
    nd = np.concatenate([r.noise_d[h] for r in raws])
    n = np.array([len(r.noise_d[h]) for r in raws], float)
    s2 = float(np.sum(n * np.array([r.sigma for r in raws]) ** 2) / max(np.sum(n), 1.0))
    if nd.size:
        nb = nd @ Jod.T
        noise = {"dphi": math.sqrt(s2 + float(np.mean(nd**2)))}
        for i, q in enumerate(QUANTITIES[1:]):  # white rate noise through J_od, and the effort's
            noise[q] = math.sqrt(s2 * float(np.sum(Jod[i] ** 2)) + float(np.mean(nb[:, i] ** 2)))
    else:
        noise = {q: math.nan for q in QUANTITIES}
    return HorizonValidation(horizon_s=label_s, windows=int(sum(r.windows[h] for r in raws)),
                             samples=int(nd.shape[0]), errors=errors, noise_rms=noise)


def validate_fit(ctx: FitContext, logs: Log | Sequence[Log], baseline: Any = None,
                 horizons: Sequence[float] = HORIZONS, baseline_label: str | None = None,
                 seed: int = 0) -> ValidationResult:
    """The body of [`FitResult.validate`][identification.FitResult.validate] (see there)."""
    logs = [logs] if isinstance(logs, Log) else list(logs)
    if not logs:
        raise OptionError("logs", [], "must hold at least one held-out log")
    hs = checked_horizons(horizons)
    for lg in logs:
        if not isinstance(lg, Log):
            raise OptionError("logs", type(lg).__name__, "must be mecanum_jax.logs.Log objects")
        check_against(lg, ctx.training, ctx.geometry, ctx.mass)
    check_distinct([lg.source or "log" for lg in logs], [content_digest(lg) for lg in logs])
    base, label = baseline_values(ctx, baseline)
    label = baseline_label or label
    raws = []
    for i, lg in enumerate(logs):
        dt = float(lg.dt)
        L1 = int(round(hs[0] / dt))
        if L1 < 2:
            raise OptionError("horizons", hs[0], f"is under 2 samples at {1 / dt:g} Hz")
        steps = []
        for h in hs:
            n = int(round(h / dt))  # samples (a reader's dt is the median period: not exact)
            if n % L1:
                raise OptionError("horizons", h, f"must be a whole multiple of the shortest, {hs[0]:g} s "
                                  f"({L1} samples at {1 / dt:g} Hz)")
            steps.append(n // L1)
        if len(lg.t) < L1:
            raise DataError(f"{lg.source or 'log'}: {dt * (len(lg.t) - 1):.3g} s long, shorter than "
                            f"the {hs[0]:g} s validation horizon")
        raws.append((_simulate_log(ctx, base, lg, (*steps, 0), L1, seed + i), L1 * dt, steps))
    Jod = body_matrix(ctx.geometry)
    labels = [*hs, None]
    per_log = []
    for raw, _, _ in raws:
        per_log.append(LogValidation(
            log=raw.name, duration_s=raw.duration_s, rate_noise_std=raw.sigma,
            effort_noise_std=raw.tau_sigma,
            horizons=tuple(_horizon(labels[h], [raw], h, Jod) for h in range(len(labels)))))
    pooled = (per_log[0].horizons if len(raws) == 1 else
              tuple(_horizon(labels[h], [r for r, _, _ in raws], h, Jod) for h in range(len(labels))))
    warnings = [f"{p.log}: shorter than one {h.horizon_s:g} s window: that horizon has no windows"
                for p in per_log for h in p.horizons if h.windows == 0]
    return ValidationResult(baseline=label, baseline_values=base, identified_values=dict(ctx.values),
                            logs=tuple(per_log), horizons=pooled, warnings=warnings,
                            plot_data=raws[0][0].plot)
