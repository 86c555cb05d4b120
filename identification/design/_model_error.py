"""The model-error term of a prediction: what a plant unlike the model adds to the residuals.

On a real robot (or the MuJoCo plant, whose rollers slip and whose contacts are soft) the
fitted model does not reproduce the wheel rates exactly: the residuals hold, beside the
sensor noise, a model error that is correlated in time. The fit's cluster-robust intervals
see it; a prediction from the sensor noise alone does not. The prediction models it as an
AR(1) error added to every wheel's rate, independent between wheels and windows:

    e_m(t_k) = rho e_m(t_{k-1}) + ...,   std sigma_m = rel x RMS(dphi of the plan),
    rho = exp(-1 / (rate x corr_time)),

so it grows with the motion, as the slip does. Its contribution to the covariance of the log
parameters is the sandwich ``S^-1 (sum_w J~_w^T (sigma_m^2 R(rho) x I_4) J~_w) S^-1``, with the
profiled window sensitivities ``J~_w`` of ``_information`` and ``R(rho)_ij = rho^|i - j|``,
added to the noise's covariance (``_prediction``).

`ModelError.from_fit` takes it from an earlier fit of the robot (the ``fit`` block of
``identify --json``): model-error variance = RMS residual^2 - what both noises explain,
``rel`` = its root over the RMS of the measured wheel rates (``RMS residual / sqrt(1 - R^2)``),
its lag-1 autocorrelation = the residuals' less the effort noise's response (taken as smooth,
lag-1 correlation 1; the rate noise as white) over the model error's share of the residual
variance. Without a fit the default is the one measured on the
project's MuJoCo plant with rollers (``benchmarks/design_plant.py``: 20 robots tracking a 20 s
plan in closed loop): ``DEFAULT_REL`` 1%, ``DEFAULT_CORR_TIME`` 50 ms. With it the fits' std of
B and C there is 0.83-1.8x the predicted one (median 1.15 and 1.09); that of f is 4-6.6x: the
friction's error at the wheels' reversals acts in the torque, which a wheel-rate term spreads
over every target (``--calibrate`` fits the term: 0.97%, 100 ms).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

from mecanum_jax import DataError, OptionError

DEFAULT_REL = 0.01  # [1] model-error std over the RMS wheel rate, MuJoCo plant (benchmarks/design_plant.py)
DEFAULT_CORR_TIME = 0.05  # [s] its correlation time, MuJoCo plant (benchmarks/design_plant.py)
DEFAULT_SOURCE = "default (measured on the MuJoCo plant with rollers)"


@dataclasses.dataclass(frozen=True)
class ModelError:
    """An AR(1) wheel-rate model error, scaled by the plan's RMS wheel rate (module docstring).

    Attributes:
        rel: its std over the RMS wheel rate of the plan [1] (0: none, sensor noise only).
        corr_time: its correlation time [s].
        source: where the numbers come from, in words.

    Examples:
        >>> from identification import ModelError
        >>> ModelError(rel=0.02, corr_time=0.1).checked().rel
        0.02
    """

    rel: float = DEFAULT_REL
    corr_time: float = DEFAULT_CORR_TIME
    source: str = DEFAULT_SOURCE

    def checked(self) -> ModelError:
        """The term, its numbers checked (finite, ``rel >= 0``, ``corr_time > 0``).

        Raises:
            OptionError: a number out of range (one line naming it).
        """
        for name, low_ok in (("rel", True), ("corr_time", False)):
            v = getattr(self, name)
            if (not isinstance(v, int | float) or not math.isfinite(v) or v < 0
                    or (v == 0 and not low_ok)):
                raise OptionError(f"model_error.{name}", v, "must be finite and " + (">= 0" if low_ok else "> 0"))
        return self

    @classmethod
    def none(cls) -> ModelError:
        """No model error: the prediction counts the sensor noise only."""
        return cls(0.0, DEFAULT_CORR_TIME, "none (sensor noise only)")

    def rho(self, rate: float) -> float:
        """Lag-1 correlation at ``rate`` [Hz]."""
        return math.exp(-1.0 / (rate * self.corr_time))

    def describe(self) -> str:
        """One line: what the prediction assumes of the model error."""
        if self.rel == 0:
            return "model error: none (sensor noise only)"
        return (f"model error: {100 * self.rel:.3g}% of the RMS wheel rate, correlation time "
                f"{1000 * self.corr_time:.3g} ms ({self.source})")

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON types."""
        return {"rel": self.rel, "corr_time_s": self.corr_time, "source": self.source}

    @classmethod
    def from_fit(cls, fit: Any, fallback: ModelError | None = None) -> ModelError:
        """The model error an earlier fit of the robot saw (module docstring).

        Args:
            fit: a ``FitResult``, the ``identify --json`` dict, or the path of that JSON.
            fallback: what to return when the fit holds no residual level (a JSON with the
                parameters only), its source saying so; None: refuse.

        Raises:
            DataError: the fit holds no residual level and there is no fallback (one line naming
                what is missing), or the file is not JSON.
        """
        source = "fit"
        if isinstance(fit, str | os.PathLike):
            source = f"fit {os.fspath(fit)}"
            try:
                with open(fit, encoding="utf-8") as fh:
                    fit = json.load(fh)
            except (OSError, ValueError) as e:
                raise DataError(f"{os.fspath(fit)}: not a fit JSON ({e})") from None
        f = fit.get("fit") if isinstance(fit, dict) else getattr(fit, "fit", None)
        if f is not None and not isinstance(f, dict):
            f = f.to_dict() if hasattr(f, "to_dict") else dict(f)
        need = ("rms_rate_error", "residual_vs_expected", "residual_autocorrelation", "r2", "samples",
                "windows", "window_s")
        if not isinstance(f, dict) or any(not isinstance(f.get(k), int | float) for k in need):
            if fallback is not None:
                return dataclasses.replace(fallback, source=f"{fallback.source}; {source} holds no residuals")
            raise DataError(f"{source}: no fit block with {', '.join(need)} (an `identify --json` result)")
        rms, ratio, ac, r2 = (float(f[k]) for k in need[:4])
        rate = float(f["samples"]) / max(float(f["windows"]) * float(f["window_s"]), 1e-12)
        expected = rms / ratio if ratio > 0 else rms
        m2 = max(rms**2 - expected**2, 0.0)
        eff = f.get("effort_noise_response")  # the effort noise's response: smooth (lag-1 ~ 1)
        eff2 = float(eff) ** 2 if isinstance(eff, int | float) and math.isfinite(eff) else 0.0
        signal = rms / math.sqrt(max(1.0 - r2, 1e-300))
        if m2 <= 0 or not math.isfinite(signal):
            return cls(0.0, DEFAULT_CORR_TIME, f"{source}: residuals at the noise level, no model error")
        rho = min(max((ac * rms**2 - min(eff2, expected**2)) / m2, 1e-6), 0.9999)
        return cls(math.sqrt(m2) / signal, -1.0 / (rate * math.log(rho)), source)
