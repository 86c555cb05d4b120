"""The design problem of one robot: from its nominal parameters, the options, the limits and the
noise to the `Problem` that the optimiser, the baseline and the prediction work on.

The nominal values are those the fit reports (A, B, C, N f, f; A from the mass (3.9) when it is
known); the problem is refused (``OptionError``) when no plan can meet the limits: a torque
limit at or below the friction torque N f, a footprint larger than the room, or one that fits
only at another start yaw than the one given (the message says which).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError

from .._fit import n_substeps
from .._model import Spec
from .._params import FRICTION, FRICTION_KEYS
from ._information import Setting, target_transform
from ._options import DesignOptions, Limits
from ._path import basis, coefficient_scale, family_width
from ._problem import Data, Static, bounds_of, decimation
from ._targets import Targets, choose_targets


class Problem(NamedTuple):
    """One design problem (what `build` returns).

    Attributes:
        p: the nominal ModelParams in float64 (f averaged over the wheels; A from a known mass).
        d: the traced part (``_problem.Data``).
        st: the static part (``_problem.Static``).
        nominal: the nominal values, name -> value (A, B, C, Nf, f).
        targets: what the plan makes identifiable (``_targets.Targets``).
        footprint: the robot's outline (length, width) [m].
        limits: the checked ``Limits`` (as numbers: ``d.bounds``).
    """

    p: mj.ModelParams
    d: Data
    st: Static
    nominal: dict[str, float]
    targets: Targets
    footprint: tuple[float, float]
    limits: Limits


def default_footprint(p: mj.ModelParams) -> tuple[float, float]:
    """The footprint from the geometry: ``(2 (s_x + R + r), 2 s_y + R + r)`` [m]."""
    k = float(p.R) + float(p.r)
    return (2.0 * (float(p.sx) + k), 2.0 * float(p.sy) + k)


def _nominal_values(p: mj.ModelParams) -> dict[str, float]:
    out = {"A": float(p.A), "B": float(p.B), "C": float(p.C)}
    for t in FRICTION:  # each friction torque (N f) and field (f)
        f = float(np.mean(np.asarray(getattr(p, t.field))))
        out.update({t.key: t.torque(f, float(mj.normal_force(p))), t.field: f})
    return out


def _check_feasible(p, lim: Limits, footprint, nominal_v) -> None:
    tau_ok = (1.0 - lim.torque_margin) * lim.torque
    friction = sum(nominal_v[k] for k in FRICTION_KEYS)
    if tau_ok <= friction:
        raise OptionError("torque limit", lim.torque, f"leaves {tau_ok:.3g} N m for the plan "
                          f"after the {lim.torque_margin:.0%} feedback margin, not above the "
                          f"nominal friction torque N f = {friction:.3g} N m: no plan "
                          "can move the robot")
    L, W = footprint
    if L >= lim.room[0] or W >= lim.room[1]:
        if not (W < lim.room[0] and L < lim.room[1]):
            raise OptionError("room", tuple(lim.room), f"is smaller than the footprint "
                              f"{L:g} x {W:g} m")
    x, y, yaw = lim.start_pose()  # the outline's extent along the room's axes at the start yaw
    c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
    if L * c + W * s >= lim.room[0] or L * s + W * c >= lim.room[1]:
        turn = L >= lim.room[0] or W >= lim.room[1]  # it fits only turned 90 degrees
        to = np.pi / 2 if turn else 0.0
        raise OptionError("start", (x, y, yaw), f"puts the footprint {L:g} x {W:g} m across the room "
                          f"{lim.room[0]:g} x {lim.room[1]:g} m at yaw {yaw:g} rad; it fits "
                          f"{'only turned 90 degrees' if turn else 'unturned'}: start at yaw "
                          f"{to:.4f} rad (x, y, yaw = {x:g}, {y:g}, {to:.4f})")


def build(nominal, opts: DesignOptions, lim: Limits, model, mass, noise, rate, n_sub=None) -> Problem:
    """The design problem of a robot (call inside ``jax.enable_x64(True)``).

    Args:
        nominal: the robot's ModelParams.
        opts: the checked design options.
        lim: the checked limits.
        model: the model to be fitted, 'paper' or 'rolling'.
        mass: known total mass [kg], or None.
        noise: the checked sensor-noise model (``mecanum_jax.logs.Sensor``), per sample.
        rate: the rate the log is sampled at [Hz], the grid's.
        n_sub: the fit's RK4 substeps; None: the fit's rule for this robot (``n_substeps``).

    Raises:
        OptionError: limits no plan can meet (module docstring), a window under 4 samples.
    """
    p = jax.tree.map(lambda v: None if v is None else jnp.asarray(v, jnp.float64), nominal)
    p = p.replace(f=jnp.mean(p.f)) if np.ndim(p.f) else p
    footprint = tuple(float(v) for v in (lim.footprint or default_footprint(p)))
    nominal_v = _nominal_values(p)
    _check_feasible(p, lim, footprint, nominal_v)
    targets = choose_targets(model, mass is not None)
    rate = float(rate)
    dt = 1.0 / rate
    L = int(round(opts.window * rate))
    if L < 4:
        raise OptionError("window", opts.window, f"is under 4 samples at {rate:g} Hz")
    N = int(round(opts.duration * rate)) + 1
    W = N // L
    fixed_names = ("A",) if mass is not None else ()
    A_known = mass * (float(p.R) + float(p.r)) ** 2 / 8.0 if mass is not None else None  # (3.9)
    if A_known is not None:
        p = p.replace(A=jnp.asarray(A_known))
        nominal_v = _nominal_values(p)
    if n_sub is None:
        n_sub = n_substeps(nominal_v, dt, opts.smoothing, model)
    spec = Spec(model, targets.free, fixed_names, "zoh", n_sub, L)
    setting = Setting(spec, targets, rate, W)
    refs = jnp.asarray([nominal_v[n] for n in targets.free])
    fixed = jnp.asarray([nominal_v[n] for n in fixed_names])
    geo = jnp.asarray([float(p.R), float(p.r), float(p.sx), float(p.sy), float(p.g)])
    sharp = jnp.asarray(opts.smoothing)
    Kmax = family_width(opts.n_harmonics())  # every family up to Kmax: one program (_problem)
    T = float(opts.duration)
    scale = coefficient_scale(Kmax, T, jnp.asarray([lim.speed, lim.speed, lim.yaw_rate]))
    Tmat = target_transform(nominal_v, targets)
    pose0 = jnp.asarray(lim.start_pose())
    t = jnp.arange(N) * dt
    d = Data(p, t, scale, pose0, jnp.asarray(T), (refs, fixed, geo, sharp), Tmat, sharp,
             basis(t, Kmax, T), bounds_of(lim), jnp.asarray(footprint))
    st = Static(setting, noise, opts.criterion, model, decimation(rate, L), float(opts.disturbance))
    return Problem(p, d, st, nominal_v, targets, footprint, lim)
