"""The verdict's word on what the fit assumes: which assumed value's plausible error the
intervals do not hold, and which one may explain a misfit.

The fit holds the geometry, a given mass, a given kt and the friction smoothing exact
(``_assumptions``). A wheel radius a few percent off the drawing, or a datasheet's kt, is a
change of units of the fitted parameters that no residual can show: the fit fits, and its
targets are off by the sensitivity times the error. So, for each value assumed exact (no
``assumption_std`` given for it), the verdict takes a plausible error, `PLAUSIBLE`
(relative standard deviations: R and r 2%, the wheelbase and track 1%, a given mass 5%, a
datasheet's kt 10%, the smoothing 25%), and where that error moves a target by more than the
half-width of its 95% interval it says so, naming the value and the option that puts its
uncertainty into the intervals::

    ASSUMED EXACT: a 10% error in kt moves A, B, C, 2A+C, 4B+C, Nf up to 10% (x47-130 their
    intervals): not in the intervals (give --kt-std 10%, or measure kt)

Where the fit misfits, the residuals' change along each assumption (``Assumptions.misfit_share``,
linearised, the fit's parameters following) says how much of the misfit a change of that value
alone would remove. An assumption is named as the possible cause when its best change is within
``STEP_MAX`` plausible standard deviations and would bring the residual / noise under the
misfit threshold (``_verdict.MISFIT_RATIO``)::

    ASSUMED EXACT: the misfit may be the given mass's: moving it -9.8% would explain it (correct
    it, or give --mass-std 10%, or drop --mass); it takes residual / noise 4.94 -> ~0.75
"""

from __future__ import annotations

import math

from ._verdict import MISFIT_RATIO

PLAUSIBLE = {"R": 0.02, "r": 0.02, "sx": 0.01, "sy": 0.01, "mass": 0.05, "kt": 0.10, "smoothing": 0.25}
"""The plausible relative error of each value the fit assumes exact [1]: R and r 2% (a wheel's
effective rolling radius against the drawing: tyre or roller wear and load), sx and sy 1% (a
ruler's), a given mass 5% (a robot weighed with or without its battery, cables), a datasheet's
kt 10% (its usual tolerance), the friction smoothing 25%."""
STEP_MAX = 3.0  # a misfit is blamed on an assumption only for a change within this many plausible stds
TARGETS = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")
GEOMETRY = ("R", "r", "sx", "sy")
# assumption -> (the option that gives its uncertainty, what else cures it)
CURE = {"mass": ("--mass-std", "or drop --mass"), "kt": ("--kt-std", "or measure kt"),
        "smoothing": ("--smoothing-std", "or a sharper --smoothing")}
WHAT = {"mass": "the given mass", "kt": "the given kt", "smoothing": "the friction smoothing",
        "R": "the hub radius R", "r": "the roller radius r", "sx": "the half wheelbase sx", "sy": "the half track sy"}


def _half_width(e) -> float | None:
    """Half-width of an estimate's 95% interval relative to its value, None where it has none."""
    if e is None or not e.identified or e.fixed or e.ci95 is None or not e.value:
        return None
    lo, hi = e.ci95
    half = (hi - lo) / (2.0 * abs(e.value))
    return half if half > 0 and math.isfinite(half) else None


def _times(x: float) -> str:
    """A multiple of an interval: 2 digits, whole numbers from 10 on (x23, x120)."""
    return f"{x:.2g}" if x < 10 else f"{x:.0f}"


def _pct(x: float) -> str:
    return f"{100 * x:.2g}%"


def _flag(keys: list[str], std: dict[str, float] | None = None) -> str:
    """The options that put the uncertainty of ``keys`` (``std``, default `PLAUSIBLE`)
    into the intervals."""
    std = {**PLAUSIBLE, **(std or {})}
    geo = [k for k in keys if k in GEOMETRY]
    out = []
    if geo:
        out.append("--geometry-std " + ",".join(f"{k}={_pct(std[k])}" for k in geo))
    out += [f"{CURE[k][0]} {_pct(std[k])}" for k in keys if k in CURE]
    rest = (["or calibrate the geometry"] if geo else []) + [CURE[k][1] for k in keys if k in CURE]
    return " and ".join(out) + (", " + ", ".join(rest) if rest else "")


def risks(asm: dict, est: dict) -> dict:
    """The assumed values whose plausible error moves a target beyond its interval, and the one
    that may explain a misfit (module docstring).

    Args:
        asm: ``Assumptions.to_dict()`` of the fit.
        est: the estimates by name (``Estimate``: value, interval, identified, fixed).

    Returns:
        ``{"moves": {key: {"plausible_std", "targets": {target: {"move", "times_interval"}}}}}``
        (relative moves [1]), with ``"misfit"``: ``{"assumption", "step", "share"}`` where the
        caller adds it (`explaining`).
    """
    sens, assumed = asm.get("sensitivity", {}), asm.get("assumed", {})
    out: dict = {"moves": {}}
    for key, std in PLAUSIBLE.items():
        if key not in assumed or assumed[key].get("rel_std"):
            continue  # not assumed, or its uncertainty is in the intervals already
        hits = {}
        for q in TARGETS:
            half = _half_width(est.get(q))
            s = sens.get(q, {}).get(key)
            if half is None or s is None or not math.isfinite(s):
                continue
            move = abs(s) * std
            if move > half:
                hits[q] = {"move": move, "times_interval": move / half}
        if hits:
            out["moves"][key] = {"plausible_std": std, "targets": hits}
    return out


def explaining(asm: dict, ratio: float) -> dict | None:
    """The assumption whose change alone may explain a misfit of residual / noise ``ratio``
    (module docstring), or None."""
    best = None
    for key, std in PLAUSIBLE.items():
        a, sh = asm.get("assumed", {}).get(key), asm.get("misfit_share", {}).get(key)
        if a is None or sh is None or a.get("rel_std"):
            continue
        after = ratio * math.sqrt(max(1.0 - sh["share"], 0.0))
        if abs(sh["step"]) <= STEP_MAX * std and after < MISFIT_RATIO and (best is None or after < best["after"]):
            best = {"assumption": key, "step": sh["step"], "share": sh["share"], "after": after}
    return best


def assumption_verdict(a, est: dict, ratio: float, bad: bool) -> list[str]:
    """The verdict's lines on the assumptions (module docstring); records them in ``a.risks``.

    Args:
        a: the fit's ``Assumptions``.
        est: the estimates by name. ratio: residual / noise. bad: the fit misfits.

    Returns:
        Zero, one or two lines, each starting 'ASSUMED EXACT: '.
    """
    d = a.to_dict()
    found = risks(d, est)
    lines = []
    if found["moves"]:
        parts = []
        for key, m in found["moves"].items():
            hits = m["targets"]
            names = list(hits)
            xs = sorted(h["times_interval"] for h in hits.values())
            move = max(h["move"] for h in hits.values())
            x = f"x{_times(xs[0])}" if len(xs) == 1 or xs[-1] < 1.5 * xs[0] else f"x{_times(xs[0])}-{_times(xs[-1])}"
            it = "its interval" if len(names) == 1 else "their intervals"
            upto = "up to " if len(names) > 1 else ""
            if parts:  # the later ones shorter
                parts.append(f"{_pct(m['plausible_std'])} in {key}: {', '.join(names)} {upto}{_pct(move)} ({x})")
            else:
                parts.append(f"a {_pct(m['plausible_std'])} error in {key} moves {', '.join(names)} "
                             f"{upto}{_pct(move)} ({x} {it})")
        lines.append("ASSUMED EXACT: " + "; ".join(parts) + ": not in the intervals (give "
                     + _flag(list(found["moves"])) + ")")
    if bad:
        ex = explaining(d, ratio)
        if ex is not None:
            found["misfit"] = ex
            lines.append(f"ASSUMED EXACT: the misfit may be {_misfit_text(ex)}; it takes residual / noise "
                         f"{ratio:.3g} -> ~{ex['after']:.2g}")
    a.risks = found
    return lines


def misfit_assumption(result) -> str | None:
    """The assumption a fit's verdict names as the possible cause of its misfit (its text), or None."""
    f = getattr(result, "fit", None)
    asm = f.get("assumptions") if hasattr(f, "get") else None
    ex = ((asm or {}).get("risks") or {}).get("misfit")
    if not ex:
        return None
    return _misfit_text(ex)


def _misfit_text(ex: dict) -> str:
    """'the given mass's: moving it -9.8% ... (correct it, or give --mass-std 10%)'."""
    k, step = ex["assumption"], ex["step"]
    std = math.ceil(100 * abs(step)) / 100
    return (f"{WHAT[k]}'s: moving it {100 * step:+.2g}% would explain it (correct it, or give "
            f"{_flag([k], {k: std})})")
