"""``FitResult``: estimates with intervals, the identifiability verdict, fit metrics, JSON, table.

JSON layout (values and intervals in physical units; read back by
``mecanum_jax.internal.read_result_file``)::

    {"kind": "fit", "model", "geometry", "units",
     "params": {"A": {"value", "std", "ci95", "identified"}, "B", "C", "f", [nuisance: "kt",
                "bias1".., "b".., "gain1".., per-wheel "f1".."f4"]},
     "combinations": {"2A+C", "4B+C", "Nf"},
     "covariance": {"names", "matrix"},   # identified fitted quantities only
     "fit": {metrics, verdict, truth, ...},
     "warnings": [...],
     "validation": {...},                 # after validate(): ``_validation``'s layout
     "structure": {...}}                  # after a structure search: ``_structure``'s table

Parameters not identified by the log carry ``"identified": false`` with ``std`` and ``ci95``
null and a ``"reason"``: their value is the starting guess (or the prior's proportion), not an
estimate; one the fit ran to an extreme value of (``_extremes``) has ``"value": null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from typing import Any

import jax
import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import atomic_write

from ._assumptions import assumption_lines
from ._context import FitContext
from ._inputs import as_logs
from ._params import UNITS
from ._residual_plot import plot_residual_tests
from ._validate import validate_fit
from ._validation import ValidationResult, plot_validation


@dataclasses.dataclass
class Estimate:
    """One estimated quantity.

    Attributes:
        value: estimate (physical units: [kg m^2] for A, B, C, [m] for f, [N m] for Nf).
        std: standard deviation (same unit), None if not identified.
        ci95: 95% interval [lo, hi] (same unit), None if not identified.
        identified: whether the log determines it.
        truth: true value when the log says (simulated logs).
        fixed: held at a given value (``fix=``, ``mass=``).
        rel_std: std / |value| in the fit's coordinates (inf where undetermined).
        reason: why it is not identified (None when it is).
        extreme: the fit ran to an extreme value of it (a symptom of a model that does not
            describe the log): ``value`` is NaN, null in the JSON, ``-`` in the table (the
            value the fit reached is in ``fit.fitted_values`` and ``model_params``).
    """

    value: float
    std: float | None
    ci95: list[float] | None
    identified: bool
    truth: float | None = None
    fixed: bool = False
    rel_std: float = math.inf
    reason: str | None = None
    extreme: bool = False

    def to_dict(self) -> dict[str, Any]:
        d = {"value": None if self.extreme else self.value, "std": self.std, "ci95": self.ci95,
             "identified": self.identified}
        if self.fixed:
            d["fixed"] = True
        if self.reason is not None and not self.identified:
            d["reason"] = self.reason
        return d

    def covers_truth(self) -> bool | None:
        if self.truth is None or self.ci95 is None:
            return None
        return bool(self.ci95[0] <= self.truth <= self.ci95[1])


@dataclasses.dataclass(frozen=True)
class FitMetrics:
    """How well the fit went (``FitResult.fit``; the JSON's ``fit`` block, key by key).

    Also readable as a mapping (``r.fit["misfit"]``), as the plain dict it replaces was.

    Attributes:
        rms_rate_error: RMS wheel-rate residual [rad/s].
        r2: coefficient of determination of the wheel rates [1].
        noise_std: wheel-rate sensor noise [rad/s].
        residual_vs_noise: RMS residual over the sensor noise [1].
        effort_noise_response: wheel-rate error the effort noise causes [rad/s].
        residual_vs_expected: RMS residual over what both noises explain [1].
        misfit: whether the residuals are far above what the noise explains.
        residual_variance_ratio: variance of the residuals over the model's expectation [1].
        residual_autocorrelation: lag-1 autocorrelation of the residuals [1].
        covariance_method: how the covariance was computed (cluster-robust jackknife, ...).
        interval_inflation: per parameter, the factor the correlated residuals widen its
            interval by [1].
        iterations: solver iterations, all stages.
        converged: whether the solver converged.
        time_s: wall time of the fit [s].
        method: the solver ('lm', 'lbfgs', 'adam').
        windows: number of shooting windows.
        window_s: length of a window [s].
        substeps: RK4 substeps per sample.
        smoothing: the final friction sharpness [s/rad].
        hold: how the effort acted between samples ('zoh', 'linear').
        logs: the logs fitted.
        samples: number of samples fitted.
        fisher_directions: the Fisher information's directions, weakest first.
        verdict: the verdict lines.
        truth: true values (simulated logs), or None.
        initial: the closed-form estimate, or None.
        fitted_values: every parameter's value (physical units).
        cost_history: the last 50 costs.
        excitation_rms: RMS modal wheel rates [rad/s].
        covariance_all: covariance of the identified quantities with the nuisance ones.
        wheel_rms_error: (4,) RMS residual per wheel [rad/s].
        effort_channels: per-wheel effort scales of a misfit (``_diagnosis``), or None.
        unreliable: why the data cannot be trusted (``_checks``).
        residual_tests: the residual analysis (``_residuals.ResidualTests``: per wheel the
            residuals' autocorrelation and cross-correlations with the effort, its rate and the
            friction's sign, each test's statistic, threshold and pass/fail, and ``passed``).
        assumptions: what the fit held exact and each target's sensitivity to it
            (``_assumptions``), or None.
    """

    rms_rate_error: float
    r2: float
    noise_std: float
    residual_vs_noise: float
    effort_noise_response: float
    residual_vs_expected: float
    misfit: bool
    residual_variance_ratio: float
    residual_autocorrelation: float
    covariance_method: str
    interval_inflation: dict[str, float]
    iterations: int
    converged: bool
    time_s: float
    method: str
    windows: int
    window_s: float
    substeps: int
    smoothing: float
    hold: str
    logs: list[str]
    samples: int
    fisher_directions: list[dict]
    verdict: list[str]
    truth: dict[str, float] | None
    initial: dict[str, float] | None
    fitted_values: dict[str, float]
    cost_history: list[float]
    excitation_rms: dict[str, float]
    covariance_all: dict[str, Any]
    wheel_rms_error: list[float]
    effort_channels: dict[str, Any] | None
    unreliable: list[str]
    residual_tests: Any = None
    assumptions: dict[str, Any] | None = None

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __contains__(self, key: object) -> bool:
        return key in self.keys()

    def get(self, key: str, default: Any = None) -> Any:
        return getattr(self, key) if key in self.keys() else default

    def keys(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self)]

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.keys()}


@dataclasses.dataclass
class FitResult:
    """Result of [`identification.fit`][identification.fit].

    Attributes:
        model: the model fitted ('paper' or 'rolling').
        model_reason: why it was chosen.
        geometry: R, r, sx, sy [m].
        params: A, B, C, f and nuisance parameters (``Estimate``).
        combinations: 2A+C, 4B+C, Nf (``Estimate``).
        covariance_names: the identified fitted quantities, in the order of ``covariance``.
        covariance: their covariance (physical units).
        fit: the [`FitMetrics`][identification.FitMetrics].
        verdict: human-readable identifiability and misfit statements.
        warnings: messages gathered on the way.
        model_params: the estimate as ``mecanum_jax.ModelParams`` (effort scale and bias
            excluded), ready for ``simulate``.
        regression: the closed-form initial estimate (names -> value), if computed.
        plot_data: times, measured and simulated wheel rates of every window (for ``plot``).
        validation: the last [`validate`][identification.FitResult.validate]'s result (a ``ValidationResult``), or None.
        structure: the structure search of this fit (``identification.StructureSearch``:
            the extensions tried where the model misfits), or None.
        context: what [`validate`][identification.FitResult.validate] needs of the fit (model, sharpness, substeps,
            values, the nominal robot, the training logs' digests; internal, not in the JSON).
    """

    model: str
    model_reason: str
    geometry: dict[str, float]
    params: dict[str, Estimate]
    combinations: dict[str, Estimate]
    covariance_names: list[str]
    covariance: np.ndarray
    fit: FitMetrics
    verdict: list[str]
    warnings: list[str]
    model_params: mj.ModelParams
    regression: dict[str, float] | None
    plot_data: dict[str, np.ndarray]
    validation: ValidationResult | None = None
    structure: Any = None
    context: FitContext | None = dataclasses.field(default=None, repr=False, compare=False)

    def validate(self, logs, *, baseline: Any = None, horizons=(1.0, 5.0),
                 baseline_label: str | None = None) -> ValidationResult:
        """Simulation error of the fit on held-out logs, beside a baseline's.

        Each log is simulated with the fitted model (its friction sharpness, substeps, effort
        scale, bias, delay) driven by the log's own measured effort, in windows of each horizon
        restarted from the measured (smoothed) wheel rates, and in a free run from the first
        sample; the errors of the wheel rates and of the body velocities (2.16)-(2.18) are
        reported as RMS and 95th percentile, for the identified parameters and the baseline,
        with the part the sensor noise explains (``identification._validate``).

        Args:
            logs: held-out [`mecanum_jax.logs.Log`][mecanum_jax.logs.Log] (one or several), read as the
                training logs were, or paths to them (read with ``read_log``'s defaults).
            baseline: the parameters beside the identified ones: None for the nominal robot
                (the fit's starting robot: the paper's unless ``init`` said otherwise, with the
                known ``mass`` and ``fix`` values), or a dict of values (``A``, ``B``, ``C``
                [kg m^2], ``f`` [m] or ``Nf`` [N m], ``kt``; e.g. an earlier fit's) or a
                ``ModelParams``; parameters it lacks keep the nominal values.
            horizons: window lengths [s], whole multiples of the shortest (default 1 and 5).
            baseline_label: how the table and JSON name the baseline (default 'nominal', or
                'baseline' for a given one).

        Returns:
            The [`ValidationResult`][identification.ValidationResult] (also kept in `validation`,
            and written by [`to_json`][identification.FitResult.to_json], [`summary`][identification.FitResult.summary]
            and [`plot`][identification.FitResult.plot]).

        Raises:
            TypeError: ``logs`` is neither logs nor paths.
            DataError: a held-out log holding the same data as a training log (equal digests),
                of another geometry, mass or effort kind, or unusable (``fit``'s checks).
            OptionError: bad horizons or baseline values.

        Examples:
            A robot that is not the nominal one, fitted on one run and judged on another:

            >>> import dataclasses
            >>> import identification as idf
            >>> import mecanum_jax as mj
            >>> paper = mj.ModelParams.paper()
            >>> robot = dataclasses.replace(paper, A=paper.A * 1.25, C=paper.C * 1.1)
            >>> result = idf.fit(idf.synthetic_log(robot, duration=10.0, seed=0))
            >>> v = result.validate(idf.synthetic_log(robot, duration=10.0, seed=1))  # the held-out run
            >>> v.rms(5.0, "identified") < v.rms(5.0, "baseline")  # 5 s wheel-rate error [rad/s]
            True
        """
        logs = as_logs(logs)
        if self.context is None:
            raise TypeError("this FitResult was not made by identification.fit: nothing to validate")
        with jax.enable_x64(True):
            self.validation = validate_fit(self.context, logs, baseline, horizons, baseline_label)
        return self.validation

    @property
    def misfit(self) -> bool:
        return bool(self.fit["misfit"])

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout of the module docstring, as Python objects."""
        extreme = {k for k, e in {**self.params, **self.combinations}.items() if e.extreme}
        return {
            "kind": "fit",
            "model": self.model,
            "geometry": self.geometry,
            "units": UNITS,
            "params": {k: v.to_dict() for k, v in self.params.items()},
            "combinations": {k: v.to_dict() for k, v in self.combinations.items()},
            "covariance": {"names": self.covariance_names,
                           "matrix": np.asarray(self.covariance).tolist()},
            "fit": jsonable(self.fit.to_dict() | {"fitted_values": {  # no extreme value as a number
                k: None if k in extreme else v for k, v in self.fit.fitted_values.items()}}),
            "warnings": list(self.warnings),
            **({"validation": jsonable(self.validation.to_dict())} if self.validation else {}),
            **({"structure": self.structure.to_dict()} if self.structure is not None else {}),
        }

    def to_json(self, indent: int = 2) -> str:
        """JSON text (``json.dumps`` of [`to_dict`][identification.FitResult.to_dict]); no NaN or infinity in it."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def summary(self) -> str:
        """A table of the estimates, the verdict and the fit metrics."""
        has_truth = any(e.truth is not None for e in {**self.params, **self.combinations}.values())
        head = f"{'':6s} {'value':>12s} {'std':>10s} {'95% interval':>27s}"
        head += f" {'truth':>12s}" if has_truth else ""
        head += "  identified"
        lines = [f"model: {self.model} ({self.model_reason})", head, "-" * len(head)]

        def row(name, e: Estimate):
            std = f"{e.std:10.3e}" if e.std is not None else f"{'-':>10s}"
            ci = (f"[{e.ci95[0]:11.4e}, {e.ci95[1]:11.4e}]" if e.ci95 is not None else f"{'-':>27s}")
            value = f"{e.value:12.5e}" if not e.extreme else f"{'-':>12s}"  # no absurd number
            s = f"{name:6s} {value} {std} {ci:>27s}"
            if has_truth:
                s += f" {e.truth:12.5e}" if e.truth is not None else f" {'':12s}"
            s += "  " + ("fixed" if e.fixed else "yes" if e.identified else
                         "NO (ran to an extreme)" if e.extreme else "NO")
            return s

        for k, e in self.params.items():
            lines.append(row(k, e))
        lines.append("-" * len(head))
        for k, e in self.combinations.items():
            lines.append(row(k, e))
        f = self.fit
        lines.append("")
        lines += [f"verdict: {v}" for v in self.verdict]
        lines.append(
            f"fit: RMS wheel-rate error {f['rms_rate_error']:.4g} rad/s, R^2 {f['r2']:.6f}, "
            f"residual / sensor noise {f['residual_vs_expected']:.3g} (the verdict's figure: the "
            f"rate noise {f['noise_std']:.3g} rad/s with the effort noise through the model "
            f"{f['effort_noise_response']:.3g} rad/s; over the rate noise alone "
            f"{f['residual_vs_noise']:.3g}), lag-1 autocorrelation {f['residual_autocorrelation']:.2f}")
        lines.append(
            f"     {f['iterations']} iterations ({f['method']}), {f['time_s']:.2f} s, "
            f"{f['windows']} windows of {f['window_s']:g} s, {f['substeps']} RK4 substeps/sample, "
            f"smoothing {f['smoothing']:g}, effort hold {f['hold']}, "
            f"intervals {f['covariance_method']}")
        if f.get("residual_tests") is not None:
            lines.append(f"     {f['residual_tests'].summary()}")
        lines += assumption_lines(f.get("assumptions"))
        lines += [f"warning: {w}" for w in self.warnings]
        if self.structure is not None and self.structure.summary():
            lines.append(self.structure.summary())
        if self.validation is not None:
            lines.append(self.validation.summary())
        return "\n".join(lines)

    def plot(self, path) -> None:
        """Figure of measured vs simulated wheel rates and the residuals, written atomically
        (``mecanum_jax.internal.atomic_write``; the format from the suffix, PNG by default)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        d = self.plot_data
        rt = self.fit.get("residual_tests")
        if self.validation is None and rt is None:
            fig, axes = plt.subplots(4, 2, figsize=(9, 6.75), sharex=True)
            top = fig
        else:  # the fit on top, the residual tests and the held-out validation below
            ratios = [9] + [3] * (rt is not None) + [6] * (self.validation is not None)
            fig = plt.figure(figsize=(9, 0.75 * sum(ratios)), layout="constrained")
            top, *below = fig.subfigures(len(ratios), 1, height_ratios=ratios)
            axes = top.subplots(4, 2, sharex=True)
            if rt is not None:
                plot_residual_tests(below.pop(0), rt)
            if self.validation is not None:
                plot_validation(below[0], self.validation)
        for i in range(4):
            for w in range(d["t"].shape[0]):
                t = d["t"][w]
                axes[i, 0].plot(t, d["measured"][w, :, i], ".", color="0.6", ms=1.5,
                                label="measured" if w == 0 else None)
                axes[i, 0].plot(t, d["simulated"][w, :, i], "-", color="C0", lw=1,
                                label="simulated" if w == 0 else None)
                axes[i, 1].plot(t, d["measured"][w, :, i] - d["simulated"][w, :, i], color="C3", lw=0.7)
            axes[i, 0].set_ylabel(f"dphi{i + 1} [rad/s]")
            axes[i, 1].set_ylabel("residual [rad/s]")
        axes[0, 0].legend(loc="upper right")
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        top.suptitle(f"{self.model} model fit: RMS error {self.fit['rms_rate_error']:.3g} rad/s, "
                     f"R^2 {self.fit['r2']:.5f}")
        if self.validation is None and rt is None:
            fig.tight_layout()
        fmt = pathlib.Path(path).suffix.lstrip(".").lower() or "png"
        try:
            with atomic_write(path, "wb") as fh:
                fig.savefig(fh, format=fmt, dpi=147)  # 1320 px wide; text legible at 700 px
        finally:
            plt.close(fig)


def jsonable(x: Any) -> Any:
    """``x`` with NumPy scalars and arrays made Python numbers and lists, tuples made lists, keys
    made strings, and NaN or infinity made None (what ``json.dumps(allow_nan=False)`` takes)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if dataclasses.is_dataclass(x) and hasattr(x, "to_dict"):  # e.g. the residual tests
        return jsonable(x.to_dict())
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    return x


