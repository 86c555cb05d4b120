"""Closed-loop tracking of a plan in the MuJoCo test plant: the robot's own wheel controller.

A robot that plays an experiment-design plan
([`ExcitationPlan`][identification.ExcitationPlan]) does not apply the plan's torques open
loop: its wheel controller tracks the planned wheel motion, with the plan's torques (computed
from the nominal robot, which may be wrong) as feed-forward. Per wheel i, at each log instant
t_k, the controller applies

    tau_i = clip(tau_ff,i(t_k) + kp (phi_ref,i(t_k) - phi_i) + kd (dphi_ref,i(t_k) - dphi_i),
                 -tau_max, tau_max)

and holds it until the next instant (a controller running at the log rate). ``phi_ref`` is the
integral of the plan's wheel rates (trapezoid rule) from the robot's wheel angles at ``t = 0``;
``tau_max`` is the plan's torque limit unless the controller names one. The log records the
applied (clipped) torque as the effort, as a driver publishes it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mecanum_jax import OptionError


@dataclasses.dataclass(frozen=True)
class WheelPD:
    """A wheel-level PD controller with feed-forward torque, saturated at the torque limit.

    Attributes:
        kp: angle gain [N m/rad].
        kd: rate gain [N m s/rad].
        feedforward: add the plan's torques (the nominal robot's inverse dynamics).
        torque_limit: saturation [N m] per wheel; None: the plan's ``limits.torque``.

    Examples:
        >>> from identification.export import WheelPD
        >>> WheelPD(kp=2.0, kd=0.1).checked().kd
        0.1
    """

    kp: float = 2.0
    kd: float = 0.1
    feedforward: bool = True
    torque_limit: float | None = None

    def checked(self) -> WheelPD:
        """The controller, every gain checked (finite, >= 0; the limit > 0).

        Raises:
            OptionError: a gain or limit out of range (one line naming it).
        """
        for name in ("kp", "kd"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise OptionError(f"controller.{name}", v, "must be a finite number >= 0")
        lim = self.torque_limit
        if lim is not None and (not isinstance(lim, int | float) or not math.isfinite(lim) or lim <= 0):
            raise OptionError("controller.torque_limit", lim, "must be a finite number > 0, or None")
        return self


@dataclasses.dataclass(frozen=True)
class PlanReference:
    """What the controller tracks, sampled at the log instants (made by `plan_reference`).

    Attributes:
        phi: (n + 1, 4) wheel angles [rad] from 0 at ``t = 0``.
        dphi: (n + 1, 4) wheel rates [rad/s].
        tau: (n + 1, 4) feed-forward torques [N m] (zero without feed-forward).
        tau_max: the saturation [N m].
        kp: angle gain [N m/rad].
        kd: rate gain [N m s/rad].
    """

    phi: np.ndarray
    dphi: np.ndarray
    tau: np.ndarray
    tau_max: float
    kp: float
    kd: float

    def torque(self, k: int, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """The applied torque (4,) [N m] at log instant ``k`` for the measured wheel angles
        (from their value at ``t = 0``) [rad] and rates [rad/s]."""
        u = self.tau[k] + self.kp * (self.phi[k] - phi) + self.kd * (self.dphi[k] - dphi)
        return np.clip(u, -self.tau_max, self.tau_max)


def plan_reference(plan: Any, controller: WheelPD | None, t: np.ndarray) -> PlanReference:
    """The controller's reference at the instants ``t`` [s] of the log (module docstring).

    Args:
        plan: an [`ExcitationPlan`][identification.ExcitationPlan] (its ``t``, ``dphi``,
            ``tau``, ``limits.torque``).
        controller: the `WheelPD` (None: the default one).
        t: (n + 1,) log instants [s], from 0.

    Raises:
        OptionError: a bad controller, or a plan without wheel rates.
    """
    ctl = (controller or WheelPD()).checked()
    if not isinstance(ctl, WheelPD):
        raise OptionError("controller", type(ctl).__name__, "must be a WheelPD")
    tp = np.asarray(getattr(plan, "t", None), dtype=float)
    dp = np.asarray(getattr(plan, "dphi", None), dtype=float)
    if tp.ndim != 1 or dp.shape != (tp.size, 4):
        raise OptionError("plan", type(plan).__name__, "must have t (N,) and dphi (N, 4), as an ExcitationPlan")
    tau_p = np.asarray(plan.tau, dtype=float) if ctl.feedforward else np.zeros_like(dp)
    phi_p = np.concatenate([np.zeros((1, 4)), np.cumsum(0.5 * (dp[1:] + dp[:-1]) * np.diff(tp)[:, None], axis=0)])
    ts = np.asarray(t, dtype=float) + tp[0]
    interp = lambda a: np.stack([np.interp(ts, tp, a[:, i]) for i in range(4)], axis=1)  # noqa: E731 (at rest after the end)
    lim = float(ctl.torque_limit if ctl.torque_limit is not None else plan.limits.torque)
    return PlanReference(interp(phi_p), interp(dp), interp(tau_p), lim, float(ctl.kp), float(ctl.kd))
