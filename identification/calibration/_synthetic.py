"""Synthetic calibration logs with known truth, set up like the real robot's (tests, benchmarks).

The robot drives a smooth random body-velocity profile (translating and turning, or without
rotation); the wheels follow by the inverse kinematics (2.5)-(2.9) of [HR2017] with the *true*
rolling radius, half-sum and lateral scale; the log records what the real one does:

* wheel positions as motor encoder ticks (``counts_per_rev`` N, gear ``gear_ratio`` T),
  converted to wheel radians with the nominal N and T (as ``read_log`` does with
  ``position_unit="ticks"``), at ``rate`` Hz;
* the velocity field as an integer motor speed in rad/min, ``velocity_lag`` s late, converted
  to wheel rad/s;
* capture poses at ``pose_rate`` Hz of a body placed by hand (``heading_offset``, lever arm),
  stamped ``time_offset`` s late, with white noise, a fraction of held samples (the previous
  pose again with a new stamp) and optionally a few gross outliers.
"""

from __future__ import annotations

import math
import types

import numpy as np

from mecanum_jax.logs import Log

TRUTH = {"k": 0.0714, "s": 0.3615, "lateral": 0.985, "heading_offset": math.radians(3.0),
         "lever_x": 0.008, "lever_y": -0.006, "time_offset": 0.035, "velocity_lag": 0.02}
NOMINAL = {"k": 0.070, "s": 0.369}


def _profile(rng, t, amplitude, n=4):
    f = rng.uniform(0.02, 0.25, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    a = rng.uniform(0.5, 1.0, n)
    return amplitude * np.sum(a[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None]), 0) / np.sqrt(n / 2)


def _cumtrapz(y, dt):
    return np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(0.5 * (y[1:] + y[:-1]) * dt, axis=0)])


def _poses(t, x, y, yaw):
    try:
        from mecanum_jax.logs import Poses
    except ImportError:  # a reader without ground truth: a stand-in with the same fields
        return types.SimpleNamespace(t=t, x=x, y=y, yaw=yaw, topic="/robot/pose",
                                     msgtype="geometry_msgs/msg/PoseStamped", frame="world",
                                     n_held=0, yaw_rate=None, t_yaw_rate=None)
    return Poses(t=t, x=x, y=y, yaw=yaw, topic="/robot/pose",
                 msgtype="geometry_msgs/msg/PoseStamped", frame="world", n_held=0)


def calibration_log(
    seed: int = 0,
    *,
    duration: float = 60.0,
    rate: float = 49.0,
    pose_rate: float = 169.0,
    rotation: bool = True,
    counts_per_rev: int = 42,
    gear_ratio: float = 5.0,
    position_noise: float = 5e-4,
    yaw_noise: float = math.radians(0.1),
    held: float = 0.3,
    outliers: int = 0,
    truth: dict | None = None,
    speed: float = 0.3,
    sideways: float = 0.4,
) -> Log:
    """A synthetic log of the real robot's kind with ground truth in ``Log.pose``.

    Args:
        seed: seeds the motion and every noise.
        duration: length [s].
        rate: wheel (joint state) rate [Hz].
        pose_rate: capture (ground truth) rate [Hz].
        rotation: turn as well as translate (False: the heading never changes).
        counts_per_rev: the encoder's N counts per motor turn.
        gear_ratio: the motor:wheel gear ratio T.
        position_noise: capture position noise, standard deviation [m].
        yaw_noise: capture heading noise, standard deviation [rad].
        held: fraction of capture samples that repeat the previous pose.
        outliers: number of capture samples moved 5 cm (a marker swap).
        truth: true values overriding `TRUTH` (k, s, lateral, heading_offset, lever_x,
            lever_y, time_offset, velocity_lag; ``wheel``: four radii relative to k).
        speed: amplitude of the forward speed [m/s].
        sideways: amplitude of the sideways speed, as a fraction of ``speed``.

    Returns:
        A [`Log`][mecanum_jax.logs.Log] whose ``geometry`` is the nominal one (k 0.070 m,
        s 0.369 m) and whose ``truth`` holds the true calibration values.
    """
    tr = dict(TRUTH, **(truth or {}))
    rng = np.random.default_rng(seed)
    h = 1e-3
    tf = np.arange(-1.0, duration + 1.0, h)
    vx = _profile(rng, tf, speed)
    vy = _profile(rng, tf, sideways * speed)
    w = _profile(rng, tf, 0.6) if rotation else np.zeros_like(tf)
    beta = _cumtrapz(w, h)
    c, sn = np.cos(beta), np.sin(beta)
    x, y = _cumtrapz(c * vx - sn * vy, h), _cumtrapz(sn * vx + c * vy, h)
    k, s, lat = tr["k"], tr["s"], tr["lateral"]
    u1, u2, u3 = 4 * vx / k, 4 * vy / (k * lat), 4 * s * w / k
    dphi = np.stack([u1 - u2 - u3, u1 + u2 + u3, u1 + u2 - u3, u1 - u2 + u3], 1) / 4  # (2.5)-(2.8)
    dphi = dphi / np.asarray(tr.get("wheel", np.ones(4)), float)  # wheel i's radius k wheel[i]
    phi = _cumtrapz(dphi, h) + rng.uniform(0, 50, 4)
    tw = np.arange(0.0, duration, 1.0 / rate)
    NT = counts_per_rev * gear_ratio
    ticks = np.floor(np.stack([np.interp(tw, tf, phi[:, i]) for i in range(4)], 1) * NT / (2 * np.pi))
    motor = np.round(np.stack([np.interp(tw - tr["velocity_lag"], tf, dphi[:, i]) for i in range(4)], 1)
                     * gear_ratio * 60.0)
    tg = np.arange(0.0, duration, 1.0 / pose_rate)
    tc = tg - tr["time_offset"]  # the pose stamped tg is the robot's at wheel time tg - d
    bx, by, bb = (np.interp(tc, tf, a) for a in (x, y, beta))
    cb, sb = np.cos(bb), np.sin(bb)
    gx = bx + cb * tr["lever_x"] - sb * tr["lever_y"] + rng.normal(0, position_noise, len(tg))
    gy = by + sb * tr["lever_x"] + cb * tr["lever_y"] + rng.normal(0, position_noise, len(tg))
    gyaw = bb + tr["heading_offset"] + rng.normal(0, yaw_noise, len(tg))
    if outliers:
        j = rng.choice(len(tg), outliers, replace=False)
        gx[j] += 0.05
    for j in np.flatnonzero(rng.uniform(size=len(tg)) < held):
        if j:
            gx[j], gy[j], gyaw[j] = gx[j - 1], gy[j - 1], gyaw[j - 1]
    gyaw = (gyaw + np.pi) % (2 * np.pi) - np.pi
    log = Log(t=tw, phi=ticks * 2 * np.pi / NT, dphi=motor / (60.0 * gear_ratio), tau=None,
              dt=1.0 / rate, geometry={"R": NOMINAL["k"] / 2, "r": NOMINAL["k"] / 2,
                                       "sx": NOMINAL["s"] / 2, "sy": NOMINAL["s"] / 2},
              truth=dict(tr, N=counts_per_rev, T=gear_ratio), effort_kind="absent",
              source=f"synthetic-calibration:seed{seed}")
    log.pose = _poses(tg, gx, gy, gyaw)
    return log
