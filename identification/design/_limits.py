"""How much of each limit a plan uses, sample by sample (used / allowed, 1 at the limit).

Limits ([`Limits`][identification.Limits]): wheel torque with the feedback margin
(``|tau_i| <= (1 - margin) tau_max``), wheel speed ``|dphi_i|``, body speed
``sqrt(v_x^2 + v_y^2)``, yaw rate ``|w_z|``, planar acceleration ``|d^2 [x, y] / dt^2|`` and
the room: the four corners of the footprint (length along body x, width along body y, centred
on the platform's centre S), rotated by the yaw, stay inside ``[0, L] x [0, W]``; its usage is
the largest corner distance from the room's centre line over the half size, in x or y.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._signals import Signals

NAMES = ("torque", "wheel_speed", "speed", "yaw_rate", "acceleration", "room")
UNITS = {"torque": "N m", "wheel_speed": "rad/s", "speed": "m/s", "yaw_rate": "rad/s",
         "acceleration": "m/s^2", "room": ""}


def usage(sig: Signals, limits, footprint) -> dict:
    """Per limit, the (N,) ratio used / allowed at every sample.

    Args:
        sig: the plan's signals.
        limits: a checked [`Limits`][identification.Limits].
        footprint: (length, width) [m].
    """
    tau_ok = (1.0 - limits.torque_margin) * limits.torque
    v = sig.v_body
    out = {
        "torque": jnp.max(jnp.abs(sig.tau), axis=1) / tau_ok,
        "wheel_speed": jnp.max(jnp.abs(sig.dphi), axis=1) / limits.wheel_speed,
        "speed": jnp.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2 + 1e-30) / limits.speed,
        "yaw_rate": jnp.abs(v[:, 2]) / limits.yaw_rate,
        "acceleration": jnp.sqrt(sig.acc[:, 0] ** 2 + sig.acc[:, 1] ** 2 + 1e-30) / limits.acceleration,
    }
    out["room"] = room_usage(sig.pose, limits.room, footprint)
    return out


def corners(pose, footprint):
    """(N, 4, 2) world corners of the footprint at the poses (N, 3)."""
    L, W = footprint
    dx = jnp.asarray([L, L, -L, -L], pose.dtype) / 2.0
    dy = jnp.asarray([W, -W, W, -W], pose.dtype) / 2.0
    c, s = jnp.cos(pose[:, 2:3]), jnp.sin(pose[:, 2:3])
    x = pose[:, 0:1] + c * dx - s * dy
    y = pose[:, 1:2] + s * dx + c * dy
    return jnp.stack([x, y], axis=-1)


def room_usage(pose, room, footprint):
    """(N,) largest corner offset from the room's centre over the room's half size."""
    xy = corners(pose, footprint)
    half = jnp.asarray(room, pose.dtype) / 2.0
    r = jnp.abs(xy - half) / half  # (N, 4, 2)
    return jnp.max(r, axis=(1, 2))


def allowed(limits) -> dict[str, float]:
    """The allowed value of each limit, in its unit (the room's as 1: inside)."""
    return {"torque": (1.0 - limits.torque_margin) * limits.torque,
            "wheel_speed": limits.wheel_speed, "speed": limits.speed,
            "yaw_rate": limits.yaw_rate, "acceleration": limits.acceleration, "room": 1.0}
