"""``identify``'s options for the uncertainty of what the fit holds exact.

``--geometry-std R=3%,k=1%`` (relative stds of R, r, sx, sy, the rolling radius k = R + r and
the half-sum s = sx + sy; a bare number is every one of R, r, sx, sy; or a ``calibrate`` result
file: its k and s stds), ``--mass-std``, ``--kt-std`` and ``--smoothing-std`` (relative, ``0.05``
or ``5%``). ``--geometry calib.json`` from ``calibrate`` brings its k and s stds along unless
``--geometry-std`` is given. They become ``FitOptions.assumption_std``.
"""

from __future__ import annotations

import argparse
import json
import math

from mecanum_jax.cli._options import assignments, geometry

KEYS = ("R", "r", "sx", "sy", "k", "s")


class Geometry(dict):
    """``--geometry``'s dict of R, r, sx, sy [m], with the relative stds a calibration file gave
    (``std``: None where it gave none)."""

    std: dict[str, float] | None = None


def _calibration_std(text: str, what: str) -> dict[str, float] | None:
    """Relative stds of k and s from a ``calibrate`` result file (None: not one, or no stds)."""
    try:
        with open(text, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, ValueError) as e:
        raise argparse.ArgumentTypeError(f"{what}: cannot read {text!r} ({e})") from None
    params = d.get("params") if isinstance(d, dict) else None
    out = {}
    for k in ("k", "s"):
        e = (params or {}).get(k)
        if isinstance(e, dict) and e.get("identified", True) and e.get("std") is not None and e.get("value"):
            rel = abs(float(e["std"]) / float(e["value"]))
            if math.isfinite(rel):
                out[k] = rel
    return out or None


def geometry_arg(text: str) -> Geometry:
    """``--geometry``: as `mecanum_jax.cli._options.geometry`, keeping a calibration
    file's k and s stds."""
    g = Geometry(geometry(text))
    if "=" not in text:
        g.std = _calibration_std(text, "--geometry")
    return g


def _relative(what: str):
    def parse(text: str) -> float:
        t = text.strip()
        try:
            v = float(t[:-1]) / 100 if t.endswith("%") else float(t)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: expected a relative std (0.03 or 3%), got {text!r}") from None
        if not math.isfinite(v) or v < 0:
            raise argparse.ArgumentTypeError(f"{what}: must be a relative std >= 0, got {text!r}")
        return v

    return parse


def geometry_std(text: str) -> dict[str, float]:
    """``--geometry-std``: ``R=3%,k=0.01``, a bare number (R, r, sx and sy), or a calibrate file."""
    t = text.strip()
    if "=" in t:
        out = assignments(t, KEYS, "--geometry-std", percent=True)
        bad = [k for k, v in out.items() if v < 0]
        if bad:
            raise argparse.ArgumentTypeError(f"--geometry-std: {', '.join(bad)} must be >= 0")
        return out
    try:
        v = _relative("--geometry-std")(t)
    except argparse.ArgumentTypeError:
        std = _calibration_std(t, "--geometry-std")
        if std is None:
            raise argparse.ArgumentTypeError(f"--geometry-std: {t!r} is not a calibrate result with "
                                             "k and s stds") from None
        return std
    return {k: v for k in ("R", "r", "sx", "sy")}


def add_arguments(group) -> None:
    """The options, in ``identify``'s group of what is known of the robot."""
    group.add_argument("--geometry-std", type=geometry_std, metavar="R=..,k=..|REL|CALIB.json",
                       help="relative std of the geometry (R, r, sx, sy, k = R + r, s = sx + sy), "
                            "propagated into the intervals (default: a --geometry calibrate file's, else exact)")
    group.add_argument("--mass-std", type=_relative("--mass-std"), metavar="REL",
                       help="relative std of --mass (0.05 or 5%%)")
    group.add_argument("--kt-std", type=_relative("--kt-std"), metavar="REL",
                       help="relative std of --kt (0.1 or 10%%)")
    group.add_argument("--smoothing-std", type=_relative("--smoothing-std"), metavar="REL",
                       help="relative std of the friction smoothing")


def assumption_std(args) -> dict[str, float] | None:
    """``FitOptions.assumption_std`` from the parsed options (None: everything exact)."""
    out = dict(args.geometry_std or getattr(args.geometry, "std", None) or {})
    for key, val in (("mass", args.mass_std), ("kt", args.kt_std), ("smoothing", args.smoothing_std)):
        if val is not None:
            out[key] = val
    return out or None
