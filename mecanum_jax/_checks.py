"""Checks of concrete argument values where Python values enter (tier 1 of STYLE.md's errors).

Each check raises [`OptionError`][mecanum_jax.OptionError], one line naming the argument, the
value and the allowed range. A traced value (inside ``jit``, ``vmap`` or ``grad``) passes
unchecked: there is no exception inside a traced program, and the caller who traces owns it.

No JAX at import (the log reader uses these checks, and ``log-info`` runs without JAX): a
value can only be a tracer or a JAX array once JAX is imported, so ``sys.modules`` decides.
"""

from __future__ import annotations

import math
import numbers
import sys
from typing import Any

import numpy as np

from ._errors import OptionError


def is_traced(x: Any) -> bool:
    """True if ``x`` (or any leaf of it) is a JAX tracer."""
    jax = sys.modules.get("jax")
    if jax is None or not hasattr(jax, "tree_util"):  # no JAX yet: nothing can be traced
        return False
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(x))


def _is_array(x: Any) -> bool:
    """A NumPy or JAX array (JAX's only when JAX is imported: else there is none)."""
    jax = sys.modules.get("jax")
    return isinstance(x, np.ndarray) or (jax is not None and isinstance(x, getattr(jax, "Array", ())))


def _values(name: str, x: Any) -> np.ndarray | None:
    if is_traced(x):
        return None
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise OptionError(name, x, "must be a number") from None
    return a


def check_finite(name: str, x: Any) -> Any:
    """``x`` must be finite (no NaN, no inf); returns ``x``."""
    a = _values(name, x)
    if a is not None and not np.all(np.isfinite(a)):
        raise OptionError(name, _show(x), "must be finite (not NaN or inf)")
    return x


def check_positive(name: str, x: Any, *, allow_zero: bool = False) -> Any:
    """``x`` must be finite and > 0 (>= 0 with ``allow_zero``); returns ``x``."""
    a = _values(name, x)
    if a is not None:
        bad = ~np.isfinite(a) | ((a < 0) if allow_zero else (a <= 0))
        if np.any(bad):
            raise OptionError(name, _show(x), "must be finite and " + (">= 0" if allow_zero else "> 0"))
    return x


def check_range(name: str, x: Any, low: float = -math.inf, high: float = math.inf, *,
                low_open: bool = False, high_open: bool = False) -> Any:
    """``x`` must be finite and within ``[low, high]`` (open ends as asked); returns ``x``."""
    a = _values(name, x)
    if a is not None:
        ok = np.isfinite(a) & ((a > low) if low_open else (a >= low)) & ((a < high) if high_open else (a <= high))
        if not np.all(ok):
            lo = ("(" if low_open else "[") + f"{low:g}"
            hi = f"{high:g}" + (")" if high_open else "]")
            raise OptionError(name, _show(x), f"must be finite and in {lo}, {hi}")
    return x


def check_int(name: str, n: Any, minimum: int | None = None, maximum: int | None = None) -> int:
    """``n`` must be an integer (an integral float or a 0-d integer array is accepted) within the
    bounds; returns ``int(n)``."""
    if is_traced(n):
        raise OptionError(name, "<traced value>", "must be a concrete integer (it fixes the shape of the "
                          "computation; mark it static)")
    if _is_array(n) and np.ndim(n) == 0:
        n = np.asarray(n).item()
    lo = "" if minimum is None else f">= {minimum}"
    hi = "" if maximum is None else f"<= {maximum}"
    bounds = "".join(" " + b for b in (" and ".join(b for b in (lo, hi) if b),) if b)
    if isinstance(n, bool) or not isinstance(n, numbers.Real | np.integer | np.floating):
        raise OptionError(name, n, "must be an integer" + bounds)
    if isinstance(n, float | np.floating) and not (math.isfinite(n) and float(n).is_integer()):
        raise OptionError(name, n, "must be a whole number" + bounds)
    n = int(n)
    if (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        raise OptionError(name, n, "must be an integer" + bounds)
    return n


def check_choice(name: str, x: Any, choices) -> Any:
    """``x`` must be one of ``choices``; returns ``x``."""
    if x not in choices:
        raise OptionError(name, x, "must be one of " + ", ".join(repr(c) for c in choices))
    return x


def check_shape(name: str, x: Any, *shapes: tuple[int, ...]) -> Any:
    """``x`` must have one of ``shapes`` (checked on concrete and traced arrays alike).

    A traced value has its shape at trace time, so this check also runs inside ``jit`` and
    ``vmap`` (where each robot sees its unbatched shape). Returns ``x``.
    """
    s = shape_of(name, x)
    if s not in [tuple(t) for t in shapes]:
        allowed = " or ".join(str(tuple(t)) for t in shapes)
        raise OptionError(name, f"<array of shape {s}>", f"must have shape {allowed}")
    return x


def shape_of(name: str, x: Any) -> tuple[int, ...]:
    """The shape of ``x`` (of a tracer too); ``OptionError`` if ``x`` is no array (a ragged list)."""
    try:
        return tuple(np.shape(x))
    except (TypeError, ValueError):
        raise OptionError(name, f"<{type(x).__name__}>", "must be an array") from None


def _show(x: Any) -> Any:
    """``x`` as a message shows it: a number or a short list as itself, a long array summarised."""
    if isinstance(x, int | float | str):
        return x
    a = np.asarray(x)
    if a.size <= 4:
        return a.item() if a.ndim == 0 else a.tolist()
    return f"<array with {np.count_nonzero(~np.isfinite(a))} non-finite of {a.size}>"
