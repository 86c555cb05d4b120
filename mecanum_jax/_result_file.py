"""Reading the JSON results the project writes: ``identify`` fits and ``calibrate`` calibrations.

Both share one layout (``identification.FitResult.to_json`` and the calibration result)::

    {"kind": "fit" | "calibration",              # absent in fits written before the key
     "model": "paper" | "rolling",                # fits only
     "geometry": {"R": ..., "r": ..., "sx": ..., "sy": ...},   # [m]
     "units": {name: unit},
     "params": {name: {"value", "std", "ci95", "identified"[, "fixed"]}},
     "covariance": {"names": [...], "matrix": [[...]]}, ...}

`read_result_file` is the one reader: ``simulate --params``, ``montecarlo --from-fit``
and every ``--geometry FILE`` go through it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

import numpy as np

from ._errors import OptionError
from ._params import GEOMETRY


@dataclasses.dataclass(frozen=True)
class ResultFile:
    """An ``identify`` or ``calibrate`` result read back.

    Attributes:
        path: where it was read from.
        kind: ``"fit"`` or ``"calibration"``.
        values: parameter name -> value (every entry with a finite value).
        identified: parameter name -> whether the result called it identified.
        geometry: R, r, sx, sy [m] (those present), or an empty dict.
        geometry_identified: for a calibration, R, r, sx, sy -> whether the calibration
            identified the value behind it (k = R + r, s = sx + sy; from the file's
            ``geometry_identified``, else from its k and s where it has them); empty for a fit
            (its geometry was given, not fitted).
        covariance_names, covariance: the covariance block (may be empty).
        raw: the whole JSON object.
    """

    path: str
    kind: str
    values: dict[str, float]
    identified: dict[str, bool]
    geometry: dict[str, float]
    covariance_names: tuple[str, ...]
    covariance: np.ndarray
    raw: dict[str, Any]
    geometry_identified: dict[str, bool] = dataclasses.field(default_factory=dict)

    def unidentified_geometry(self) -> str:
        """One line naming the geometry entries the calibration did not identify ("" if none)."""
        bad = [k for k in GEOMETRY if k in self.geometry_identified
               and not self.geometry_identified[k]]
        if not bad:
            return ""
        return (f"{self.path}: geometry {', '.join(bad)} not identified by that calibration "
                "(the file holds the nominal values there, or, if written before the calibration "
                "said so, values the log did not determine)")


def _finite(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def read_result_file(path: str | os.PathLike, option: str = "result file") -> ResultFile:
    """Read an ``identify`` / ``calibrate`` JSON file.

    Args:
        path: the file.
        option: how messages name it (``"--from-fit"``, ``"--geometry"``).

    Raises:
        OptionError: unreadable, not JSON, or not in the layout above (the message says what is
            missing).
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except OSError as e:
        raise OptionError(option, path, f"cannot be read ({e.strerror or e})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise OptionError(option, path, f"is not JSON ({e})") from None
    if not isinstance(d, dict) or not isinstance(d.get("params", {}), dict):
        raise OptionError(option, path, "is not an identify or calibrate result (no 'params' object)")
    values, identified = {}, {}
    for name, entry in (d.get("params") or {}).items():
        value = entry.get("value") if isinstance(entry, dict) else entry
        if _finite(value):
            values[name] = float(value)
            identified[name] = bool(entry.get("identified", True)) if isinstance(entry, dict) else True
    geometry = d.get("geometry") or {}
    if not isinstance(geometry, dict) or not all(_finite(v) for k, v in geometry.items() if k in GEOMETRY):
        raise OptionError(option, path, "'geometry' must map R, r, sx, sy to numbers")
    geometry = {k: float(v) for k, v in geometry.items() if k in GEOMETRY}
    cov = d.get("covariance") or {}
    names = tuple(cov.get("names", []) if isinstance(cov, dict) else [])
    try:
        matrix = np.asarray(cov.get("matrix", np.zeros((0, 0))) if isinstance(cov, dict) else [], dtype=float)
    except (TypeError, ValueError):
        raise OptionError(option, path, "'covariance.matrix' is not a matrix of numbers") from None
    if matrix.size == 0:
        matrix = np.zeros((len(names), len(names))) if not names else matrix
    if matrix.shape != (len(names), len(names)):
        raise OptionError(option, path, f"covariance matrix of shape {matrix.shape} does not match "
                                        f"its {len(names)} names")
    kind = d.get("kind") or ("calibration" if "calibration" in d else "fit")
    gid = d.get("geometry_identified")
    if isinstance(gid, dict):
        gid = {k: bool(v) for k, v in gid.items() if k in GEOMETRY}
    elif kind == "calibration":  # a file from before the key: k and s say
        gid = {g: identified[p] for g, p in (("R", "k"), ("r", "k"), ("sx", "s"), ("sy", "s"))
               if g in geometry and p in identified}
    else:
        gid = {}
    return ResultFile(path, str(kind), values, identified, geometry, names, matrix, d, gid)
