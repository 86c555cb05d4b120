"""Sensor realism for simulated logs: what a real robot's drivers would have published.

The one sensor-noise model of the project: [`simulate_log`][mecanum_jax.logs.simulate_log] and
[`write_log`][mecanum_jax.logs.write_log] apply it to a written log, ``identification.synthetic_log``
to an in-memory one, and the experiment design (``identification.design_excitation``) predicts
the fit's precision under it. All effects are seeded (``numpy.random.default_rng(seed)``) and
off by default.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from numpy.typing import ArrayLike


@dataclasses.dataclass(frozen=True)
class Sensor:
    """How the published joint states differ from the simulated truth.

    Attributes:
        ticks_per_rev: encoder resolution; positions are rounded to whole ticks (None: exact).
        velocity_std: white noise on the published wheel rates [rad/s].
        effort_std: white noise on the published effort [N m].
        effort_rel: white noise on the published effort, as a fraction of each wheel's RMS
            torque over the log (0.02 is "2% effort noise").
        stamp_jitter: standard deviation of ``header.stamp`` about the true sample time [s]
            (clipped to a quarter of the sample period, so stamps stay in order).
        latency: mean delay from ``header.stamp`` to the recorder's log time [s].
        latency_jitter: standard deviation of that delay [s] (log times stay non-decreasing).
        drop: probability that a message is lost (all topics of that instant).
    """

    ticks_per_rev: int | None = None
    velocity_std: float = 0.0
    effort_std: float = 0.0
    effort_rel: float = 0.0
    stamp_jitter: float = 0.0
    latency: float = 0.0
    latency_jitter: float = 0.0
    drop: float = 0.0

    @classmethod
    def realistic(cls) -> Sensor:
        """A plausible small-robot setup: 4096-tick encoders, 0.01 rad/s rate noise, 2% effort
        noise, 0.1 ms stamp jitter, 2 ms +- 0.5 ms recorder latency, 0.2% dropped messages."""
        return cls(ticks_per_rev=4096, velocity_std=0.01, effort_rel=0.02, stamp_jitter=1e-4,
                   latency=2e-3, latency_jitter=5e-4, drop=0.002)

    def is_ideal(self) -> bool:
        """Whether every effect is off."""
        return all(getattr(self, f.name) == f.default for f in dataclasses.fields(Sensor))

    def checked(self) -> Sensor:
        """This sensor, its values checked (``OptionError`` naming the first bad field)."""
        from mecanum_jax.internal import check_int, check_positive, check_range

        if self.ticks_per_rev is not None:
            check_int("ticks_per_rev", self.ticks_per_rev, minimum=1)
        for name in ("velocity_std", "effort_std", "effort_rel", "stamp_jitter", "latency",
                     "latency_jitter"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_range("drop", self.drop, 0.0, 1.0, high_open=True)
        return self

    def to_metadata(self) -> dict[str, str]:
        return {f"sensor_{k}": repr(v) for k, v in dataclasses.asdict(self).items()}

    def apply(self, t: ArrayLike, phi: ArrayLike, dphi: ArrayLike, tau: ArrayLike, seed: int = 0):
        """Publishable samples from the true ones.

        Args:
            t: (T,) true sample times [s] from the log start.
            phi: (T, 4) true wheel angles [rad].
            dphi: (T, 4) true wheel rates [rad/s].
            tau: (T, 4) true torques [N m].
            seed: seeds every random effect.

        Returns:
            dict with 'stamp' and 'log' ((T,) float seconds), 'phi', 'dphi', 'tau', and
            'keep' ((T,) bool, False for dropped messages).
        """
        rng = np.random.default_rng(seed)
        t = np.asarray(t, float)
        phi, dphi, tau = self.measure(phi, dphi, tau, rng)
        n = len(t)
        period = float(np.median(np.diff(t))) if n > 1 else 1.0
        jitter = np.clip(self.stamp_jitter * rng.standard_normal(n), -period / 4, period / 4)
        stamp = t + jitter
        delay = self.latency + self.latency_jitter * rng.standard_normal(n)
        log = np.maximum.accumulate(t + np.maximum(delay, 0.0))
        keep = rng.random(n) >= self.drop
        keep[0] = keep[-1] = True  # keep the log's span
        return dict(stamp=stamp, log=log, phi=phi, dphi=dphi, tau=tau, keep=keep)

    def measure(self, phi: ArrayLike, dphi: ArrayLike, tau: ArrayLike, rng: np.random.Generator):
        """The measured values of true samples: what every log, written or in memory, records.

        Args:
            phi: (T, 4) true wheel angles [rad]; rounded to whole ticks.
            dphi: (T, 4) true wheel rates [rad/s]; ``velocity_std`` white noise added.
            tau: (T, 4) true torques [N m]; white noise of ``effort_std`` plus ``effort_rel``
                times each wheel's RMS torque added.
            rng: the generator the noise is drawn from (rates first, then efforts).

        Returns:
            ``(phi, dphi, tau)``, new arrays.
        """
        phi, dphi, tau = (np.array(a, float) for a in (phi, dphi, tau))
        if self.ticks_per_rev:
            q = 2.0 * math.pi / self.ticks_per_rev
            phi = np.round(phi / q) * q
        if self.velocity_std:
            dphi = dphi + self.velocity_std * rng.standard_normal(dphi.shape)
        scale = self.effort_std + self.effort_rel * np.sqrt(np.mean(tau**2, axis=0))
        if np.any(scale):
            tau = tau + scale * rng.standard_normal(tau.shape)
        return phi, dphi, tau
