"""Reference trajectories and excitation signals.

* [`speed_profile`][mecanum_jax.speed_profile]: the speed profile (4.1) of [HR2017].
* [`section5_path`][mecanum_jax.section5_path]: the Section 5 check, a straight line at angle alpha with constant beta.
* [`Multisine`][mecanum_jax.Multisine], [`Chirp`][mecanum_jax.Chirp]: exciting wheel torques for identification
  experiments, seeded by a ``jax.random`` key; each is a pytree and a pure function of time.

The paper does not give the constants of (4.1); the defaults here are
``v_ust = 0.5 m/s``, ``c = 5 1/s``, ``t_r = 2 s``, ``t_h = 8 s`` over 10 s (README, "The paper's check").
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike, DTypeLike

from ._checks import check_finite, check_int, check_positive, check_shape, is_traced
from ._errors import OptionError
from ._kinematics import inverse_kinematics, world_to_body
from ._params import ModelParams
from ._section5 import ALPHA_SECTION5 as ALPHA_SECTION5
from ._section5 import BETA_SECTION5 as BETA_SECTION5
from ._section5 import C_PROFILE as C_PROFILE
from ._section5 import DURATION as DURATION
from ._section5 import T_H as T_H
from ._section5 import T_R as T_R
from ._section5 import V_UST as V_UST


def speed_profile(
    t: ArrayLike, v_ust: ArrayLike = V_UST, c: ArrayLike = C_PROFILE, t_r: ArrayLike = T_R,
    t_h: ArrayLike = T_H,
) -> jax.Array:
    """Speed of the point S, eq. (4.1): ``v_ust (sigma(c(t-t_r)) - sigma(c(t-t_h)))``.

    Args:
        t: time [s], any shape.
        v_ust: steady speed [m/s].
        c: steepness of the ramps [1/s].
        t_r: time of the speed-up ramp [s].
        t_h: time of the braking ramp [s].

    Returns:
        The speed [m/s], the shape of ``t``.
    """
    return v_ust * (jax.nn.sigmoid(c * (t - t_r)) - jax.nn.sigmoid(c * (t - t_h)))


def distance(t, v_ust, c, t_r, t_h):
    """Distance travelled by S [m], the integral of (4.1) from 0 to t (softplus is the integral
    of the logistic sigmoid); the arguments are those of ``speed_profile``."""

    def prim(t):
        return v_ust / c * (jax.nn.softplus(c * (t - t_r)) - jax.nn.softplus(c * (t - t_h)))

    return prim(t) - prim(jnp.zeros_like(t))


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class PathPoint:
    """Set kinematics at time t: world pose, world velocity and acceleration (each [x, y, beta])."""

    pose: Any
    vel: Any
    acc: Any


def section5_path(
    t: ArrayLike, alpha: ArrayLike = ALPHA_SECTION5, beta: ArrayLike = BETA_SECTION5,
    v_ust: ArrayLike = V_UST, c: ArrayLike = C_PROFILE, t_r: ArrayLike = T_R, t_h: ArrayLike = T_H,
) -> PathPoint:
    """The Section 5 path: S moves from the origin along ``y = tan(alpha) x`` (5.1) with speed (4.1).

    The platform angle stays ``beta``. Exact derivatives by forward-mode AD.

    Args:
        t: time [s] (a scalar; vmap for many).
        alpha: angle of the path [rad].
        beta: constant heading of the platform [rad].
        v_ust: steady speed [m/s].
        c: steepness of the ramps [1/s].
        t_r: time of the speed-up ramp [s].
        t_h: time of the braking ramp [s].

    Returns:
        A ``PathPoint``: the pose ``[x_S, y_S, beta]`` [m, m, rad] and its first and second
        time derivatives.
    """

    def s_of(t):
        return distance(t, v_ust, c, t_r, t_h)

    s, v = jax.jvp(s_of, (t,), (jnp.ones_like(t),))
    a = jax.jvp(lambda t: jax.jvp(s_of, (t,), (jnp.ones_like(t),))[1], (t,), (jnp.ones_like(t),))[1]
    ca, sa = math.cos(alpha), math.sin(alpha)
    b = jnp.full_like(s, beta)
    z = jnp.zeros_like(s)
    return PathPoint(
        pose=jnp.stack([s * ca, s * sa, b]),
        vel=jnp.stack([v * ca, v * sa, z]),
        acc=jnp.stack([a * ca, a * sa, z]),
    )


def path_wheel_kinematics(p: ModelParams, point: PathPoint):
    """Wheel rates and accelerations along a path with constant beta, from (3.31)-(3.32), (2.9).

    Valid for paths whose beta is constant (as in Section 5), where the body-frame acceleration is
    the rotated world acceleration.

    Args:
        p: lumped parameters and geometry ([`ModelParams`][mecanum_jax.ModelParams]).
        point: a point of the path ([`section5_path`][mecanum_jax.section5_path]): pose and its derivatives.

    Returns:
        ``(dphi, ddphi)``: wheel rates [rad/s] and accelerations [rad/s^2], (4,) each.
    """
    beta = point.pose[2]
    dphi = inverse_kinematics(p, world_to_body(beta, point.vel))
    ddphi = inverse_kinematics(p, world_to_body(beta, point.acc))
    return dphi, ddphi


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class Multisine:
    """Sum of sinusoids per wheel: ``tau_i(t) = offset_i + sum_j a_ij sin(2 pi f_j t + phi_ij)``.

    A pytree, called as ``tau(t, state)``: a torque input of [`simulate`][mecanum_jax.simulate].

    Attributes:
        amplitude: (4, K) amplitudes [N m].
        freq: (K,) frequencies [Hz].
        phase: (4, K) phases [rad].
        offset: (4,) constant torques [N m].
    """

    amplitude: Any
    freq: Any
    phase: Any
    offset: Any

    def __call__(self, t, state=None):
        arg = 2.0 * jnp.pi * self.freq * t + self.phase
        return self.offset + jnp.sum(self.amplitude * jnp.sin(arg), axis=-1)


def multisine(
    key: jax.Array, amplitude: ArrayLike = 0.05, f_min: float = 0.1, f_max: float = 2.0,
    n_freqs: int = 8, offset: ArrayLike = 0.0, dtype: DTypeLike | None = None,
) -> Multisine:
    """A random-phase multi-sine per wheel with independent phases on each wheel.

    Independent phases excite all four wheel modes, including ``[1, 1, -1, -1]`` (the fourth
    mode that only the printed model has), so logs made with it can separate A, B and C.

    Args:
        key: ``jax.random`` key.
        amplitude: total RMS-like amplitude per wheel [N m]; split evenly over the frequencies.
        f_min: lowest frequency [Hz]; the frequencies are log-spaced.
        f_max: highest frequency [Hz].
        n_freqs: number of sinusoids.
        offset: constant torque per wheel [N m] (scalar or (4,)).
        dtype: float dtype of the leaves (default: JAX's default float).

    Returns:
        A [`Multisine`][mecanum_jax.Multisine], a torque input ``tau(t, state)``.

    Raises:
        OptionError: ``n_freqs`` not an integer >= 1, a band that is not ``0 < f_min <= f_max``,
            an amplitude that is not finite and >= 0, or an offset that is not finite, scalar or (4,).

    Examples:
        A torque signal for identification, a pure function of time:

        >>> import jax
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> p = mj.ModelParams.paper()
        >>> tau = mj.multisine(jax.random.key(0), amplitude=0.05)
        >>> s0 = mj.State.from_body(p, jnp.zeros(3))
        >>> tau(0.5, s0).shape  # four wheel torques [N m] at t = 0.5 s
        (4,)
        >>> traj = mj.simulate(p, s0, tau, 1e-3, 2000)  # 2 s driven by it
    """
    n_freqs = check_int("n_freqs", n_freqs, minimum=1)
    check_positive("f_min", f_min)
    check_positive("f_max", f_max)
    if not is_traced((f_min, f_max)) and not f_max >= f_min:
        raise OptionError("f_max", f_max, f"must be >= f_min ({f_min:g})")
    check_positive("amplitude", amplitude, allow_zero=True)
    check_finite("offset", check_shape("offset", offset, (), (4,)))
    dtype = dtype or jnp.zeros(()).dtype
    freq = jnp.geomspace(f_min, f_max, n_freqs).astype(dtype)
    phase = jax.random.uniform(key, (4, n_freqs), dtype, 0.0, 2.0 * jnp.pi)
    amp = jnp.full((4, n_freqs), amplitude * math.sqrt(2.0 / n_freqs), dtype)
    return Multisine(amp, freq, phase, jnp.broadcast_to(jnp.asarray(offset, dtype), (4,)))


@jax.tree_util.register_dataclass  # every field a data leaf, in field order
@dataclasses.dataclass(frozen=True)
class Chirp:
    """Linear chirp per wheel from f0 to f1 over ``duration``.

    ``tau_i(t) = a_i sin(2 pi (f0 t + (f1-f0) t^2 / (2 T)) + phase_i)``; a pytree, called as
    ``tau(t, state)``.

    Attributes:
        amplitude: (4,) amplitudes [N m].
        f0: start frequency [Hz].
        f1: end frequency [Hz].
        duration: sweep time T [s].
        phase: (4,) phases [rad].
    """

    amplitude: Any
    f0: Any
    f1: Any
    duration: Any
    phase: Any

    def __call__(self, t, state=None):
        tc = jnp.clip(t, 0.0, self.duration)
        arg = 2.0 * jnp.pi * (self.f0 * tc + (self.f1 - self.f0) * tc**2 / (2.0 * self.duration))
        return self.amplitude * jnp.sin(arg + self.phase)


def chirp(
    key: jax.Array, amplitude: ArrayLike = 0.05, f0: float = 0.1, f1: float = 3.0,
    duration: float = 10.0, dtype: DTypeLike | None = None,
) -> Chirp:
    """A chirp with a random phase per wheel (so the four wheel modes are all excited).

    Args:
        key: ``jax.random`` key (draws the phases).
        amplitude: amplitude per wheel [N m].
        f0: start frequency [Hz].
        f1: end frequency [Hz].
        duration: sweep time [s].
        dtype: float dtype of the leaves (default: JAX's default float).

    Returns:
        A [`Chirp`][mecanum_jax.Chirp], a torque input ``tau(t, state)``.

    Raises:
        OptionError: ``amplitude``, ``f0`` or ``f1`` not finite and >= 0, or ``duration`` not
            finite and > 0.
    """
    for name, value in (("amplitude", amplitude), ("f0", f0), ("f1", f1)):
        check_positive(name, value, allow_zero=True)
    check_positive("duration", duration)
    dtype = dtype or jnp.zeros(()).dtype
    phase = jax.random.uniform(key, (4,), dtype, 0.0, 2.0 * jnp.pi)
    amp = jnp.full((4,), amplitude, dtype)
    c = functools.partial(jnp.asarray, dtype=dtype)
    return Chirp(amp, c(f0), c(f1), c(duration), phase)
