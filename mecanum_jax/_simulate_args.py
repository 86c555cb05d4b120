"""Checks of the arguments of ``step``, ``simulate`` and ``simulate_platform`` (``_simulate``).

Where Python values enter, before tracing: the static options by name, every shape (also of
traced values, whose shapes are known at trace time) and every concrete number, each failure an
[`OptionError`][mecanum_jax.OptionError] naming the argument, its value and its allowed range. Traced
values pass: there is no exception inside a traced program.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._checks import check_choice, check_finite, check_int, check_positive, check_shape, is_traced, shape_of
from ._errors import OptionError
from ._friction import split_smoothing
from ._models import check_model
from ._params import ModelParams, check_params
from ._state import check_state

INTEGRATORS = ("rk4", "heun", "euler")
HOLDS = ("zoh", "linear")
_COVER_RTOL = 1e-9  # relative slack of "the samples cover the steps" (dt and sample_dt round off)


def check_options(model, integrator, hold):
    """The static options, by name (``OptionError`` naming the allowed values)."""
    check_model(model)
    check_choice("integrator", integrator, INTEGRATORS)
    check_choice("hold", hold, HOLDS)


def check_call(p, state, smoothing, state_name):
    """Parameters, state and smoothing at the boundary (shapes always, concrete values)."""
    if not isinstance(p, ModelParams):
        raise OptionError("p", f"<{type(p).__name__}>", "must be a mecanum_jax.ModelParams "
                          "(PhysicalParams.to_model() gives one)")
    check_params(p)
    check_state(state, state_name)
    kind, sharp = split_smoothing(smoothing)
    if kind == "sigmoid":
        check_positive("smoothing", check_shape("smoothing", sharp, ()))


def check_time(name, x, *, positive=False):
    """A time argument: a scalar, finite (and > 0 with ``positive``) where concrete."""
    check_shape(name, x, ())
    return check_positive(name, x) if positive else check_finite(name, x)


def prepare(tau, dt, n_steps, hold, sample_dt, save_every):
    """Check the time grid and the torque input at the Python boundary and settle n_steps.

    Raises:
        OptionError: a bad shape, a concrete ``dt`` or ``sample_dt`` that is not finite and
            > 0, a fractional or non-positive ``n_steps``, a ``save_every`` that does not divide
            it, non-finite torque samples, or more steps than the samples cover.
    """
    if not callable(tau):
        shape = shape_of("tau", tau)
        if shape != (4,) and not (len(shape) == 2 and shape[0] >= 1 and shape[1] == 4):
            raise OptionError("tau", f"<array of shape {shape}>",
                              "must be a callable, a (4,) array or (n_samples, 4) samples")
        check_finite("tau", tau)
    check_time("dt", dt, positive=True)
    sample_dt = dt if sample_dt is None else check_time("sample_dt", sample_dt, positive=True)
    samples = not callable(tau) and jnp.ndim(tau) == 2
    concrete = not is_traced((dt, sample_dt))
    span = None  # time the samples cover [s]
    if samples and concrete:
        span = (jnp.shape(tau)[0] - (1 if hold == "linear" else 0)) * float(sample_dt)
    if n_steps is None:
        if not samples:
            raise OptionError("n_steps", None, "is required when tau is a callable or a constant")
        if span is None:
            raise OptionError("n_steps", None, "is required when dt or sample_dt is traced")
        n_steps = max(int(round(span / float(dt))), 1)
    n_steps = check_int("n_steps", n_steps, minimum=1)
    save_every = check_int("save_every", save_every, minimum=1)
    if n_steps % save_every:
        raise OptionError("save_every", save_every, f"must divide n_steps ({n_steps})")
    if span is not None and n_steps * float(dt) > span * (1.0 + _COVER_RTOL):
        raise OptionError("n_steps", n_steps, f"must be <= {int(span / float(dt) * (1 + _COVER_RTOL))}: "
                          f"{jnp.shape(tau)[0]} samples at sample_dt = {float(sample_dt):g} s cover {span:g} s "
                          f"with hold={hold!r}, {n_steps} steps of dt = {float(dt):g} s need "
                          f"{n_steps * float(dt):g} s")
    return n_steps, sample_dt
