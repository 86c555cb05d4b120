"""Option parsers shared by the subcommands: ``NAME=VALUE[,...]`` lists and ``--geometry``.

Each raises ``argparse.ArgumentTypeError`` (argparse prints it as ``error: argument --x: ...``
and exits 2), so a bad option fails before anything is computed.
"""

from __future__ import annotations

import argparse
import math
import sys

GEOMETRY = ("R", "r", "sx", "sy")  # the geometry fields of ModelParams (internal.GEOMETRY; no JAX here)


def number(text: str, what: str = "", *, positive: bool = False, allow_zero: bool = False) -> float:
    """A finite float (``> 0`` with ``positive``, ``>= 0`` with ``allow_zero`` too).

    Args:
        text: the option's value.
        what: how messages name it (``"--fix A"``); leave it empty in an argparse ``type=``
            (``type=lambda s: number(s, positive=True)``), whose message names the option.
        positive, allow_zero: the allowed range.
    """
    head = f"{what}: " if what else ""
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{head}{text!r} is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{head}{text!r} must be finite")
    if positive and not (x > 0 or (allow_zero and x == 0)):
        raise argparse.ArgumentTypeError(f"{head}{text!r} must be {'>= 0' if allow_zero else '> 0'}")
    return x


def assignments(text: str, allowed: tuple[str, ...], what: str, *, percent: bool = False) -> dict[str, float]:
    """Parse ``"A=1e-3,B=2e-4"`` into ``{"A": 1e-3, "B": 2e-4}``.

    Args:
        text: the option's value.
        allowed: the names it may set.
        what: the option, for messages (``"--fix"``).
        percent: values may end in ``%`` (divided by 100).

    Raises:
        argparse.ArgumentTypeError: a malformed item, an unknown or repeated name, or a value
            that is not a finite number.
    """
    out: dict[str, float] = {}
    for part in text.split(","):
        if not part.strip():
            continue
        key, sep, val = part.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or key not in allowed:
            raise argparse.ArgumentTypeError(
                f"{what}: expected NAME=VALUE with NAME in {', '.join(allowed)}, got {part.strip()!r}")
        if key in out:
            raise argparse.ArgumentTypeError(f"{what}: {key} is given twice")
        scale = 1.0
        if percent and val.endswith("%"):
            val, scale = val[:-1], 0.01
        out[key] = number(val, f"{what} {key}") * scale
    return out


def geometry(text: str) -> dict[str, float]:
    """``--geometry``: ``R=..,r=..,sx=..,sy=..`` [m], or an ``identify`` / ``calibrate`` JSON file.

    From a file, the geometry block is taken (a calibration's rolling radius and half-sum are
    its ``R + r`` and ``sx + sy``).
    """
    if "=" not in text:
        import pathlib

        from mecanum_jax.internal import read_result_file

        path = pathlib.Path(text)
        if not path.is_file():
            raise argparse.ArgumentTypeError(f"--geometry: expected R=..,r=..,sx=..,sy=.. or a result "
                                             f"file; no file {text!r}")
        try:
            res = read_result_file(path, "--geometry")
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
        g = res.geometry
        if res.unidentified_geometry():
            print(f"warning: --geometry {res.unidentified_geometry()}", file=sys.stderr)
        what = f"--geometry {text}"
    else:
        g, what = assignments(text, GEOMETRY, "--geometry"), "--geometry"
    missing = [k for k in GEOMETRY if k not in g]
    if missing:
        raise argparse.ArgumentTypeError(f"{what} needs R, r, sx and sy; missing {', '.join(missing)}")
    bad = [k for k in GEOMETRY if not g[k] > 0]
    if bad:
        raise argparse.ArgumentTypeError(f"{what}: {', '.join(bad)} must be > 0")
    return g
