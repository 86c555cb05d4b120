"""What the fit assumes: the sensitivity of every target to the values it holds exact, and their
uncertainty propagated into the intervals.

The fit holds the geometry (R, r, sx, sy, from the log's metadata or ``geometry=``), a known
mass (the fixed A it gives), a known torque constant kt and the friction smoothing as exact.
At the solution ``z*`` the fit's Gauss-Newton system is stationary, so by implicit
differentiation a change ``da`` of an assumption moves the fit coordinates by

    dz* = -(S + prior)^-1 sum_w J~_w^T (dr_w / da) da

(``J~`` the profiled Jacobian of ``_uncertainty``: the window start states follow too). The
residuals' derivative ``dr/da`` is a forward difference of the fit's own compiled residual
program (``Solver.linearize`` at the assumption moved by ``STEP`` in log coordinates: no new
program to compile). A target ``q`` then moves by ``d log q = Jq dz* + (d log q / da)|direct``
(the direct part: a fixed A is the target itself; N f's arm uses R + r). Reported:
``d log q / d log a``, "C moves -4.5% per 1% of R".

Given relative standard deviations of the assumptions (``FitOptions.assumption_std``: keys of
`ASSUMPTION_KEYS`, each independent), the targets' covariance (log coordinates) gains
``sum_a std_a^2 s_a s_a^T`` (``s_a`` the column of sensitivities): the printed intervals then
hold the assumption's uncertainty as well as the noise's.

With per-wheel effort gains (``per_wheel_gain``: their product 1) the gains' common scale is one
more assumption: the log cannot say which wheel's drive is right, so the spread of the four log
gains over sqrt(4) is taken as its std, along the direction of kt (a common effort scale), and
always added ("gain scale").

For the verdict (``_assumption_verdict``), each assumption's residual change ``dr/da`` with the
fit's coordinates and the window states following (``g = P_l (dr + J~ dz)``, ``P_l`` projecting
out the window states) gives the least-squares change of that assumption alone,
``-(r . g) / (g . g)``, and the share of the residuals' sum of squares it removes,
``(r . g)^2 / (g . g) / (r . r)`` (``Assumptions.misfit_share``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mecanum_jax import OptionError

STEP = 1e-5  # relative step of the forward difference of the residuals
# key -> (what it is, the geometry indices it scales, whether it scales a fixed value)
ASSUMPTION_KEYS = {
    "R": "hub radius R", "r": "roller radius r", "sx": "half wheelbase sx", "sy": "half track sy",
    "k": "rolling radius k = R + r (R and r together)", "s": "half-sum s = sx + sy (sx and sy together)",
    "mass": "the known mass (the fixed A it gives)", "kt": "the known torque constant kt",
    "smoothing": "the friction smoothing (sigmoid sharpness)",
}
GEO_INDEX = {"R": (0,), "r": (1,), "sx": (2,), "sy": (3,), "k": (0, 1), "s": (2, 3)}
REPORTED = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")


def check_assumption_std(std) -> dict[str, float] | None:
    """``assumption_std`` checked: a dict of `ASSUMPTION_KEYS` to relative stds >= 0.

    Raises:
        OptionError: not a dict, an unknown key, or a std that is not a finite number >= 0.
    """
    if std is None:
        return None
    if not isinstance(std, dict):
        raise OptionError("assumption_std", std, "must be a dict of relative stds, e.g. {'R': 0.03}")
    out = {}
    for k, v in std.items():
        if k not in ASSUMPTION_KEYS:
            raise OptionError("assumption_std", k, f"unknown key (use {', '.join(ASSUMPTION_KEYS)})")
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise OptionError(f"assumption_std[{k!r}]", v, "must be a relative std (0.03 is 3%)") from None
        if not np.isfinite(x) or x < 0 or isinstance(v, bool):
            raise OptionError(f"assumption_std[{k!r}]", v, "must be a relative std >= 0 (0.03 is 3%)")
        out[k] = x
    return out


@dataclasses.dataclass
class Assumptions:
    """The assumed values, the targets' sensitivity to each and the covariance they add.

    Attributes:
        assumed: key -> {'value', 'source', 'rel_std'} of each value held exact.
        sensitivity: target -> key -> d log(target) / d log(assumption) [1].
        added: (Q, Q) covariance the assumptions' stds add (log coordinates of positive quantities).
        notes: stds given for values the fit does not assume (ignored), one line each.
        time_s: seconds the sensitivities took.
        misfit_share: key -> {'step': the relative change of the assumption that fits the
            residuals best, the fit's parameters and window states following (linearised) [1],
            'share': the fraction of the residuals' sum of squares that change removes [1]}.
        risks: the verdict's findings (``_assumption_verdict``): the assumptions whose plausible
            error moves a target by more than its interval, and the one that may explain a misfit.
    """

    assumed: dict[str, dict]
    sensitivity: dict[str, dict[str, float]]
    added: np.ndarray
    notes: list[str]
    time_s: float = 0.0
    misfit_share: dict[str, dict[str, float]] = dataclasses.field(default_factory=dict)
    risks: dict = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"assumed": self.assumed, "sensitivity": self.sensitivity, "notes": list(self.notes),
                "time_s": self.time_s, "misfit_share": self.misfit_share, "risks": self.risks}


def assumptions(*, residuals: Callable, Jt: np.ndarray, r: np.ndarray, info: np.ndarray,
                Jq: np.ndarray, derived: Callable, qv: np.ndarray, qnames: list[str], geo: np.ndarray,
                fixed: np.ndarray, fixed_names: tuple[str, ...], sharp: float, geometry_source: str,
                std: dict[str, float] | None, current: bool = False, Jl: np.ndarray | None = None) -> Assumptions:
    """Sensitivities of the targets to the assumed values, and the covariance their stds add.

    Args:
        residuals: ``(geo, fixed, sharp) -> (W, n)`` whitened residuals at the solution's z and
            start states with those constants (the fit's compiled program).
        Jt: (W, n, P) profiled Jacobian. r: (W, n) residuals at the solution.
        info: (P, P) the Gauss-Newton matrix inverted (``S + prior``).
        Jq: (Q, P) Jacobian of the reported quantities (log of the positive ones) in z.
        derived: ``(fixed, geo) -> (Q,)`` the reported quantities at the solution's z.
        qv: (Q,) their values. qnames: their names.
        geo: (5,) R, r, sx, sy [m], g. fixed: (F,) fixed values. fixed_names: their names.
        sharp: the friction sharpness. geometry_source: where the geometry came from.
        std: relative stds of assumptions (`ASSUMPTION_KEYS`), or None.
        current: the effort is a motor current (a fixed kt is then an assumption; with a
            torque it is the unit conversion 1).
        Jl: (W, n, nx) the residuals' Jacobian in the window start states, or None: the misfit
            shares then hold the states (a lower bound).

    Returns:
        `Assumptions`.
    """
    import time

    t0 = time.perf_counter()
    std = dict(std or {})
    geo, fixed = np.asarray(geo, float), np.asarray(fixed, float)
    assumed = {k: {"value": float(geo[i]), "source": geometry_source, "rel_std": std.get(k, 0.0)}
               for k, i in (("R", 0), ("r", 1), ("sx", 2), ("sy", 3))}
    dirs: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    for k in ("R", "r", "sx", "sy"):
        dg = np.zeros_like(geo)
        dg[GEO_INDEX[k][0]] = geo[GEO_INDEX[k][0]]
        dirs[k] = (dg, np.zeros_like(fixed), 0.0)
    for key, name in (("mass", "A"), ("kt", "kt")):
        if name in fixed_names and (key != "kt" or current):
            j = fixed_names.index(name)
            df = np.zeros_like(fixed)
            df[j] = fixed[j]
            dirs[key] = (np.zeros_like(geo), df, 0.0)
            assumed[key] = {"value": float(fixed[j]), "source": "given", "rel_std": std.get(key, 0.0)}
            if key == "mass":
                assumed[key]["value_of"] = "A"
    gains = [qnames.index(f"gain{i}") for i in range(1, 5)] if "gain4" in qnames else []
    if gains and "kt" in fixed_names:  # the per-wheel gains' common scale: a change of kt
        j = fixed_names.index("kt")
        df = np.zeros_like(fixed)
        df[j] = fixed[j]
        dirs["gain scale"] = (np.zeros_like(geo), df, 0.0)
        spread = float(np.std(np.asarray(qv)[gains], ddof=1) / 2.0)  # log gains' std over sqrt(4)
        std["gain scale"] = spread if np.isfinite(spread) else 0.0
        assumed["gain scale"] = {"value": 1.0, "source": "the per-wheel gains' product", "rel_std": std["gain scale"]}
    dirs["smoothing"] = (np.zeros_like(geo), np.zeros_like(fixed), float(sharp))
    assumed["smoothing"] = {"value": float(sharp), "source": "the fit's", "rel_std": std.get("smoothing", 0.0)}
    for k in ("k", "s"):
        if k in std:
            assumed[k] = {"value": float(sum(geo[i] for i in GEO_INDEX[k])), "source": geometry_source,
                          "rel_std": std[k]}
    Sinv = np.linalg.pinv(info, hermitian=True)
    col = {}
    share = {}
    ssq = float(np.sum(np.nan_to_num(r) ** 2))
    if Jl is not None:  # the window states follow an assumption's change too: project them out
        Jl = np.nan_to_num(np.asarray(Jl, float))
        Hl = np.linalg.pinv(np.einsum("wnx,wny->wxy", Jl, Jl), hermitian=True)
    else:
        Hl = None
    for k, (dg, df, ds) in dirs.items():
        rp = np.asarray(residuals(geo + STEP * dg, fixed + STEP * df, sharp + STEP * ds))
        dr = np.nan_to_num((rp - r) / STEP)
        dz = -Sinv @ np.einsum("wnp,wn->p", Jt, dr)
        direct = (np.asarray(derived(fixed + STEP * df, geo + STEP * dg)) - qv) / STEP
        col[k] = Jq @ dz + np.nan_to_num(direct)
        g = dr + np.einsum("wnp,p->wn", Jt, dz)
        if Hl is not None:
            g = g - np.einsum("wnx,wx->wn", Jl, np.einsum("wxy,wny,wn->wx", Hl, Jl, g))
        share[k] = _misfit_share(np.nan_to_num(r), g, ssq)
    col["k"] = col["R"] + col["r"]
    col["s"] = col["sx"] + col["sy"]
    notes = [f"{k} std given, but the fit does not assume {ASSUMPTION_KEYS[k]}: ignored"
             for k in std if k not in col]
    added = np.zeros((len(qnames), len(qnames)))
    for k, s in std.items():
        if k in col and s > 0:
            added += s**2 * np.outer(col[k], col[k])
    shown = [k for k in ("R", "r", "sx", "sy", "k", "s", "mass", "kt", "gain scale", "smoothing") if k in col]
    sens = {q: {k: float(col[k][i]) for k in shown} for i, q in enumerate(qnames) if q in REPORTED}
    return Assumptions(assumed, sens, added, notes, time.perf_counter() - t0, share)


def _misfit_share(r: np.ndarray, g: np.ndarray, ssq: float) -> dict[str, float]:
    """The least-squares step along ``g`` (the residuals' change per unit relative change of an
    assumption, the fit's coordinates following; the window states held, so the share is a lower
    bound) and the share of the residuals' sum of squares ``ssq`` it removes."""
    gg = float(np.sum(g * g))
    if not (gg > 0 and ssq > 0 and np.isfinite(gg)):
        return {"step": 0.0, "share": 0.0}
    rg = float(np.sum(r * g))
    return {"step": -rg / gg, "share": min(rg * rg / gg / ssq, 1.0)}


def assumption_lines(a: dict | None) -> list[str]:
    """The text block of [`FitResult.summary`][identification.FitResult.summary]: what was assumed and each target's
    sensitivity to it (% per 1%)."""
    if not a:
        return []
    asm = a["assumed"]
    geo = ", ".join(f"{k} {asm[k]['value']:.4g} m" + (f" +-{100 * asm[k]['rel_std']:.2g}%" if asm[k]["rel_std"] else "")
                    for k in ("R", "r", "sx", "sy"))
    parts = [f"geometry {geo} ({asm['R']['source']})"]
    for k in ("k", "s"):
        if k in asm:
            parts.append(f"{k} +-{100 * asm[k]['rel_std']:.2g}%")
    for k, what in (("mass", "mass (A fixed)"), ("kt", "kt")):
        if k in asm:
            sd = f" +-{100 * asm[k]['rel_std']:.2g}%" if asm[k]["rel_std"] else ""
            parts.append(f"{what} {asm[k]['value']:.4g}{sd}")
    if "gain scale" in asm:
        parts.append(f"the per-wheel gains' common scale 1 +-{100 * asm['gain scale']['rel_std']:.2g}% (their spread)")
    sm = asm["smoothing"]
    parts.append(f"smoothing {sm['value']:.3g}" + (f" +-{100 * sm['rel_std']:.2g}%" if sm["rel_std"] else ""))
    given = any(v.get("rel_std") for v in asm.values())
    lines = ["assumed" + ("" if given else " exact") + ": " + "; ".join(parts)
             + ("" if given else " (give their uncertainty with --geometry-std, --mass-std, --kt-std)")]
    first = next(iter(a["sensitivity"].values()), {})
    keys = [k for k in ("R", "r", "sx", "sy", "mass", "kt", "gain scale", "smoothing") if k in first]
    lines.append("sensitivity (% per 1% of):" + "".join(f"{k:>10s}" for k in keys))
    for q, s in a["sensitivity"].items():
        lines.append(f"  {q:24s}" + "".join(f"{s[k]:10.3f}" for k in keys))
    lines += [f"note: {n}" for n in a.get("notes", [])]
    return lines


def assumptions_at(solver, pr, gi: int, W: int, cv, Jq: np.ndarray, qv: np.ndarray, qnames: list[str],
                   run, derived: Callable, Jl: np.ndarray | None = None) -> Assumptions:
    """`assumptions` of group ``gi`` of a fit (what ``_estimates`` has at hand).

    Args:
        solver: the ``Solver`` at the solution. pr: its stacked ``_lm.Problem`` (NumPy).
        gi: the group. W: its windows. cv: its ``_uncertainty.Covariance``.
        Jq, qv, qnames: the reported quantities' Jacobian, values and names.
        run: the fit's ``_estimates.Run`` (options, sharpness).
        derived: ``(fixed, geo) -> (Q,)`` the reported quantities at the solution's z.
        Jl: (W, n, nx) the residuals' Jacobian in the window start states (or None).
    """
    geo0, fixed0 = np.asarray(pr.geo), np.asarray(pr.fixed)

    def residuals(geo, fixed, sharp):
        g, f, s = geo0.copy(), fixed0.copy(), np.array(pr.sharp, copy=True)
        g[gi], f[gi], s[gi] = geo, fixed, sharp
        return np.asarray(solver.linearize(pr._replace(geo=g, fixed=f, sharp=s))[0])[gi, :W]

    r = np.nan_to_num(np.asarray(solver.linearize(pr)[0])[gi, :W]) if cv.profiled is None else None
    if r is None:
        r = residuals(geo0[gi], fixed0[gi], float(np.asarray(pr.sharp)[gi]))
    return assumptions(residuals=residuals, Jt=cv.profiled, r=r, info=cv.gauss_newton, Jq=Jq, derived=derived,
                       qv=qv, qnames=qnames, geo=geo0[gi], fixed=fixed0[gi], fixed_names=tuple(solver.spec.fixed),
                       sharp=float(np.asarray(pr.sharp)[gi]), geometry_source="the log's metadata or --geometry",
                       std=getattr(run.options, "assumption_std", None),
                       current=any(d.effort_kind == "current" for d in run.groups[gi]), Jl=Jl)
