"""What the log determines, and whether the model fits it.

Identifiability is computed, not assumed. The Fisher information of the fit (the profiled
Gauss-Newton information, ``_uncertainty``) is carried to the modal basis of M ((3.27) has fixed eigenvectors:
``2A + C`` for e1 and e2, ``4B + C`` for e3, ``C`` for e4, plus ``N f``) by the chain rule, and
a quantity counts as identified when its relative standard deviation is below
``IDENTIFIED_REL_STD``. The principal directions of the modal information, with their standard
deviations, are reported too, so a user sees *which* combination is weak (e.g. ``A`` against
``C`` in a rolling log). The reasons offered for what is missing come from the log's own
excitation (RMS of the modal wheel rates).

Misfit: the residuals' RMS over what the sensors alone explain: the wheel-rate noise estimated
independently of any model (``_data.noise_std``) combined with the effort noise (estimated the
same way on the effort) carried through the fitted model (``_estimates._noise_response``).
A good fit sits near 1; ``MISFIT_RATIO`` flags residuals several times that. A misfit is blamed
on the model only when no single effort channel explains it (``_diagnosis``); data the checks
of ``_checks`` found unreliable (an override contradicting the metadata) is said so first.
"""

from __future__ import annotations

import numpy as np

from mecanum_jax.internal import model_of

from ._params import COMBINATIONS, FRICTION_KEYS, MODAL, PHYSICAL, THETA
from ._uncertainty import Z95

IDENTIFIED_REL_STD = 0.25  # 95% interval within a factor ~1.6 of the value
MISFIT_RATIO = 3.0  # residual RMS / sensor noise above this: the model structure does not fit
MISFIT_MIN_REL = 1e-3  # ... and residual RMS above this fraction of the RMS wheel rate
EXCITATION_REL = 0.02  # a mode with RMS rate under 2% of the largest counts as not excited
MODAL_COND_MAX = 1e12  # above: the modal basis is degenerate at the solution (fit run to an extreme)
# the end of the misfit line, which ``_structure.structure_search`` replaces with what it finds
MISFIT_HINT = " (identify --structure report, or identification.structure_search, fits the extensions it may lack)"


def excitation_notes(exc: dict[str, float], model: str) -> dict[str, str]:
    """Reasons (by quantity) that the log's motion cannot determine something."""
    top = max(exc.values()) or 1.0
    weak = {k: v < EXCITATION_REL * top for k, v in exc.items()}
    notes = {}
    if weak["rotation"]:
        notes["4B+C"] = "the log has no rotation"
    if weak["forward"] and weak["sideways"]:
        notes["2A+C"] = "the log has no translation"
    m = model_of(model)
    if m.n_dof == 4 and weak["null"]:
        notes["C"] = ("the 4th wheel mode [1,1,-1,-1] is not excited (kinematically consistent "
                      "motion): only 2A+C, 4B+C and Nf are determined")
    if m.coriolis and (weak["rotation"] or (weak["forward"] and weak["sideways"])):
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


def verdict(est: dict, notes: dict[str, str], model: str, bad: bool, ratio: float,
            channels: list[str], unreliable: list[str]) -> list[str]:
    """The verdict lines: what is identified, what is not and why, and whether the model fits.

    Args:
        est: the estimates (``Estimate`` by name). notes: ``excitation_notes``.
        model: the model fitted. bad: misfit. ratio: residuals over what the noise explains.
        channels: findings of ``_diagnosis.effort_channels`` (bad effort channels).
        unreliable: why the data cannot be trusted (``_checks``).
    """
    out = [f"UNRELIABLE: {u}" for u in unreliable]
    keys = (*PHYSICAL, *COMBINATIONS)
    ident = [n for n in keys if est[n].identified]
    nope = [n for n in keys if not est[n].identified]
    out.append("identified: " + (", ".join(
        f"{n} (+-{100 * Z95 * est[n].rel_std:.2g}%)" if not est[n].fixed else f"{n} (fixed)"
        for n in ident) or "nothing"))
    if nope:
        why = [notes[k] for k in ("4B+C", "2A+C", "C") if k in notes]
        ran = [n for n in nope if getattr(est[n], "extreme", False)]
        why += [f"the fit ran {', '.join(ran)} to an extreme (the model does not describe the log)"] if ran else []
        out.append("NOT identified: " + ", ".join(nope) + (" -- " + "; ".join(why) if why else
                   f" (relative std above {IDENTIFIED_REL_STD:g})"))
    if "kt" in est and not est["kt"].identified:
        out.append(f"NOT identified: kt (the torque constant scales {', '.join(THETA)} together: give "
                   "--mass or --fix C=...)")
    if bad and channels:
        out.append(f"MISFIT: residuals are {ratio:.3g} x what the sensor noise explains, explained "
                   "by the effort data, not the model: " + "; ".join(channels))
    elif bad:
        out.append(f"MISFIT: residuals are {ratio:.3g} x what the sensor noise explains: the {model!r} model "
                   "does not describe this log" + MISFIT_HINT)
    else:
        out.append(f"model fits: residuals {ratio:.3g} x what the sensor noise explains (rate and "
                   f"effort noise; misfit above {MISFIT_RATIO:g})")
    return out


def fisher_directions(info, z, refs, spec) -> list[dict]:
    """Principal directions of the information in the modal basis (or the free parameters)."""
    names = list(spec.names)
    core = list(THETA)
    idx = [names.index(n) for n in core if n in names]
    rest = [i for i in range(len(names)) if i not in idx]
    F = np.asarray(info)
    if rest:  # profile the nuisance parameters out
        Frr = F[np.ix_(rest, rest)] + 1e-12 * np.eye(len(rest))
        F = F[np.ix_(idx, idx)] - F[np.ix_(idx, rest)] @ np.linalg.solve(Frr, F[np.ix_(rest, idx)])
    else:
        F = F[np.ix_(idx, idx)]
    sub = [names[i] for i in idx]
    if sub == core:  # modal coordinates m = log(2A+C, 4B+C, C, N f..), z_i = log(theta_i / ref_i)
        A, B, C = (np.exp(np.asarray(z)[idx]) * np.asarray(refs)[idx])[:3]
        # dm/dz: rows m, columns z (A, B, C, the friction torques: the identity)
        T = np.eye(len(core))
        T[0, :3] = [2 * A / (2 * A + C), 0, C / (2 * A + C)]
        T[1, :3] = [0, 4 * B / (4 * B + C), C / (4 * B + C)]
        if np.all(np.isfinite(T)) and np.linalg.cond(T) < MODAL_COND_MAX:
            Ti = np.linalg.inv(T)
            return principal_directions(Ti.T @ F @ Ti, [*MODAL, "C", *FRICTION_KEYS])
        # a degenerate transform (an inertia run to 0 or inf): the directions in the parameters
    return principal_directions(F, sub)
