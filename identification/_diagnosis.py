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
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._data import LogData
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
    """

    scale: list[float]
    residual_ratio: float
    findings: list[str]

    def to_dict(self) -> dict:
        return {"effort_scale": self.scale, "residual_ratio": self.residual_ratio,
                "findings": list(self.findings)}


def _lstsq(X, y):
    return np.linalg.lstsq(X, y, rcond=None)[0]


def effort_channels(group: list[LogData], model: str, sharp: float, values: dict) -> ChannelDiagnosis:
    """Fit per-wheel effort scales on the logs of one group (module docstring).

    Args:
        group: validated logs sharing one parameter set.
        model, sharp: the model fitted and its friction sharpness.
        values: the fitted values (A, B, C, Nf or Nf1..Nf4, kt).
    """
    eqs = [equations(d, model, sharp) for d in group]
    Y = np.concatenate([e.Y for e in eqs])  # (T, neq, 4)
    tau = np.concatenate([e.tau for e in eqs])  # (T, 4)
    S = eqs[0].S  # (neq, 4)
    if "Nf1" in values:  # per-wheel friction: its mean in the theta column, the rest is small
        nf = float(np.mean([values[f"Nf{i}"] for i in range(1, 5)]))
    else:
        nf = float(values["Nf"])
    theta = np.array([values["A"], values["B"], values["C"], nf])
    kt = float(values.get("kt", 1.0))
    rms = np.sqrt(np.mean(tau**2, axis=0))
    dead = np.array([rms[i] < DEAD_REL * np.median(np.delete(rms, i)) for i in range(4)])
    live = ~dead
    cols = tau[:, None, :] * S[None, :, :]  # (T, neq, 4): wheel i's torque in every equation
    eq_rms = np.sqrt(np.mean((cols.sum(-1) * kt) ** 2, axis=0))  # weight each equation by 1/its RMS
    w = 1.0 / np.maximum(eq_rms, 1e-3 * np.median(eq_rms) + 1e-300)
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
    findings = []
    if ratio < EXPLAINS:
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
                            ratio, findings)
