"""``design_excitation``: the plan that tells the fit most about the targets, within the limits.

Pipeline (check -> targets -> problem -> optimise -> predict -> baseline), each stage in its
module: ``_options`` (settings, checked), ``_targets`` (what to make identifiable, and why),
``_problem`` (the jitted functions of a plan's coordinates), ``_optimize`` (random starts,
Adam, limits made exact), ``_information`` (the prediction), ``_baseline``, ``_plan`` (the
result).
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError
from mecanum_jax.internal import check_model
from mecanum_jax.logs import Sensor

from .._fit import n_substeps
from .._model import Spec
from .._params import FRICTION, FRICTION_KEYS
from .._uncertainty import MIN_CLUSTERS_PER_PARAM, Z95, t_quantile
from .._verdict import IDENTIFIED_REL_STD
from ._baseline import baseline
from ._information import Setting, criterion, predicted_covariance, target_covariance, target_transform
from ._limits import NAMES, UNITS, allowed
from ._limits import usage as limit_usage
from ._optimize import GRID, START_FRACTION, optimize, scale_to_limits
from ._options import DesignOptions, Limits
from ._path import basis, coefficient_scale
from ._plan import ExcitationPlan, Prediction
from ._problem import Data, Static, decimation, jitted_signals, scaled_max_usage
from ._targets import choose_targets


def default_footprint(p: mj.ModelParams) -> tuple[float, float]:
    """The footprint from the geometry: ``(2 (s_x + R + r), 2 s_y + R + r)`` [m]."""
    k = float(p.R) + float(p.r)
    return (2.0 * (float(p.sx) + k), 2.0 * float(p.sy) + k)


def _nominal_values(p: mj.ModelParams) -> dict[str, float]:
    out = {"A": float(p.A), "B": float(p.B), "C": float(p.C)}
    for t in FRICTION:  # each friction torque (N f) and field (f)
        f = float(np.mean(np.asarray(getattr(p, t.field))))
        out.update({t.key: t.torque(f, float(mj.normal_force(p))), t.field: f})
    return out


def design_excitation(
    nominal: mj.ModelParams,
    options: DesignOptions | None = None,
    limits: Limits | None = None,
    *,
    model: str = "rolling",
    mass: float | None = None,
    noise: Sensor | None = None,
    log_rate: float | None = None,
) -> ExcitationPlan:
    """Design a reference path that makes the fit's targets as precise as the limits allow.

    The plan is a smooth world-pose path (a truncated Fourier series at rest at both ends), with
    the body velocities, wheel rates and torques the nominal robot needs to follow it, every
    limit kept at every sample, and the predicted standard deviation and 95% interval of each
    target (what ``identify`` can report for the model and what is known) under ``noise``,
    beside the baseline's (random plans of the same family scaled until a limit is active).

    Args:
        nominal: the nominal robot (the paper's: ``ModelParams.paper()``; a fit's:
            ``FitResult.model_params``). Its g is used.
        options: how to design (:class:`DesignOptions`): duration, criterion, starts, seed ...
        limits: what the robot may do (:class:`Limits`): torque (with a feedback margin),
            wheel speed, body speed, yaw rate, acceleration, room, footprint, start pose.
        model: the model that will be fitted, 'paper' or 'rolling'.
        mass: known total mass m_pc [kg] (the fit's ``mass=``; fixes A, (3.9)), or None.
        noise: the :class:`mecanum_jax.logs.Sensor` of the log the plan will give (default
            ``Sensor.realistic()``), its per-sample noise.
        log_rate: the rate that log is sampled at [Hz], the rate samples are counted at
            (default: the deprecated ``SensorNoise``'s ``log_rate``, else 200).

    Returns:
        The :class:`ExcitationPlan`.

    Raises:
        OptionError: a bad option, or limits no plan can meet (one line naming the limit): a
            torque limit at or below the friction torque, a footprint that does not fit the room
            from the start pose, a start outside the room, a duration under two fit windows, a
            noise model without wheel-rate noise.
    """
    t_start = time.perf_counter()
    opts = (options or DesignOptions()).checked()
    lim = (limits or Limits()).checked()
    noise = (noise or Sensor.realistic()).checked()
    if log_rate is None:
        log_rate = getattr(noise, "log_rate", 200.0)  # a deprecated SensorNoise carries one
    check_model(model)
    mj.ModelParams.checked(**{k: getattr(nominal, k) for k in ("A", "B", "C", "f", "R", "r", "sx",
                                                               "sy", "g")})
    from mecanum_jax.internal import check_positive

    log_rate = float(check_positive("log_rate", log_rate))
    if mass is not None:
        check_positive("mass", mass)
    if not noise.velocity_std > 0 and not noise.stamp_jitter > 0:
        raise OptionError("noise.velocity_std", noise.velocity_std, "must be > 0 (SensorNoise: "
                          "rate_std): without wheel-rate noise every plan determines the "
                          "parameters exactly")
    with jax.enable_x64(True):
        return _design(nominal, opts, lim, model, mass, noise, log_rate, t_start)


def _check_feasible(p, lim: Limits, footprint, nominal_v) -> None:
    tau_ok = (1.0 - lim.torque_margin) * lim.torque
    friction = sum(nominal_v[k] for k in FRICTION_KEYS)
    if tau_ok <= friction:
        raise OptionError("torque limit", lim.torque, f"leaves {tau_ok:.3g} N m for the plan "
                          f"after the {lim.torque_margin:.0%} feedback margin, not above the "
                          f"nominal friction torque N f = {friction:.3g} N m: no plan "
                          "can move the robot")
    L, W = footprint
    if L >= lim.room[0] or W >= lim.room[1]:
        if not (W < lim.room[0] and L < lim.room[1]):
            raise OptionError("room", tuple(lim.room), f"is smaller than the footprint "
                              f"{L:g} x {W:g} m")


def _build(nominal, opts: DesignOptions, lim: Limits, model, mass, noise, rate, n_sub=None):
    """The design problem of a robot: ``(p, d, st, nominal values, targets, footprint)``."""
    p = jax.tree.map(lambda v: None if v is None else jnp.asarray(v, jnp.float64), nominal)
    p = p.replace(f=jnp.mean(p.f)) if np.ndim(p.f) else p
    footprint = tuple(float(v) for v in (lim.footprint or default_footprint(p)))
    nominal_v = _nominal_values(p)
    _check_feasible(p, lim, footprint, nominal_v)
    targets = choose_targets(model, mass is not None)
    dt = 1.0 / rate
    L = int(round(opts.window * rate))
    if L < 4:
        raise OptionError("window", opts.window, f"is under 4 samples at {rate:g} Hz")
    N = int(round(opts.duration * rate)) + 1
    W = N // L
    fixed_names = ("A",) if mass is not None else ()
    A_known = mass * (float(p.R) + float(p.r)) ** 2 / 8.0 if mass is not None else None  # (3.9)
    if A_known is not None:
        p = p.replace(A=jnp.asarray(A_known))
        nominal_v = _nominal_values(p)
    if n_sub is None:
        n_sub = n_substeps(nominal_v, dt, opts.smoothing, model)
    spec = Spec(model, targets.free, fixed_names, "zoh", n_sub, L)
    setting = Setting(spec, targets, rate, W)
    refs = jnp.asarray([nominal_v[n] for n in targets.free])
    fixed = jnp.asarray([nominal_v[n] for n in fixed_names])
    geo = jnp.asarray([float(p.R), float(p.r), float(p.sx), float(p.sy), float(p.g)])
    sharp = jnp.asarray(opts.smoothing)
    K = opts.n_harmonics()
    T = float(opts.duration)
    scale = coefficient_scale(K, T, (lim.speed, lim.speed, lim.yaw_rate))
    Tmat = target_transform(nominal_v, targets)
    pose0 = jnp.asarray(lim.start_pose())
    t = jnp.arange(N) * dt
    d = Data(p, t, scale, pose0, jnp.asarray(T), (refs, fixed, geo, sharp), Tmat, sharp,
             basis(t, K, T))
    st = Static(setting, lim, footprint, noise, opts.criterion, model, decimation(rate, L))
    return p, d, st, nominal_v, targets, footprint


def _design(nominal, opts: DesignOptions, lim: Limits, model, mass, noise, rate, t_start):
    p, d, st, nominal_v, targets, footprint = _build(nominal, opts, lim, model, mass, noise, rate)
    setting = st.setting
    K = opts.n_harmonics()
    still = np.asarray(scaled_max_usage(np.zeros((3, 2, K)), np.zeros(GRID), d, st))[0]
    if still[NAMES.index("room")] > 1.0:
        raise OptionError("start", lim.start_pose(), f"puts the footprint {footprint[0]:g} x "
                          f"{footprint[1]:g} m outside the room {lim.room[0]:g} x {lim.room[1]:g} m")
    rng = np.random.default_rng(opts.seed)
    u0 = rng.standard_normal((opts.starts, 3, 2, K))
    c = scale_to_limits(u0, d, st)
    cand = optimize(u0 * (START_FRACTION * c)[:, None, None, None], d, st, opts.steps,
                    opts.learning_rate)
    # each start's best and last iterates, inside the limits, judged by the full prediction
    scored = []
    for u in cand:
        path, sig = jitted_signals(jnp.asarray(u), d, st)
        pred, cov_t = _prediction(sig, d, setting, noise, nominal_v, targets, with_cov=True)
        scored.append((float(criterion(jnp.asarray(cov_t), opts.criterion)), path, sig, pred))
    crits = [x[0] for x in scored]
    crits_start = [min(a, b) for a, b in zip(crits[: opts.starts], crits[opts.starts :], strict=True)]
    best = int(np.argmin(crits))
    _, path, sig, pred = scored[best]
    base = None
    if opts.baseline:
        base = baseline(rng_seed=opts.seed + 1, n=opts.baseline, K=K, d=d, st=st,
                        predict=lambda s: _prediction(s, d, setting, noise, nominal_v, targets))
    use = {n: float(np.max(np.asarray(v))) for n, v in limit_usage(sig, lim, footprint).items()}
    allow = allowed(lim)
    usage = {n: {"used": use[n] * allow[n], "allowed": allow[n], "fraction": use[n],
                 "unit": UNITS[n]} for n in NAMES}
    notes = [f"{n}: predicted relative std {pred[n].rel_std:.3g} is above "
             f"{IDENTIFIED_REL_STD:g}: this plan cannot identify it within these limits "
             "(longer, or wider limits)" for n in targets.names if pred[n].rel_std > IDENTIFIED_REL_STD]
    return ExcitationPlan(
        t=np.asarray(sig.t), pose=np.asarray(sig.pose), v_body=np.asarray(sig.v_body),
        dphi=np.asarray(sig.dphi), tau=np.asarray(sig.tau), acc=np.asarray(sig.acc),
        path=jax.tree.map(np.asarray, path), nominal=jax.tree.map(np.asarray, p), model=model,
        mass=mass, targets=targets, predicted=pred, baseline=base, usage=usage,
        limits=lim, footprint=footprint, noise=noise, options=opts,
        criterion_value=float(crits[best]), start_criteria=[float(x) for x in crits_start],
        notes=notes, elapsed=time.perf_counter() - t_start, log_rate=rate,
    )


def _prediction(sig, d: Data, setting: Setting, noise, nominal_v, targets, with_cov=False):
    cov_z = predicted_covariance(sig, d.consts, setting, noise)
    cov_t = np.asarray(target_covariance(jnp.asarray(cov_z), d.Tmat, len(targets.names)))
    P = len(targets.free)
    q = t_quantile(0.975, setting.W - 1) if setting.W >= MIN_CLUSTERS_PER_PARAM * P else Z95
    out = {}
    for i, n in enumerate(targets.names):
        sd = float(np.sqrt(max(cov_t[i, i], 0.0)))
        v = nominal_v[n] if n in nominal_v else {"2A+C": 2 * nominal_v["A"] + nominal_v["C"],
                                                 "4B+C": 4 * nominal_v["B"] + nominal_v["C"]}[n]
        out[n] = Prediction(v, sd, [v * float(np.exp(-q * sd)), v * float(np.exp(q * sd))])
    return (out, cov_t) if with_cov else out


def predict_for(plan: ExcitationPlan, robot: mj.ModelParams) -> dict[str, Prediction]:
    """The predicted precision of the plan's targets for another robot following the same path.

    Args:
        plan: a designed plan. robot: the robot that drives it (e.g. a true robot that differs
            from the nominal); its geometry should be the plan's.

    Returns:
        target -> :class:`Prediction` about that robot's values.
    """
    from ._signals import signals

    with jax.enable_x64(True):
        n_sub = _build(plan.nominal, plan.options, plan.limits, plan.model, plan.mass,
                       plan.noise, plan.log_rate)[2].setting.spec.n_sub
        p, d, st, values, targets, _ = _build(robot, plan.options, plan.limits, plan.model,
                                              plan.mass, plan.noise, plan.log_rate, n_sub=n_sub)
        path = jax.tree.map(jnp.asarray, plan.path)
        sig = jax.jit(signals, static_argnames=("model",))(path, p, d.t, model=plan.model,
                                                          smoothing=d.sharp)
        return _prediction(sig, d, st.setting, plan.noise, values, targets)
