"""What the log determines, and whether the model fits it.

Identifiability is computed, not assumed. The Fisher information of the fit (the profiled
Gauss-Newton information, ``_uncertainty``) is carried to the modal basis of M (PAPER_NOTES:
``2A + C`` for e1 and e2, ``4B + C`` for e3, ``C`` for e4, plus ``N f``) by the chain rule, and
a quantity counts as identified when its relative standard deviation is below
``IDENTIFIED_REL_STD``. The principal directions of the modal information, with their standard
deviations, are reported too, so a user sees *which* combination is weak (e.g. ``A`` against
``C`` in a rolling log). The reasons offered for what is missing come from the log's own
excitation (RMS of the modal wheel rates).

Misfit: the residuals' RMS over what the sensors alone explain: the wheel-rate noise estimated
independently of any model (``_data.noise_std``) combined with the effort noise (estimated the
same way on the effort) carried through the fitted model (``_result._effort_noise_response``).
A good fit sits near 1; ``MISFIT_RATIO`` flags residuals several times that.
"""

from __future__ import annotations

import numpy as np

IDENTIFIED_REL_STD = 0.25  # 95% interval within a factor ~1.6 of the value
MISFIT_RATIO = 3.0  # residual RMS / sensor noise above this: the model structure does not fit
MISFIT_MIN_REL = 1e-3  # ... and residual RMS above this fraction of the RMS wheel rate
EXCITATION_REL = 0.02  # a mode with RMS rate under 2% of the largest counts as not excited


def excitation_notes(exc: dict[str, float], model: str) -> dict[str, str]:
    """Reasons (by quantity) that the log's motion cannot determine something."""
    top = max(exc.values()) or 1.0
    weak = {k: v < EXCITATION_REL * top for k, v in exc.items()}
    notes = {}
    if weak["rotation"]:
        notes["4B+C"] = "the log has no rotation"
    if weak["forward"] and weak["sideways"]:
        notes["2A+C"] = "the log has no translation"
    if model == "paper" and weak["null"]:
        notes["C"] = ("the 4th wheel mode [1,1,-1,-1] is not excited (kinematically consistent "
                      "motion): only 2A+C, 4B+C and Nf are determined")
    if model == "rolling" and (weak["rotation"] or (weak["forward"] and weak["sideways"])):
        notes["C"] = ("A and C separate only through the Coriolis terms m_pc w v of translation "
                      "mixed with rotation, which this log lacks")
    return notes


def principal_directions(info: np.ndarray, names: list[str]) -> list[dict]:
    """Eigen-directions of an information matrix in log coordinates, weakest first."""
    ev, V = np.linalg.eigh(0.5 * (info + info.T))
    out = []
    for i in range(len(ev)):
        v = V[:, i] / np.max(np.abs(V[:, i]))
        terms = " ".join(f"{c:+.2f} log({n})" for c, n in zip(v, names, strict=True) if abs(c) > 0.05)
        std = float(1.0 / np.sqrt(ev[i])) if ev[i] > 0 else float("inf")
        out.append({"direction": terms, "rel_std": std})
    return out


def misfit(ratio: float, rms_res: float, rms_rate: float) -> bool:
    """True when the residuals are much larger than the sensor noise."""
    return bool(ratio > MISFIT_RATIO and rms_res > MISFIT_MIN_REL * rms_rate)
