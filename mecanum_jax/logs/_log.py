"""The in-memory log: what ``mecanum_jax.logs.read_log`` returns and identification consumes.

NumPy only (no JAX, no mcap), so identification and tests can build logs directly.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np


class Odometry(dict):
    """``Log.odom``: (T,) arrays by name, ``x``, ``y`` [m], ``yaw`` [rad] and the body twist
    ``vx``, ``vy`` [m/s], ``w`` [rad/s].

    The heading is ``yaw``, as in [`Poses`][mecanum_jax.logs.Poses] and ROS poses (the core's
    ``State`` and ``Trajectory`` keep the paper's ``beta``). ``odom["beta"]``, its name before
    0.2, still reads it, with a ``DeprecationWarning``; a dict given with ``beta`` is renamed.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if "beta" in self and "yaw" not in self:
            warnings.warn("the odometry key 'beta' is deprecated: the heading is 'yaw' (as in "
                          "Log.pose)", DeprecationWarning, stacklevel=3)
            self["yaw"] = self.pop("beta")

    def __missing__(self, key):
        if key == "beta" and "yaw" in self:
            warnings.warn("Log.odom['beta'] is deprecated: use Log.odom['yaw'] (as in Log.pose)",
                          DeprecationWarning, stacklevel=2)
            return self["yaw"]
        raise KeyError(key)

    def get(self, key, default=None):
        return self[key] if key in self or (key == "beta" and "yaw" in self) else default


@dataclasses.dataclass
class Log:
    """Uniform-time wheel data of one robot, wheels in paper order 1 FL, 2 FR, 3 RL, 4 RR.

    Attributes:
        t: (T,) seconds from the log's start, uniform spacing ``dt``.
        phi: (T, 4) wheel angles [rad].
        dphi: (T, 4) wheel rates [rad/s].
        tau: (T, 4) wheel torques [N m], or None when the log has no usable effort.
        dt: sample period [s].
        hold: how tau acted between samples: 'zoh', 'linear', or None when unknown
            (foreign logs).
        geometry: {'R', 'r', 'sx', 'sy'} [m] from metadata, or None.
        mass: total mass m_pc [kg] from metadata, or None.
        truth: true parameters of a simulated log ({'A','B','C','f','model', ...}), or None.
        odom: an `Odometry` dict of (T,) arrays 'x', 'y', 'yaw', 'vx', 'vy', 'w' (body
            twist) from an Odometry topic, interpolated onto ``t`` (for simulated logs), or
            None. ('beta' is the deprecated name of 'yaw'.)
        pose: ground-truth [`Poses`][mecanum_jax.logs.Poses] at their own times (not
            resampled, held samples dropped), or None.
        joint_names: the four joint names found, in wheel order.
        effort_kind: 'torque', 'current' (already multiplied by kt if given) or 'absent'.
        source: path of the file (or bag directory) read.
        warnings: human-readable one-line warnings gathered while reading.
        metadata: all MCAP metadata records, {name: {key: value}}.
        start_ns: epoch time [ns] of t = 0 on the clock used (0 when not from a file).
        clock: the timestamps used: 'header' (header.stamp), 'log' (log time) or ''.
        topic: the joint-state topic read ('' when not from a file).
        rate_check: the velocity field checked against the rate of the positions
            ([`RateCheck`][mecanum_jax.logs.RateCheck]), or None when one of them was missing (or
            ``velocity_unit='derive'``); an inconsistent one is also in ``warnings``.
        digest: SHA-256 of the wheel data on the grid (equal logs give equal digests).
        meta_effort: what the log's metadata says the effort field holds, or None.
    """

    t: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    tau: np.ndarray | None
    dt: float
    hold: str | None = None
    geometry: dict[str, float] | None = None
    mass: float | None = None
    truth: dict[str, Any] | None = None
    odom: dict[str, np.ndarray] | None = None
    pose: Any = None
    joint_names: tuple[str, ...] = ()
    effort_kind: str = "torque"
    source: str = ""
    warnings: list[str] = dataclasses.field(default_factory=list)
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)
    start_ns: int = 0
    clock: str = ""
    topic: str = ""
    rate_check: Any = None
    digest: str = ""
    meta_effort: str | None = None

    def __post_init__(self):
        if self.odom is not None and not isinstance(self.odom, Odometry):
            self.odom = Odometry(self.odom)  # a plain dict; 'beta' becomes 'yaw' (deprecated)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0
