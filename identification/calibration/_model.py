"""The kinematic-calibration model: wheel increments -> dead-reckoned pose of the capture body.

Unknowns (the global vector ``z``, in scaled coordinates: each entry is the parameter's change
from its nominal value in units of `SCALE`, the uncertainty a robot's owner starts with):

* ``k``: effective rolling radius R + r [m] of the longitudinal motion, ``k = k_nom e^(0.1 z)``;
* ``s``: half-sum s_x + s_y [m], ``s = s_nom e^(0.1 z)``;
* ``lateral``: ratio of the lateral to the longitudinal rolling radius (rollers slip sideways);
* ``heading_offset`` [rad]: yaw of the capture body minus the robot's heading;
* ``lever_x``, ``lever_y`` [m]: the capture body's origin in the robot frame, from the
  kinematic centre;
* ``time_offset`` [s]: the capture system stamps the pose of wheel time ``t`` at ``t + d``;
* with ``per_wheel``: ``wheel_e2``, ``wheel_e3``, ``wheel_e4``, the log of each wheel's radius
  relative to ``k`` expanded on the modal vectors e2, e3, e4 (orthogonal to e1, so ``k`` stays
  the common radius).

The forward kinematics are (2.16)-(2.18) of [HR2017] with ``k = R + r`` and ``s = s_x + s_y``:
``v_x = k/4 u1``, ``v_y = lateral k/4 u2``, ``dbeta = k/(4 s) u3`` with ``u = E^T dphi``
(``mecanum_jax.internal.modal``). A window integrates the wheel-angle *increments* of the log
(so encoder quantisation does not accumulate) from a start pose of the kinematic centre, with
the heading at each step's midpoint, and compares the capture body's pose (centre plus lever
arm, heading plus offset), interpolated at each capture stamp minus ``time_offset``, with the
capture sample.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mecanum_jax.internal import modal

BASE = ("k", "s", "lateral", "heading_offset", "lever_x", "lever_y", "time_offset")
WHEEL = ("wheel_e2", "wheel_e3", "wheel_e4")
LOG_PARAMS = ("k", "s", "lateral")  # positive: multiplicative in log coordinates
SCALE = {"k": 0.1, "s": 0.1, "lateral": 0.1, "heading_offset": 0.05, "lever_x": 0.05,
         "lever_y": 0.05, "time_offset": 0.05, "wheel_e2": 0.1, "wheel_e3": 0.1, "wheel_e4": 0.1}
UNITS = {"k": "m", "s": "m", "lateral": "1", "heading_offset": "rad", "lever_x": "m",
         "lever_y": "m", "time_offset": "s", "wheel_e2": "1", "wheel_e3": "1", "wheel_e4": "1",
         "k1": "m", "k2": "m", "k3": "m", "k4": "m", "velocity_scale": "1", "velocity_lag": "s",
         "N": "counts/rev"}


def names(per_wheel: bool) -> tuple[str, ...]:
    """Names of the global parameters, in the order of ``z``."""
    return BASE + (WHEEL if per_wheel else ())


class Params(NamedTuple):
    """Physical values of the calibration parameters (traced scalars)."""

    k: jax.Array
    s: jax.Array
    lateral: jax.Array
    heading_offset: jax.Array
    lever_x: jax.Array
    lever_y: jax.Array
    time_offset: jax.Array
    wheel: jax.Array  # (4,) relative radius of each wheel (ones without per_wheel)


def physical(z, nominal) -> Params:
    """Parameters from scaled coordinates ``z`` and ``nominal = [k_nom, s_nom]``."""
    sc = jnp.asarray([SCALE[n] for n in BASE], dtype=z.dtype)
    b = z[: len(BASE)] * sc
    if z.shape[0] > len(BASE):
        q = z[len(BASE):] * SCALE["wheel_e2"]
        e2 = jnp.asarray([-1.0, 1.0, 1.0, -1.0], z.dtype)
        e3 = jnp.asarray([-1.0, 1.0, -1.0, 1.0], z.dtype)
        e4 = jnp.asarray([1.0, 1.0, -1.0, -1.0], z.dtype)
        wheel = jnp.exp((q[0] * e2 + q[1] * e3 + q[2] * e4) / 2.0)
    else:
        wheel = jnp.ones(4, z.dtype)
    return Params(nominal[0] * jnp.exp(b[0]), nominal[1] * jnp.exp(b[1]), jnp.exp(b[2]),
                  b[3], b[4], b[5], b[6], wheel)


def body_increments(p: Params, dph):
    """Body-frame displacement increments (dx, dy) and heading increments from wheel-angle
    increments ``dph`` (L, 4), eqs. (2.16)-(2.18) with the calibrated radii."""
    u1, u2, u3, _ = modal((dph * p.wheel).T)
    return p.k / 4.0 * u1, p.lateral * p.k / 4.0 * u2, p.k / (4.0 * p.s) * u3  # (2.16)-(2.18)


def integrate(p: Params, x0, dph):
    """Dead-reckon the kinematic centre from ``x0 = [x, y, beta]`` over increments (L, 4).

    Returns (x, y, beta), each (L + 1,), the start included.
    """
    dx, dy, db = body_increments(p, dph)
    zero = jnp.zeros((1,), dph.dtype)
    beta = x0[2] + jnp.concatenate([zero, jnp.cumsum(db)])
    bm = beta[:-1] + 0.5 * db  # heading at each step's midpoint
    c, sn = jnp.cos(bm), jnp.sin(bm)
    x = x0[0] + jnp.concatenate([zero, jnp.cumsum(c * dx - sn * dy)])
    y = x0[1] + jnp.concatenate([zero, jnp.cumsum(sn * dx + c * dy)])
    return x, y, beta


def body_pose(p: Params, x, y, beta):
    """Pose of the capture body (x, y, yaw) from the centre's: lever arm and heading offset."""
    c, sn = jnp.cos(beta), jnp.sin(beta)
    return (x + c * p.lever_x - sn * p.lever_y, y + sn * p.lever_x + c * p.lever_y,
            beta + p.heading_offset)


def centre_pose(p: Params, bx, by, byaw):
    """Inverse of `body_pose`: the centre's [x, y, beta] from the capture body's pose."""
    beta = byaw - p.heading_offset
    c, sn = jnp.cos(beta), jnp.sin(beta)
    return jnp.stack([bx - c * p.lever_x + sn * p.lever_y, by - sn * p.lever_x - c * p.lever_y, beta])


def truth_at(p: Params, t, gt):
    """Ground truth (x, y, yaw) interpolated at wheel times ``t`` + the time offset.

    ``gt`` is (4, G): times, x, y, unwrapped yaw of one window's capture samples.
    """
    tq = t + p.time_offset
    return tuple(jnp.interp(tq, gt[0], gt[i]) for i in (1, 2, 3))


class Window(NamedTuple):
    """One window's data (leading window axis when batched).

    dph: (L, 4) wheel-angle increments; t: (L + 1,) wheel times (non-decreasing; padding
    repeats the last); gt: (4, G) the capture samples of the window (times, x, y, yaw);
    weight: (G, 3) residual weights of those samples (0 for padding and samples outside the
    window, robust weights otherwise).
    """

    dph: jax.Array
    t: jax.Array
    weight: jax.Array
    gt: jax.Array


def window_residual(z, x0, w: Window, nominal, sigma):
    """Weighted residuals (3 G,) of one window at its capture samples: capture-body position
    [m] / sigma[0] and heading [rad] / sigma[1].

    The dead-reckoned pose (smooth, on the wheel grid) is interpolated at each capture
    stamp minus the time offset, so the noisy capture samples are only observations (never
    interpolated: that would put their noise into the time offset's Jacobian and bias it).
    """
    p = physical(z, nominal)
    bx, by, byaw = body_pose(p, *integrate(p, x0, w.dph))
    tq = w.gt[0] - p.time_offset
    px, py, pyaw = (jnp.interp(tq, w.t, a) for a in (bx, by, byaw))
    r = jnp.stack([(px - w.gt[1]) / sigma[0], (py - w.gt[2]) / sigma[0],
                   (pyaw - w.gt[3]) / sigma[1]], axis=1)
    return (r * jnp.sqrt(w.weight)).reshape(-1)


def start_state(z, w: Window, nominal):
    """Start pose of the centre from the ground truth at the window's first instant."""
    p = physical(z, nominal)
    gx, gy, gyaw = truth_at(p, w.t[:1], w.gt)
    return centre_pose(p, gx[0], gy[0], gyaw[0])
