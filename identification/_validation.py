"""``ValidationResult``: how well a fit predicts held-out logs (``FitResult.validate``).

JSON layout (the fit JSON's ``"validation"`` block; errors in the quantities' units: wheel
rates ``dphi`` [rad/s], body velocities ``vx``, ``vy`` [m/s], ``wz`` [rad/s])::

    {"baseline": "nominal" | "--from-fit FILE" | ...,
     "values": {"baseline": {name: value}, "identified": {name: value}},
     "horizons": [{"horizon_s": 1.0 | 5.0 | null (free run), "windows", "samples",
                   "baseline": {"dphi": {"rms", "p95"}, "vx", "vy", "wz"},
                   "identified": {...},
                   "noise_rms": {"dphi", "vx", "vy", "wz"},
                   "noise_explains": {"baseline": {"dphi", ...}, "identified": {...}}}],
     "logs": [{"log", "duration_s", "rate_noise_std", "effort_noise_std", "horizons": [...]}],
     "warnings": [...]}

``horizons`` pools every held-out log; ``logs`` has each one's own.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

QUANTITIES = ("dphi", "vx", "vy", "wz")
UNITS = {"dphi": "rad/s", "vx": "m/s", "vy": "m/s", "wz": "rad/s"}
LABELS = {"dphi": "wheel rates", "vx": "vx", "vy": "vy", "wz": "wz"}


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclasses.dataclass(frozen=True)
class Errors:
    """Simulation error of one quantity: RMS and 95th percentile of ``|simulated - measured|``.

    Attributes:
        rms: root mean square (units of the quantity). p95: 95th percentile of the absolute
            error. Both NaN where there were no samples.
    """

    rms: float
    p95: float

    def to_dict(self) -> dict[str, float | None]:
        return {"rms": _num(self.rms), "p95": _num(self.p95)}


@dataclasses.dataclass(frozen=True)
class HorizonValidation:
    """The errors of one horizon.

    Attributes:
        horizon_s: window length [s] (each window restarted from the measured state), or None
            for the free run (one window from the first sample).
        windows: complete windows simulated.
        samples: samples they hold.
        errors: ``"baseline"`` / ``"identified"`` -> quantity (``"dphi"``, ``"vx"``, ``"vy"``,
            ``"wz"``) -> `Errors`.
        noise_rms: quantity -> RMS error the sensor noise alone explains (the rates' white
            noise and the response of the model to the effort noise).
    """

    horizon_s: float | None
    windows: int
    samples: int
    errors: dict[str, dict[str, Errors]]
    noise_rms: dict[str, float]

    @property
    def label(self) -> str:
        return "free run" if self.horizon_s is None else f"{self.horizon_s:g} s"

    def noise_explains(self, which: str = "identified", quantity: str = "dphi") -> float:
        """Fraction (0-1) of the mean-square error of ``which`` that the sensor noise explains."""
        rms = self.errors[which][quantity].rms
        if not (rms > 0 and math.isfinite(rms)):
            return math.nan
        return min(1.0, self.noise_rms[quantity] ** 2 / rms**2)

    def to_dict(self) -> dict[str, Any]:
        return {
            "horizon_s": self.horizon_s, "windows": self.windows, "samples": self.samples,
            **{w: {q: e.to_dict() for q, e in d.items()} for w, d in self.errors.items()},
            "noise_rms": {q: _num(v) for q, v in self.noise_rms.items()},
            "noise_explains": {w: {q: _num(self.noise_explains(w, q)) for q in QUANTITIES}
                               for w in self.errors},
        }


@dataclasses.dataclass(frozen=True)
class LogValidation:
    """One held-out log's validation.

    Attributes:
        log: its source. duration_s: its length [s]. rate_noise_std: its estimated wheel-rate
            noise [rad/s] (``noise_std``). effort_noise_std: its estimated effort noise [effort
            units]. horizons: [`HorizonValidation`][identification.HorizonValidation] per horizon, the free run last.
    """

    log: str
    duration_s: float
    rate_noise_std: float
    effort_noise_std: float
    horizons: tuple[HorizonValidation, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"log": self.log, "duration_s": self.duration_s,
                "rate_noise_std": _num(self.rate_noise_std),
                "effort_noise_std": _num(self.effort_noise_std),
                "horizons": [h.to_dict() for h in self.horizons]}


@dataclasses.dataclass(frozen=True)
class ValidationResult:
    """How well a fit predicts logs it has not seen ([`FitResult.validate`][identification.FitResult.validate]).

    Attributes:
        baseline: what the first column is: ``"nominal"`` (the nominal robot), or the label
            given (``"--from-fit FILE"``).
        baseline_values: the baseline's parameter values simulated (physical units).
        identified_values: the identified parameter values simulated (physical units).
        logs: per held-out log (`LogValidation`).
        horizons: the errors pooled over all held-out logs ([`HorizonValidation`][identification.HorizonValidation] per
            horizon, the free run last).
        warnings: e.g. a log shorter than a horizon.
        plot_data: the first log's times, measured and simulated rates (for the figure).
    """

    baseline: str
    baseline_values: dict[str, float]
    identified_values: dict[str, float]
    logs: tuple[LogValidation, ...]
    horizons: tuple[HorizonValidation, ...]
    warnings: list[str]
    plot_data: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def horizon(self, horizon_s: float | None) -> HorizonValidation:
        """The pooled errors of horizon ``horizon_s`` [s] (None: the free run).

        Raises:
            KeyError: no such horizon was validated.
        """
        for h in self.horizons:
            if (h.horizon_s is None and horizon_s is None) or (
                    h.horizon_s is not None and horizon_s is not None
                    and abs(h.horizon_s - horizon_s) < 1e-9):
                return h
        raise KeyError(horizon_s)

    def rms(self, horizon_s: float | None = 5.0, which: str = "identified",
            quantity: str = "dphi") -> float:
        """Pooled RMS error of ``quantity`` ('dphi', 'vx', 'vy', 'wz') of ``which``
        ('baseline' or 'identified') at ``horizon_s`` [s] (None: the free run)."""
        return self.horizon(horizon_s).errors[which][quantity].rms

    def summary(self) -> str:
        """The table the CLI prints: per horizon and quantity, RMS and p95 of the baseline and
        of the identified parameters, and how much of the error the sensor noise explains."""
        names = ", ".join(f"{v.log} ({v.duration_s:.3g} s)" for v in self.logs)
        noise = ", ".join(f"{v.rate_noise_std:.3g}" for v in self.logs)
        b = self.baseline if len(self.baseline) <= 10 else "baseline"
        lines = [f"validation on {len(self.logs)} held-out log(s): {names}; rate noise {noise} rad/s"
                 + ("" if b == self.baseline else f"; baseline: {self.baseline}"),
                 f"  {'horizon':9s} {'quantity':18s} {b + ' RMS':>14s} {'p95':>10s} "
                 f"{'identified RMS':>15s} {'p95':>10s} {'noise RMS':>10s} {'noise explains':>15s}"]
        lines.append("  " + "-" * (len(lines[-1]) - 2))
        for h in self.horizons:
            head = f"{h.label} ({h.windows})" if h.horizon_s is not None else h.label
            for i, q in enumerate(QUANTITIES):
                eb, ei = h.errors["baseline"][q], h.errors["identified"][q]
                frac = h.noise_explains("identified", q)
                pct = f"{100 * frac:.0f}%" if math.isfinite(frac) else "-"
                lines.append(f"  {head if i == 0 else '':9s} {LABELS[q] + ' [' + UNITS[q] + ']':18s} "
                             f"{eb.rms:14.4g} {eb.p95:10.4g} {ei.rms:15.4g} {ei.p95:10.4g} "
                             f"{h.noise_rms[q]:10.4g} {pct:>15s}")
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout of the module docstring, as Python objects."""
        return {"baseline": self.baseline,
                "values": {"baseline": dict(self.baseline_values),
                           "identified": dict(self.identified_values)},
                "horizons": [h.to_dict() for h in self.horizons],
                "logs": [v.to_dict() for v in self.logs],
                "warnings": list(self.warnings)}


def plot_validation(fig, v: ValidationResult) -> None:
    """Draw a validation on a matplotlib (sub)figure: the first held-out log's body velocities
    measured and simulated in the windows nearest 5 s (baseline and identified), and the RMS
    errors per horizon beside the noise level."""
    import numpy as np

    d = v.plot_data
    axes = fig.subplots(2, 3)
    J = d["J"]  # J_od (3, 4), (2.16)-(2.18)
    t = d["t"]
    for i, (q, ax) in enumerate(zip(QUANTITIES[1:], axes[0], strict=True)):
        ax.plot(t, d["measured"] @ J[i], ".", color="0.6", ms=1.0, label="measured")
        ax.plot(t, d["baseline"] @ J[i], "-", color="C1", lw=0.8, label=v.baseline)
        ax.plot(t, d["identified"] @ J[i], "-", color="C0", lw=0.8, label="identified")
        ax.set_ylabel(f"{q} [{UNITS[q]}]")
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(loc="upper right", fontsize=7)
    axes[0, 1].set_title(f"held-out {v.logs[0].log}: {d['horizon_s']:g} s windows from the measured state",
                         fontsize=9)
    x = np.arange(len(v.horizons))
    for ax, qs, title in ((axes[1, 0], ("dphi",), "wheel rates"), (axes[1, 1], ("vx", "vy"), "vx, vy"),
                          (axes[1, 2], ("wz",), "wz")):
        for j, q in enumerate(qs):
            off = (j - (len(qs) - 1) / 2) * 0.4
            for k, (w, c) in enumerate((("baseline", "C1"), ("identified", "C0"))):
                vals = [h.errors[w][q].rms for h in v.horizons]
                ax.bar(x + off + (k - 0.5) * 0.4 / len(qs), vals, 0.4 / len(qs), color=c,
                       label=(v.baseline if w == "baseline" else w) if j == 0 else None)
            ax.plot(x + off, [h.noise_rms[q] for h in v.horizons], "k_", ms=12,
                    label="noise" if j == 0 else None)
        ax.set_xticks(x, [h.label for h in v.horizons])
        ax.set_yscale("log")
        ax.set_ylabel(f"RMS error, {title} [{UNITS[qs[0]]}]")
        if len(qs) > 1:
            ax.set_title("each horizon: vx left, vy right; black: noise", fontsize=8)
    axes[1, 0].legend(fontsize=7)
