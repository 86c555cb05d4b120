"""What a plan predicts of the fit: each target's value, relative std and 95% interval.

`predict` turns the plan's signals into the targets' covariance (``_information``: the
sandwich covariance of the fit under the full noise model, the nuisance profiled out) and each
target's `Prediction`. The interval is ``value * exp(+-q sd)`` in log coordinates, with
``q`` the t quantile of the fit's cluster-robust covariance over W - 1 windows when there are
enough windows per parameter, else the normal one (as ``identification._uncertainty`` reports).
A model error (``_model_error.ModelError``: an AR(1) wheel-rate error scaled by the plan's RMS
wheel rate) adds its sandwich covariance to the noise's. No target's variance is below the
white-noise posterior's (``F^-1``, with the fit's weak prior): a direction the motion does not
excite keeps the prior's std (the sandwich alone would give it none). `predict_for` predicts the same
path for another robot.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

from .._uncertainty import MIN_CLUSTERS_PER_PARAM, Z95, t_quantile
from ._build import Problem, build
from ._information import information, predicted_covariance, target_covariance, white_variance
from ._model_error import ModelError
from ._options import DesignOptions, Limits
from ._path import FourierPath
from ._signals import signals


@dataclasses.dataclass(frozen=True)
class Prediction:
    """Predicted precision of one target.

    Attributes:
        value: the nominal value.
        rel_std: standard deviation of its log (relative std).
        interval: predicted 95% interval about the nominal value.
    """

    value: float
    rel_std: float
    interval: list[float]

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "rel_std": self.rel_std, "interval95": list(self.interval)}


@functools.partial(jax.jit, static_argnames=("setting", "noise"))
def _model_error_covariance(sig, consts, setting, noise, sigma2, rho):
    """``S^-1 (sum_w J~_w^T (sigma2 R(rho) x I_4) J~_w) S^-1`` (``_model_error``), (P, P), and
    the white-noise posterior covariance ``F^-1`` (with the fit's weak prior), (P, P)."""
    F, Jt = information(sig, consts, setting, noise)
    Fi = jnp.linalg.inv(F)
    Si = Fi / white_variance(sig, noise)  # (S + the prior)^-1, as the noise's sandwich
    W, L, P = Jt.shape[0], setting.L, Jt.shape[-1]
    i = jnp.arange(L)
    R = rho ** jnp.abs(i[:, None] - i[None, :]).astype(Jt.dtype)
    J4 = Jt.reshape(W, L, 4, P)  # rows of a window: time-major, wheel inner
    meat = sigma2 * jnp.einsum("wikp,ij,wjkq->pq", J4, R, J4)
    return Si @ meat @ Si, Fi


def model_error_covariance(sig, prob: Problem, model_error: ModelError | None) -> tuple[np.ndarray, np.ndarray]:
    """The model error's covariance of the log parameters z for a plan's signals, (P, P) (zero
    without one), and the white-noise posterior covariance (P, P)."""
    rel = model_error.rel if model_error is not None else 0.0
    sigma2 = (rel * jnp.sqrt(jnp.mean(sig.dphi**2))) ** 2
    rho = model_error.rho(prob.st.setting.rate) if model_error is not None else 0.0
    cov, Fi = _model_error_covariance(sig, prob.d.consts, prob.st.setting, prob.st.noise, sigma2,
                                      jnp.asarray(rho))
    return np.asarray(cov), np.asarray(Fi)


def predict(sig, prob: Problem, model_error: ModelError | None = None) -> tuple[dict[str, Prediction], np.ndarray]:
    """Each target's prediction from a plan's signals on the log-rate grid, and the targets'
    covariance ``cov_t`` (log coordinates) it comes from; with ``model_error`` (a
    ``ModelError``, None: sensor noise only) its term added."""
    setting, nominal_v, targets = prob.st.setting, prob.nominal, prob.targets
    cov_z = predicted_covariance(sig, prob.d.consts, setting, prob.st.noise)
    cov_m, post = model_error_covariance(sig, prob, model_error)
    cov_t = np.asarray(target_covariance(jnp.asarray(cov_z + cov_m), prob.d.Tmat, len(targets.names)))
    # a direction the motion does not excite: the sandwich of the fit's weakly regularised
    # estimator gives it no variance, the estimate is the prior's; its std is the posterior's
    post_t = np.asarray(target_covariance(jnp.asarray(post), prob.d.Tmat, len(targets.names)))
    cov_t = cov_t + np.diag(np.maximum(np.diag(post_t) - np.diag(cov_t), 0.0))
    P = len(targets.free)
    q = t_quantile(0.975, setting.W - 1) if setting.W >= MIN_CLUSTERS_PER_PARAM * P else Z95
    out = {}
    for i, n in enumerate(targets.names):
        sd = float(np.sqrt(max(cov_t[i, i], 0.0)))
        v = nominal_v[n] if n in nominal_v else {"2A+C": 2 * nominal_v["A"] + nominal_v["C"],
                                                 "4B+C": 4 * nominal_v["B"] + nominal_v["C"]}[n]
        out[n] = Prediction(v, sd, [v * float(np.exp(-q * sd)), v * float(np.exp(q * sd))])
    return out, cov_t


def predict_for(path: FourierPath, nominal: mj.ModelParams, robot: mj.ModelParams,
                options: DesignOptions, limits: Limits, model: str, mass: float | None,
                noise, log_rate: float, model_error: ModelError | None = None) -> dict[str, Prediction]:
    """The predicted precision of a plan's targets for another robot following its path.

    The fit's substeps are the nominal robot's (those the plan's prediction used).

    Args:
        path: the plan's path.
        nominal: the robot the plan was designed for.
        robot: the robot that drives it (e.g. a true robot that differs from the nominal); its
            geometry should be the nominal's.
        options: the plan's design options.
        limits: the plan's limits.
        model: the model the plan was designed for.
        mass: the known mass [kg] the plan was designed with, or None.
        noise: the plan's sensor-noise model.
        log_rate: the rate the plan's log is sampled at [Hz].
        model_error: the plan's model-error term (``ModelError``), or None.

    Returns:
        target -> `Prediction` about that robot's values.
    """
    with jax.enable_x64(True):
        n_sub = build(nominal, options, limits, model, mass, noise, log_rate).st.setting.spec.n_sub
        prob = build(robot, options, limits, model, mass, noise, log_rate, n_sub=n_sub)
        path = jax.tree.map(jnp.asarray, path)
        sig = jax.jit(signals, static_argnames=("model",))(path, prob.p, prob.d.t, model=model,
                                                          smoothing=prob.d.sharp)
        return predict(sig, prob, model_error)[0]
