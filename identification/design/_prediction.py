"""What a plan predicts of the fit: each target's value, relative std and 95% interval.

`predict` turns the plan's signals into the targets' covariance (``_information``: the
sandwich covariance of the fit under the full noise model, the nuisance profiled out) and each
target's `Prediction`. The interval is ``value * exp(+-q sd)`` in log coordinates, with
``q`` the t quantile of the fit's cluster-robust covariance over W - 1 windows when there are
enough windows per parameter, else the normal one (as ``identification._uncertainty`` reports).
`predict_for` predicts the same path for another robot.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

from .._uncertainty import MIN_CLUSTERS_PER_PARAM, Z95, t_quantile
from ._build import Problem, build
from ._information import predicted_covariance, target_covariance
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


def predict(sig, prob: Problem) -> tuple[dict[str, Prediction], np.ndarray]:
    """Each target's prediction from a plan's signals on the log-rate grid, and the targets'
    covariance ``cov_t`` (log coordinates) it comes from."""
    setting, nominal_v, targets = prob.st.setting, prob.nominal, prob.targets
    cov_z = predicted_covariance(sig, prob.d.consts, setting, prob.st.noise)
    cov_t = np.asarray(target_covariance(jnp.asarray(cov_z), prob.d.Tmat, len(targets.names)))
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
                noise, log_rate: float) -> dict[str, Prediction]:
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

    Returns:
        target -> `Prediction` about that robot's values.
    """
    with jax.enable_x64(True):
        n_sub = build(nominal, options, limits, model, mass, noise, log_rate).st.setting.spec.n_sub
        prob = build(robot, options, limits, model, mass, noise, log_rate, n_sub=n_sub)
        path = jax.tree.map(jnp.asarray, path)
        sig = jax.jit(signals, static_argnames=("model",))(path, prob.p, prob.d.t, model=model,
                                                          smoothing=prob.d.sharp)
        return predict(sig, prob)[0]
