"""``ExcitationPlan``: a designed reference motion, what it costs the robot, what it buys the fit.

The plan's arrays are on the log-rate grid of the design (``design_excitation(log_rate=)``); the world
pose is in room coordinates (the room spans [0, length] x [0, width], the start pose as given).
Writers: [`ExcitationPlan.to_json`][identification.ExcitationPlan.to_json],
    [`ExcitationPlan.write_csv`][identification.ExcitationPlan.write_csv]; the MCAP that a ROS 2
robot plays is written by ``mecanum_jax.logs.write_plan`` (``mecanum-jax excite --out``), with
[`ExcitationPlan.metadata`][identification.ExcitationPlan.metadata] as its metadata record.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from typing import Any

import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import write_text
from mecanum_jax.logs import Sensor

from .._uncertainty import Z95
from ._baseline import Baseline, best_baseline, keeps_limits
from ._model_error import ModelError
from ._options import DesignOptions, Limits
from ._path import FourierPath
from ._plot import plot_plan
from ._prediction import Prediction, predict_for
from ._targets import Targets


@dataclasses.dataclass(frozen=True)
class ExcitationPlan:
    """A designed excitation (returned by [`identification.design_excitation`][identification.design_excitation]).

    Attributes:
        t: (N,) time [s].
        pose: (N, 3) world x, y [m], yaw [rad] (room coordinates).
        v_body: (N, 3) body-frame v_x, v_y [m/s], w_z [rad/s]: the commands to play.
        dphi: (N, 4) wheel rates [rad/s] (inverse kinematics (2.9)).
        tau: (N, 4) torques [N m] the nominal robot needs (inverse dynamics (3.28) with
            friction).
        acc: (N, 3) world acceleration of the pose [m/s^2, rad/s^2].
        path: the `FourierPath` (a reference with ``kinematics(t)``).
        nominal: the nominal ModelParams.
        model: the model designed for.
        mass: known mass [kg] or None.
        targets: what the plan makes identifiable, and why (``Targets``).
        predicted: target -> `Prediction` of the fit of this plan's log.
        baseline: target -> `Prediction` of the best baseline (``baselines``), or None.
        usage: limit -> {'used', 'allowed', 'fraction', 'unit'} (largest over the samples).
        limits: the limits it was designed with.
        footprint: the robot's outline L x W [m].
        noise: the sensor-noise model of the prediction.
        options: the design options.
        criterion_value: the criterion at the plan.
        start_criteria: each start's criterion.
        notes: targets the plan cannot identify within the limits, said.
        elapsed: design time [s].
        log_rate: the rate the plan's log is sampled at [Hz] (its grid).
        baselines: name -> ``Baseline``: what a user would drive instead ('random': random
            plans of a rich family at a limit, 'multisine': a torque multisine at the torque
            limit's peak in open loop, 'paper': the paper's test trajectory), or None.
        model_error: the model-error term the prediction includes (``ModelError``), or None
            (sensor noise only).
    """

    t: np.ndarray
    pose: np.ndarray
    v_body: np.ndarray
    dphi: np.ndarray
    tau: np.ndarray
    acc: np.ndarray
    path: FourierPath
    nominal: mj.ModelParams
    model: str
    mass: float | None
    targets: Targets
    predicted: dict[str, Prediction]
    baseline: dict[str, Prediction] | None
    usage: dict[str, dict[str, Any]]
    limits: Limits
    footprint: tuple[float, float]
    noise: Sensor
    options: DesignOptions
    criterion_value: float
    start_criteria: list[float]
    notes: list[str]
    elapsed: float
    log_rate: float = 200.0
    baselines: dict[str, Baseline] | None = None
    model_error: ModelError | None = None

    @property
    def duration(self) -> float:
        """Length of the plan [s]."""
        return float(self.t[-1] - self.t[0])

    def worst_rel_std(self, which: str = "plan") -> float:
        """The largest predicted relative std over the targets ('plan', 'baseline': the best
        baseline, or a baseline's name: 'random', 'multisine', 'paper')."""
        if which in (self.baselines or {}):
            return self.baselines[which].worst_rel_std()
        pred = self.predicted if which == "plan" else self.baseline
        if not pred:
            return math.nan
        return max(p.rel_std for p in pred.values())

    def to_dict(self) -> dict[str, Any]:
        """Everything but the arrays, as plain JSON types (the ``--json`` file's content)."""
        n = self.nominal
        return {
            "model": self.model, "mass": self.mass, "duration": self.duration,
            "criterion": self.options.criterion, "criterion_value": self.criterion_value,
            "start_criteria": self.start_criteria, "seed": self.options.seed,
            "targets": list(self.targets.names), "targets_reason": self.targets.reason,
            "not_targets": dict(self.targets.not_targets),
            "predicted": {k: v.as_dict() for k, v in self.predicted.items()},
            "baseline": ({k: v.as_dict() for k, v in self.baseline.items()}
                         if self.baseline else None),
            "baseline_plans": self.options.baseline,
            "baselines": ({k: b.as_dict() for k, b in self.baselines.items()} if self.baselines else None),
            "baseline_best": best_baseline(self.baselines) if self.baselines else None,
            "ratio_to_best_baseline": (self.worst_rel_std("baseline") / self.worst_rel_std()
                                       if self.baseline else None),
            "model_error": self.model_error.as_dict() if self.model_error else None,
            "prediction_assumes": self.assumes(),
            "limits": self.usage,
            "room": list(self.limits.room), "footprint": list(self.footprint),
            "start": list(self.limits.start_pose()),
            "torque_margin": self.limits.torque_margin,
            "nominal": {k: float(np.mean(np.asarray(getattr(n, k))))
                        for k in ("A", "B", "C", "f", "R", "r", "sx", "sy", "g")},
            "noise": {**dataclasses.asdict(self.noise), "log_rate": self.log_rate},
            "harmonics": int(np.asarray(self.path.a).shape[-1]),
            "fourier": {"a": np.asarray(self.path.a).tolist(), "b": np.asarray(self.path.b).tolist(),
                        "pose0": np.asarray(self.path.pose0).tolist(), "T": float(self.path.T)},
            "notes": list(self.notes), "design_time_s": self.elapsed,
        }

    def to_json(self) -> str:
        """The JSON text of [`to_dict`][identification.ExcitationPlan.to_dict]."""
        return json.dumps(self.to_dict(), indent=2)

    def metadata(self) -> dict[str, str]:
        """The MCAP metadata record ``plan`` (string values: limits, nominal, targets, intervals)."""
        d = self.to_dict()
        out = {k: json.dumps(d[k]) for k in ("limits", "nominal", "targets", "predicted", "baseline",
                                             "not_targets", "noise", "room", "footprint", "start",
                                             "baselines", "model_error")}
        out.update(model=self.model, mass=json.dumps(self.mass), duration=repr(self.duration),
                   criterion=self.options.criterion, seed=str(self.options.seed),
                   targets_reason=self.targets.reason, generator="mecanum-jax excite")
        return out

    def csv_text(self) -> str:
        """CSV text: t, world x, y, yaw, body-frame vx, vy, wz (one row per sample)."""
        buf = io.StringIO()
        buf.write("t,x,y,yaw,vx,vy,wz\n")
        rows = np.column_stack([self.t, self.pose, self.v_body])
        np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
        return buf.getvalue()

    def write_csv(self, path) -> None:
        """Write [`csv_text`][identification.ExcitationPlan.csv_text] atomically."""
        write_text(path, self.csv_text())

    def predict_for(self, robot: mj.ModelParams) -> dict[str, Prediction]:
        """The predicted precision of the targets for another robot (a ``ModelParams`` of the
        same geometry) following this plan's path, e.g. a robot that differs from the nominal."""
        return predict_for(self.path, self.nominal, robot, self.options, self.limits, self.model,
                           self.mass, self.noise, self.log_rate, self.model_error)

    def assumes(self) -> str:
        """What the predicted intervals assume, in one line."""
        n = self.noise
        me = self.model_error.describe() if self.model_error else "model error: none (sensor noise only)"
        return (f"the fitted model is the one designed for ({self.model!r}) at the nominal; sensor noise: "
                f"rate {n.velocity_std:g} rad/s, effort {100 * n.effort_rel:g}%, jitter {n.stamp_jitter:g} s, "
                f"{self.log_rate:g} Hz; {me}; the robot follows the plan (a tracking controller)")

    def plot(self, path) -> None:
        """Write the figure (path and footprint in the room, velocities and torques against their
        limits, predicted intervals beside the baseline's) to ``path`` (needs matplotlib)."""
        plot_plan(self, path)

    def summary(self) -> str:
        """What the plan is for and what it predicts, for a terminal."""
        lines = [f"plan: {self.duration:g} s, model {self.model!r}, criterion "
                 f"{self.options.criterion}, {len(self.start_criteria)} starts (seed "
                 f"{self.options.seed}), designed in {self.elapsed:.1f} s"]
        lines.append(f"targets: {', '.join(self.targets.names)} -- {self.targets.reason}")
        for k, v in self.targets.not_targets.items():
            lines.append(f"  not a target: {k}: {v}")
        q = Z95
        lines.append(f"predicted 95% intervals, assuming {self.assumes()}:")
        bases = self.baselines or {}
        head = f"  {'target':<6} {'nominal':>11} {'plan':>9}" + "".join(f" {k:>10}" for k in bases)
        if self.baseline and not bases:
            head += f" {'baseline':>10}"
        lines.append(head)
        pm = lambda sd: "+-" + format(100 * q * sd, ".3g") + "%"  # noqa: E731
        for n, p in self.predicted.items():
            row = f"  {n:<6} {p.value:11.4g} {pm(p.rel_std):>9}"
            row += "".join(f" {pm(b.predicted[n].rel_std):>10}" for b in bases.values())
            if self.baseline and not bases:
                row += f" {pm(self.baseline[n].rel_std):>10}"
            lines.append(row)
        if bases:
            lines.append("baselines (what a user would drive instead, same duration, start and noise):")
            for k, b in bases.items():
                room = ("inside the room" if b.room_excursion <= 0 else
                        f"LEAVES THE ROOM by {b.room_excursion:.3g} m")
                over = [f"{m} {100 * v:.0f}%" for m, v in b.usage.items() if m != "room" and v > 1.0 + 1e-9]
                lines.append(f"  {k:<10} {b.what}; worst relative std {b.worst_rel_std():.3g}; {room}"
                             + (f"; over the limits: {', '.join(over)}" if over else ""))
        if self.baseline:
            ratio = self.worst_rel_std("baseline") / self.worst_rel_std()
            name = best_baseline(bases) if bases else "baseline"
            how = (f"the plan's is {ratio:.3g}x smaller" if ratio >= 1 else
                   f"the plan's is {1 / ratio:.3g}x LARGER: the baseline identifies better")
            if bases and name in bases:
                name += ", the best that keeps the limits" if keeps_limits(bases[name]) else ", none keeps the limits"
            lines.append(f"  worst relative std: plan {self.worst_rel_std():.3g}, best baseline ({name}) "
                         f"{self.worst_rel_std('baseline'):.3g}: {how}")
        lines.append("limits (used / allowed, largest over the plan):")
        for n, u in self.usage.items():
            if n == "room":
                lines.append(f"  {'room':<13} footprint {self.footprint[0]:g} x {self.footprint[1]:g}"
                             f" m in {self.limits.room[0]:g} x {self.limits.room[1]:g} m: "
                             f"{100 * u['fraction']:.0f}% of the half size")
            else:
                extra = (f" ({100 * self.limits.torque_margin:.0f}% of {self.limits.torque:g} N m "
                         "left for feedback)" if n == "torque" else "")
                lines.append(f"  {n:<13} {u['used']:.3g} / {u['allowed']:.3g} {u['unit']}{extra}")
        lines += [f"NOTE: {x}" for x in self.notes]
        return "\n".join(lines)
