"""``Limits`` and ``DesignOptions``: what the robot may do, and how to design its excitation.

Both are frozen dataclasses, as `identification.FitOptions` is, with a ``checked()``
that checks concrete values at the Python boundary (``OptionError``, one line naming the value
and the allowed range). What is known of the robot (the nominal parameters, the model, a known
mass) stays an argument of `identification.design_excitation`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from mecanum_jax import OptionError
from mecanum_jax.internal import check_finite, check_int, check_positive, check_range

from ._criteria import lookup


@dataclasses.dataclass(frozen=True)
class Limits:
    """What the nominal robot may do, enforced at every sample of a plan.

    Attributes:
        torque: wheel torque limit of the motors [N m].
        torque_margin: fraction of ``torque`` left for the robot's own feedback (the plan's
            feed-forward torques stay below ``(1 - torque_margin) * torque``).
        wheel_speed: wheel rate limit [rad/s].
        speed: body speed limit sqrt(v_x^2 + v_y^2) [m/s].
        yaw_rate: yaw rate limit [rad/s].
        acceleration: platform acceleration limit (planar, world frame) [m/s^2].
        room: (length along world x, width along world y) of the free floor [m].
        footprint: (length, width) of the robot's outline [m]; None: from the geometry,
            ``(2 (s_x + R + r), 2 s_y + R + r)`` (wheel centres plus a wheel).
        start: start pose (x, y, yaw) [m, m, rad] in room coordinates (the room spans
            [0, length] x [0, width]); None: the room's centre, yaw 0.
    """

    torque: float = 0.5
    torque_margin: float = 0.3
    wheel_speed: float = 20.0
    speed: float = 0.6
    yaw_rate: float = 2.0
    acceleration: float = 1.0
    room: tuple[float, float] = (3.0, 2.0)
    footprint: tuple[float, float] | None = None
    start: tuple[float, float, float] | None = None

    def replace(self, **changes: Any) -> Limits:
        """A copy with some limits changed."""
        return dataclasses.replace(self, **changes)

    def checked(self) -> Limits:
        """These limits, their values checked (``OptionError`` naming the first bad one).

        The room and the footprint are checked against each other by
        `identification.design_excitation`, which knows the geometry.
        """
        for name in ("torque", "wheel_speed", "speed", "yaw_rate", "acceleration"):
            check_positive(name, getattr(self, name))
        check_range("torque_margin", self.torque_margin, 0.0, 1.0, high_open=True)
        _pair("room", self.room)
        if self.footprint is not None:
            _pair("footprint", self.footprint)
        if self.start is not None:
            if len(tuple(self.start)) != 3:
                raise OptionError("start", self.start, "must be (x, y, yaw) [m, m, rad]")
            for v, n in zip(self.start, ("x", "y", "yaw"), strict=True):
                check_finite(f"start {n}", v)
            x, y, _ = self.start
            if not (0.0 <= x <= self.room[0] and 0.0 <= y <= self.room[1]):
                raise OptionError("start", tuple(self.start), f"lies outside the room [0, "
                                  f"{self.room[0]:g}] x [0, {self.room[1]:g}] m")
        return self

    def start_pose(self) -> tuple[float, float, float]:
        """The start pose: ``start``, or the room's centre with yaw 0."""
        if self.start is not None:
            return tuple(float(v) for v in self.start)
        return (0.5 * self.room[0], 0.5 * self.room[1], 0.0)


def _pair(name: str, v) -> None:
    try:
        a, b = (float(x) for x in v)
    except (TypeError, ValueError):
        raise OptionError(name, v, "must be (length, width) [m]") from None
    for x in (a, b):
        if not (math.isfinite(x) and x > 0):
            raise OptionError(name, v, "must be finite and > 0 [m]")


@dataclasses.dataclass(frozen=True)
class DesignOptions:
    """How to design an excitation.

    Attributes:
        duration: length of the plan [s].
        criterion: the name of a design criterion, one of ``identification.design.CRITERIA``
            (each described in the table of ``identification.design._criteria``); the
            default, 'd-optimal', maximises the log-determinant of the targets' Fisher
            information.
        harmonics: Fourier harmonics of the path per coordinate; None: one per
            ``1 / max_frequency`` s (at least 3).
        max_frequency: highest harmonic's frequency when ``harmonics`` is None [Hz]. 1 Hz (one
            harmonic per second): of 0.2, 0.5, 1 and 2 Hz, the family whose 20 s plans gave the
            smallest worst std of B, C, f fitted on the MuJoCo plant with rollers
            (``benchmarks/RESULTS.md``).
        starts: random starts of the optimiser (on its first family of harmonics).
        steps: L-BFGS iterations: half of it per start on the first family of the
            continuation over harmonics, 1.5 times it on each later family.
        learning_rate: unused (the step size of the Adam optimiser this one replaced; L-BFGS's
            steps come from its line search); kept so that existing calls still work.
        seed: seeds the random starts (and the baseline's random plans).
        window: shooting window of the fit the prediction is for [s] (``FitOptions.window``).
        smoothing: friction sigmoid sharpness (the paper's 10 by default).
        baseline: random plans of the baseline (0: none).
        g: gravity [m/s^2].
        disturbance: std of a white torque per wheel and log sample that the model does not
            explain (roller contacts, unmodelled friction) [N m], which the optimiser's
            criterion counts as effort noise beside the sensor's (the reported prediction does
            not): with it, larger torques and accelerations buy precision, as they do on a
            plant unlike the model; 0.02 N m (10% of a 0.2 N m torque limit) gave the MuJoCo
            plant's best plans of the values tried (``benchmarks/RESULTS.md``); 0: sensor noise
            only.
    """

    duration: float = 30.0
    criterion: str = "d-optimal"
    harmonics: int | None = None
    max_frequency: float = 1.0
    starts: int = 4
    steps: int = 30
    learning_rate: float = 0.08
    seed: int = 0
    window: float = 1.0
    smoothing: float = 10.0
    baseline: int = 20
    g: float = 9.81
    disturbance: float = 0.02

    def replace(self, **changes: Any) -> DesignOptions:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)

    def checked(self) -> DesignOptions:
        """These options, their values checked (``OptionError`` naming the first bad one)."""
        check_positive("duration", self.duration)
        lookup(self.criterion)
        if self.harmonics is not None:
            check_int("harmonics", self.harmonics, minimum=2)
        check_positive("max_frequency", self.max_frequency)
        check_int("starts", self.starts, minimum=1)
        check_int("steps", self.steps, minimum=0)
        check_positive("learning_rate", self.learning_rate)
        check_int("seed", self.seed, minimum=0)
        check_positive("window", self.window)
        check_positive("smoothing", self.smoothing)
        check_int("baseline", self.baseline, minimum=0)
        check_positive("g", self.g)
        check_finite("disturbance", self.disturbance)
        if self.disturbance < 0:
            raise OptionError("disturbance", self.disturbance, "must be >= 0 [N m]")
        if self.duration < 2 * self.window:
            raise OptionError("duration", self.duration, f"must hold at least two fit windows "
                              f"(2 x {self.window:g} s) for the path to excite and be measured")
        return self

    def n_harmonics(self) -> int:
        """The number of harmonics used."""
        if self.harmonics is not None:
            return int(self.harmonics)
        return max(3, int(round(self.duration * self.max_frequency)))
