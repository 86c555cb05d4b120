"""Which effort channel explains a misfit: a flipped sign, a dead channel or a wrong scale.

A model misfit and one bad effort channel look alike in the total residual; they differ per
wheel. On the inverse-dynamics equations ``Y theta = S diag(s) tau`` (``_regression.equations``)
the per-wheel effort scales ``s`` are fitted with theta by alternating least squares, the scale
fixed by the median of ``s`` (the fitted torque constant: a single bad channel of four cannot
move it). A dead channel (effort RMS under ``DEAD_REL`` of the others') is left out: its
torque direction is projected out of the equations. If the corrected equations' residual falls
below ``EXPLAINS`` of the uncorrected one, the channels whose scale is negative (flipped), off
by more than ``SCALE_TOL`` (mis-scaled) or dead are named; otherwise nothing is, and the
misfit is the model's.

Four free scales also absorb part of a model's error: the printed model's missing terms of a
robot that translates and turns at once look like one wheel's effort logged off scale. So a
fit of the printed model is checked against the rolling model's equations, with A, B, C, N f
fitted by least squares and every channel as logged: if they leave no more than the corrected
channels do, the other model is the simpler explanation, and no channel is blamed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import model_of

from ._data import LogData
from ._params import friction_of
from ._regression import equations

DEAD_REL = 0.05  # effort RMS below 5% of the median of the other wheels': a dead channel
SCALE_TOL = 1.3  # a per-wheel effort scale off the others' by more than 30%: mis-scaled
EXPLAINS = 0.5  # the corrected residual must be under half the uncorrected one
ALS_ITER = 20


@dataclasses.dataclass(frozen=True)
class ChannelDiagnosis:
    """Per-wheel effort scales and the channels they blame.

    Attributes:
        scale: (4,) effort scale of each wheel relative to the fitted torque constant
            (1 = as the others; NaN for a dead channel).
        residual_ratio: inverse-dynamics residual with the scales over without.
        findings: one phrase per bad channel (empty when none explains the misfit).
        other_model_ratio: for a fit of the printed model that a channel correction would explain,
            the rolling model's residual (its least-squares A, B, C, N f, every channel as logged)
            over the corrected one, both in units of each equation's effort RMS; at most 1: the
            rolling model explains the misfit at least as well, and no channel is blamed. Else None.
    """

    scale: list[float]
    residual_ratio: float
    findings: list[str]
    other_model_ratio: float | None = None

    def to_dict(self) -> dict:
        return {"effort_scale": self.scale, "residual_ratio": self.residual_ratio,
                "other_model_ratio": self.other_model_ratio, "findings": list(self.findings)}


def _lstsq(X, y):
    return np.linalg.lstsq(X, y, rcond=None)[0]


def _system(group: list[LogData], model: str, sharp: float):
    """Regressor (T, neq, 4), efforts (T, 4) and selection (neq, 4) of the group's equations."""
    eqs = [equations(d, model, sharp) for d in group]
    return np.concatenate([e.Y for e in eqs]), np.concatenate([e.tau for e in eqs]), eqs[0].S


def _weights(cols, kt):
    """1 / each equation's effort RMS: every equation counts alike, in units of its effort."""
    eq_rms = np.sqrt(np.mean((cols.sum(-1) * kt) ** 2, axis=0))
    return 1.0 / np.maximum(eq_rms, 1e-3 * np.median(eq_rms) + 1e-300)


def _unexplained(Y, tau, S, kt) -> float:
    """RMS residual of ``Y theta = kt S tau`` (weighted: ``_weights``) at the least-squares theta."""
    cols = tau[:, None, :] * S[None, :, :]
    w = _weights(cols, kt)
    A = (Y * w[None, :, None]).reshape(-1, Y.shape[-1])
    b = (kt * cols.sum(-1) * w).reshape(-1)
    return float(np.sqrt(np.mean((A @ _lstsq(A, b) - b) ** 2)))


def _theta_value(values: dict, name: str) -> float:
    """The fitted value of the regressor parameter ``name``: a per-wheel friction torque's mean
    in its column (the rest is small)."""
    t = friction_of(name)
    if t is not None and t.key not in values:
        return float(np.mean([values[k] for k in t.wheel_keys]))
    return float(values[name])


def effort_channels(group: list[LogData], model: str, sharp: float, values: dict) -> ChannelDiagnosis:
    """Fit per-wheel effort scales on the logs of one group (module docstring).

    Args:
        group: validated logs sharing one parameter set.
        model, sharp: the model fitted and its friction sharpness.
        values: the fitted values (A, B, C, the friction torques or their per-wheel ones, kt).
    """
    Y, tau, S = _system(group, model, sharp)  # (T, neq, 4), (T, 4), (neq, 4)
    theta = np.array([_theta_value(values, n) for n in mj.THETA_NAMES])
    kt = float(values.get("kt", 1.0))
    rms = np.sqrt(np.mean(tau**2, axis=0))
    dead = np.array([rms[i] < DEAD_REL * np.median(np.delete(rms, i)) for i in range(4)])
    live = ~dead
    cols = tau[:, None, :] * S[None, :, :]  # (T, neq, 4): wheel i's torque in every equation
    w = _weights(cols, kt)
    before = np.sqrt(np.mean(((Y @ theta - kt * cols.sum(-1)) * w) ** 2))
    Proj = np.eye(S.shape[0])
    if dead.any():
        Sd = S[:, dead]
        Proj = Proj - Sd @ np.linalg.pinv(Sd)
    Yp = np.einsum("ef,tfk->tek", Proj, Y) * w[None, :, None]
    Dp = np.einsum("ef,tfk->tek", Proj, cols[..., live]) * w[None, :, None]
    Yf, Df = Yp.reshape(-1, 4), Dp.reshape(-1, int(live.sum()))
    s = np.full(int(live.sum()), kt)
    th = theta
    for _ in range(ALS_ITER):
        th = _lstsq(Yf, Df @ s)
        s = _lstsq(Df, Yf @ th)
        med = float(np.median(s))
        if not (np.isfinite(med) and med != 0):
            break
        s, th = s * kt / med, th * kt / med
    after = np.sqrt(np.mean((Yf @ th - Df @ s) ** 2))
    ratio = float(after / before) if before > 0 else 1.0
    scale = np.full(4, np.nan)
    scale[live] = s / kt
    other = None
    corrected = model_of(model).corrected_by
    if corrected and ratio < EXPLAINS:  # would blame a channel: is the model the cause?
        other = _unexplained(*_system(group, corrected, sharp), kt) / after if after > 0 else math.inf
    findings = []
    if ratio < EXPLAINS and not (other is not None and other <= 1.0):
        for i in range(4):
            if dead[i]:
                findings.append(f"wheel {i + 1}'s effort channel is dead (its RMS is "
                                f"{100 * rms[i] / np.median(np.delete(rms, i)):.2g}% of the others')")
            elif scale[i] < 0:
                findings.append(f"wheel {i + 1}'s effort sign is flipped (its scale is "
                                f"{scale[i]:.3g} x the others'; --effort-sign)")
            elif not (1 / SCALE_TOL < scale[i] < SCALE_TOL):
                findings.append(f"wheel {i + 1}'s effort is mis-scaled (logged at "
                                f"{1 / scale[i]:.3g} x the others' scale)")
    return ChannelDiagnosis([float(x) if np.isfinite(x) else float("nan") for x in scale],
                            ratio, findings, other)
