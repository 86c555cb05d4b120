"""``design_excitation``: the plan that tells the fit most about the targets, within the limits.

Pipeline (check -> problem -> optimise -> predict -> baseline -> plan), each stage in its module:

* ``_options``: the settings, checked;
* ``_build``: the design problem of the robot (the targets of ``_targets``, the feasibility);
* ``_optimize``: random starts, L-BFGS on a criterion of ``_criteria`` with continuation over
  harmonics, limits made exact;
* ``_prediction``: each target's predicted precision (from ``_information``);
* ``_baseline``: random plans of the same family;
* ``_plan``: the result.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError
from mecanum_jax.internal import check_model, check_positive
from mecanum_jax.logs import Sensor

from .._verdict import IDENTIFIED_REL_STD
from ._baseline import baselines, best_baseline
from ._build import build
from ._criteria import criterion
from ._information import predicted_covariance, target_covariance
from ._limits import NAMES, UNITS, allowed
from ._limits import usage as limit_usage
from ._model_error import ModelError
from ._optimize import GRID, START_FRACTION, levels, optimize, scale_to_limits
from ._options import DesignOptions, Limits
from ._path import FourierPath
from ._plan import ExcitationPlan
from ._prediction import predict
from ._problem import jitted_signals, scaled_max_usage


def design_excitation(
    nominal: mj.ModelParams,
    options: DesignOptions | None = None,
    limits: Limits | None = None,
    *,
    model: str = "rolling",
    mass: float | None = None,
    noise: Sensor | None = None,
    log_rate: float | None = None,
    model_error: ModelError | None = None,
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
        options: how to design ([`DesignOptions`][identification.DesignOptions]): duration, criterion, starts, seed ...
        limits: what the robot may do ([`Limits`][identification.Limits]): torque (with a feedback margin),
            wheel speed, body speed, yaw rate, acceleration, room, footprint, start pose.
        model: the model that will be fitted, 'paper' or 'rolling'.
        mass: known total mass m_pc [kg] (the fit's ``mass=``; fixes A, (3.9)), or None.
        noise: the [`Sensor`][mecanum_jax.logs.Sensor] of the log the plan will give (default
            ``Sensor.realistic()``), its per-sample noise.
        log_rate: the rate that log is sampled at [Hz], the rate samples are counted at
            (default: the deprecated ``SensorNoise``'s ``log_rate``, else 200).
        model_error: the model error the prediction adds to the noise (``ModelError``, e.g.
            ``ModelError.from_fit("fit.json")``); None: the default measured on the MuJoCo
            plant; ``ModelError.none()``: sensor noise only.

    Returns:
        The [`ExcitationPlan`][identification.ExcitationPlan].

    Raises:
        OptionError: a bad option, or limits no plan can meet (one line naming the limit): a
            torque limit at or below the friction torque, a footprint that does not fit the room
            from the start pose, a start outside the room, a duration under two fit windows, a
            noise model without wheel-rate noise.

    Examples:
        >>> import identification as idf
        >>> import mecanum_jax as mj
        >>> plan = idf.design_excitation(mj.ModelParams.paper(), idf.DesignOptions(duration=10.0, seed=0),
        ...                              idf.Limits(torque=0.5, room=(3.0, 2.0)), model="rolling")
        >>> sorted(plan.predicted)  # the predicted intervals of the targets
        ['A', 'B', 'C', 'f']
        >>> plan.usage["torque"]["fraction"] <= 1.0  # within the torque limit
        True
    """
    t_start = time.perf_counter()
    opts = (options or DesignOptions()).checked()
    lim = (limits or Limits()).checked()
    noise = (noise or Sensor.realistic()).checked()
    if log_rate is None:
        log_rate = getattr(noise, "log_rate", 200.0)  # a deprecated SensorNoise carries one
    log_rate = float(check_positive("log_rate", log_rate))
    check_model(model)
    mj.ModelParams.checked(**{k: getattr(nominal, k) for k in ("A", "B", "C", "f", "R", "r", "sx",
                                                               "sy", "g")})
    if mass is not None:
        check_positive("mass", mass)
    if not noise.velocity_std > 0 and not noise.stamp_jitter > 0:
        raise OptionError("noise.velocity_std", noise.velocity_std, "must be > 0 (SensorNoise: "
                          "rate_std): without wheel-rate noise every plan determines the "
                          "parameters exactly")
    me = (model_error if model_error is not None else ModelError()).checked()
    with jax.enable_x64(True):
        return _design(nominal, opts, lim, model, mass, noise, log_rate, t_start, me)


def _design(nominal, opts: DesignOptions, lim: Limits, model, mass, noise, rate, t_start, me=None):
    prob = build(nominal, opts, lim, model, mass, noise, rate)
    p, d, st, targets, footprint = prob.p, prob.d, prob.st, prob.targets, prob.footprint
    K = opts.n_harmonics()
    still = np.asarray(scaled_max_usage(np.zeros((3, 2, K)), np.zeros(GRID), d, st))[0]
    if still[NAMES.index("room")] > 1.0:
        raise OptionError("start", lim.start_pose(), f"puts the footprint {footprint[0]:g} x "
                          f"{footprint[1]:g} m outside the room {lim.room[0]:g} x {lim.room[1]:g} m")
    rng = np.random.default_rng(opts.seed)
    u0 = rng.standard_normal((opts.starts, 3, 2, levels(K)[0]))
    c = scale_to_limits(u0, d, st)
    u0 = u0 * (START_FRACTION * c)[:, None, None, None]

    def judge(u):  # the criterion of the full prediction, on the log-rate grid
        sig = jitted_signals(u, d, st)[1]
        if not st.disturbance:
            return criterion(jnp.asarray(predict(sig, prob, me)[1]), opts.criterion)
        cov_z = predicted_covariance(sig, d.consts, st.setting, st.criterion_noise)
        return criterion(target_covariance(jnp.asarray(cov_z), d.Tmat, len(targets.names)),
                         opts.criterion)

    cand = optimize(u0, K, d, st, opts.steps, judge)
    crits = [c for c, *_ in cand]
    crits_start = [min(c for c, _, i, _ in cand if i == s) for s in range(opts.starts)]
    best = int(np.argmin(crits))
    full, sig = jitted_signals(cand[best][1], d, st)
    pred, _ = predict(sig, prob, me)
    path = FourierPath(*(np.asarray(x)[:, :K] for x in (full.a, full.b)), full.pose0, full.T)  # the rest: 0
    base = bases = None
    if opts.baseline:
        bases = baselines(prob, opts, model, lambda s: predict(s, prob, me)[0], seed=opts.seed + 1)
        base = bases[best_baseline(bases)].predicted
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
        baselines=bases, model_error=me,
    )
