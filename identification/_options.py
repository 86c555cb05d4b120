"""``FitOptions``: every setting of [`identification.fit`][identification.fit] besides what is known of the robot.

What is known (model, geometry, mass, fixed values, starting values) stays an argument of
``fit``; how to fit goes in one frozen dataclass, as diffrax groups its step-size controller
settings, and is handed on as a whole. [`FitOptions.checked`][identification.FitOptions.checked] checks concrete values
at the Python boundary (``OptionError``, one line naming the value and the allowed range).
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

from mecanum_jax import OptionError
from mecanum_jax.internal import check_choice, check_int, check_positive

from ._assumptions import check_assumption_std
from ._choices import INITIALS, METHODS, VISCOUS
from ._params import FIXABLE, GEOMETRY_KEYS

RENAMED = {"sharpness": "smoothing"}  # old keyword -> new (deprecated for one release)


@dataclasses.dataclass(frozen=True)
class FitOptions:
    """How to fit.

    Attributes:
        initial: 'regression' (closed form first) or 'given' (start from ``init``).
        window: shooting-window length [s].
        smoothing: friction sigmoid sharpness of the model fitted (a positive number or
            'paper', the paper's 10); None: the log's own (the ``smoothing`` it was simulated
            with), else the paper's.
        continuation: sharpen the friction sigmoid in stages.
        effort_scale: fit a torque constant ``kt`` (effort x kt = torque); None: when the logs'
            effort is a current.
        bias: fit a constant effort bias per wheel.
        viscous: None, 'scalar' or 'wheel': fit viscous friction b dphi.
        per_wheel_f: fit N f per wheel.
        per_wheel_gain: fit a relative effort gain per wheel (a weak drive), the four gains'
            product held at 1 (their common scale is kt's; the log cannot say which wheel is
            right, so their spread widens the intervals of what scales with the effort).
        delay: fit a constant delay between effort and motion (0 to one sample period).
        per_log: fleet mode: one parameter set per log, all logs in one vmapped run.
        method: 'lm' (Levenberg-Marquardt, exact Jacobian), 'lbfgs' or 'adam' (optax).
        max_iter: iterations of the final stage.
        rtol: stop when an accepted step lowers the cost by less than this fraction.
        g: gravity [m/s^2].
        progress: draw a progress bar with the loss on stderr.
        assumption_std: relative standard deviations of values the fit holds exact, propagated
            into the intervals (``{"R": 0.03}``: the hub radius known to 3%; keys R, r, sx, sy,
            k = R + r, s = sx + sy, mass, kt, smoothing; see ``docs/identify.md``); None: exact.
    """

    initial: str = "regression"
    window: float = 1.0
    smoothing: float | str | None = None
    continuation: bool = True
    effort_scale: bool | None = None
    bias: bool = False
    viscous: str | None = None
    per_wheel_f: bool = False
    per_wheel_gain: bool = False
    delay: bool = False
    per_log: bool = False
    method: str = "lm"
    max_iter: int = 100
    rtol: float = 1e-10
    g: float = 9.81
    progress: bool = False
    assumption_std: dict[str, float] | None = None

    def replace(self, **changes: Any) -> FitOptions:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)

    def checked(self) -> FitOptions:
        """These options, their values checked (``OptionError`` naming the first bad one)."""
        check_choice("initial", self.initial, INITIALS)
        check_choice("method", self.method, METHODS)
        check_choice("viscous", self.viscous, (None, *VISCOUS))
        check_positive("window", self.window)
        check_positive("rtol", self.rtol)
        check_positive("g", self.g)
        check_int("max_iter", self.max_iter, minimum=1)
        check_assumption_std(self.assumption_std)
        if not isinstance(self.per_wheel_gain, bool):
            raise OptionError("per_wheel_gain", self.per_wheel_gain, "must be True or False")
        s = self.smoothing
        if s is not None and s != "paper":
            if isinstance(s, str) or isinstance(s, bool):
                raise OptionError("smoothing", s, "must be 'paper' or a sharpness > 0 (an exact "
                                  "sgn cannot be fitted)")
            check_positive("smoothing", s)
        return self


def options_from(options: FitOptions | None, kwargs: dict[str, Any]) -> FitOptions:
    """``options`` with keyword settings applied (old names accepted with a DeprecationWarning).

    Raises:
        TypeError: an unknown keyword (as Python does for a misspelt argument).
        OptionError: a setting given under both its old and new name.
    """
    base = options if options is not None else FitOptions()
    if not isinstance(base, FitOptions):
        raise TypeError(f"options must be a FitOptions, got {type(base).__name__}")
    fields = {f.name for f in dataclasses.fields(FitOptions)}
    changes = {}
    for key, value in kwargs.items():
        if key in RENAMED:
            new = RENAMED[key]
            warnings.warn(f"fit({key}=...) is deprecated; use {new}=...", DeprecationWarning,
                          stacklevel=3)
            if new in kwargs:
                raise OptionError(key, value, f"is the old name of {new}: give only {new}")
            key = new
        if key not in fields:
            raise TypeError(f"fit() got an unexpected keyword argument {key!r}")
        changes[key] = value
    return base.replace(**changes) if changes else base


def check_known(geometry: dict[str, float] | None, mass: Any, fix: dict[str, float] | None,
                init: Any) -> None:
    """Concrete checks of what ``fit`` is told about the robot (before any log is touched)."""
    for key, val in (geometry or {}).items():
        if key not in GEOMETRY_KEYS:
            raise OptionError("geometry", key, f"unknown key (use {', '.join(GEOMETRY_KEYS)})")
        check_positive(f"geometry[{key!r}]", val, allow_zero=key == "r")

    if mass is not None and mass != "metadata":
        try:
            m = float(mass)
        except (TypeError, ValueError):
            raise OptionError("mass", mass, "must be a number [kg] or 'metadata'") from None
        check_positive("mass", m)
    for key, val in (fix or {}).items():
        if key not in FIXABLE:
            raise OptionError("fix", key, f"unknown parameter (use {', '.join(FIXABLE)})")
        check_positive(f"fix[{key!r}]", val)
    if mass is not None and fix and "A" in fix:
        raise OptionError("fix", "A", "and mass both set A = m_pc (R+r)^2 / 8: give only one of "
                          "them (drop --fix A= or --mass)")
    if isinstance(init, dict):
        for key, val in init.items():
            check_positive(f"init[{key!r}]", val)
            if fix and key in fix:
                raise OptionError("init", key, f"is also fixed (fix[{key!r}]): a fixed value has "
                                  "no start; drop one of them")
