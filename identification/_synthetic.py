"""Synthetic logs from the simulator, with realistic sensor noise (tests, benchmarks, demos).

A :class:`~mecanum_jax.logs._log.Log` built here looks like what ``read_log`` returns for a
simulated MCAP file: uniform time, wheel angles and rates sampled at the log rate, the effort
samples that drove the motion held between samples (``hold="zoh"``), the geometry, and the
true parameters in ``truth``. :class:`SensorNoise` adds what real sensors do:

* encoder quantisation: ``phi`` rounded to ``2 pi / ticks_per_rev``;
* white noise on the wheel rates (``rate_std`` [rad/s]);
* effort noise: white, ``effort_rel_std`` times the RMS of the effort (the motion is driven by
  the clean effort; the log records the noisy one, as a current sensor would);
* timestamp jitter: each sample is taken at ``t_j + e_j`` with ``e_j ~ N(0, jitter_std)`` but
  stamped ``t_j`` (values interpolated linearly from the fine simulation grid).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError
from mecanum_jax.internal import E, check_int
from mecanum_jax.logs import Log

from ._params import FRICTION, PHYSICAL


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """Sensor-noise model of a synthetic log (all zero: a noise-free log).

    Attributes:
        ticks_per_rev: encoder counts per wheel revolution, or None for exact angles.
        rate_std: standard deviation of white wheel-rate noise [rad/s].
        effort_rel_std: effort noise standard deviation as a fraction of the effort's RMS.
        jitter_std: timestamp jitter standard deviation [s].
        log_rate: the rate the wheel rates and efforts are logged at [Hz]; what experiment
            design (:func:`identification.design_excitation`) counts samples at, the noise
            above being per sample (:func:`synthetic_log` takes its own ``rate``).
    """

    ticks_per_rev: int | None = None
    rate_std: float = 0.0
    effort_rel_std: float = 0.0
    jitter_std: float = 0.0
    log_rate: float = 200.0

    @classmethod
    def realistic(cls) -> SensorNoise:
        """A typical hobby-robot sensor set: 4096-count encoders, 0.05 rad/s rate noise, 2%
        effort noise, 0.2 ms timestamp jitter, logged at 200 Hz."""
        return cls(ticks_per_rev=4096, rate_std=0.05, effort_rel_std=0.02, jitter_std=2e-4,
                   log_rate=200.0)

    def checked(self) -> SensorNoise:
        """This noise model, its values checked (``OptionError`` naming the first bad one)."""
        from mecanum_jax.internal import check_positive

        if self.ticks_per_rev is not None:
            check_int("ticks_per_rev", self.ticks_per_rev, minimum=1)
        for name in ("rate_std", "effort_rel_std", "jitter_std"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_positive("log_rate", self.log_rate)
        return self


def _interp_rows(t_fine: np.ndarray, y: np.ndarray, t_query: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t_query, t_fine, y[:, i]) for i in range(y.shape[1])], axis=1)


def log_from_trajectory(
    traj: mj.Trajectory,
    p: mj.ModelParams,
    *,
    decimate: int = 1,
    tau_samples: Any = None,
    noise: SensorNoise | None = None,
    seed: int = 0,
    model: str = "paper",
    smoothing: Any = "paper",
    hold: str = "zoh",
    source: str = "synthetic",
) -> Log:
    """Turn a simulated trajectory into a :class:`Log`, optionally with sensor noise.

    Args:
        traj: trajectory saved on a fine uniform grid (``simulate`` with ``save_every=1``).
        p: the true parameters (stored in ``truth``; geometry and mass from them).
        decimate: keep every ``decimate``-th instant (log period = ``decimate`` x grid step).
        tau_samples: the effort samples that drove the simulation, one per log sample (shape
            (T, 4)); default: the trajectory's torque at the kept instants.
        noise: sensor noise, default none.
        seed: seed of the noise.
        model: the model that produced the trajectory, recorded in ``truth``.
        smoothing: the friction sgn approximation it used, recorded in ``truth``.
        hold: how the effort acted between samples ('zoh' or 'linear').
        source: text for ``Log.source``.

    Returns:
        A Log with ``truth = {'A', 'B', 'C', 'f', 'model', 'smoothing'}``.

    Raises:
        OptionError: if ``decimate`` < 1 or leaves under two instants.
    """
    decimate = check_int("decimate", decimate, minimum=1)
    noise = noise or SensorNoise()
    rng = np.random.default_rng(seed)
    t_fine = np.asarray(traj.t, float)
    phi_f = np.asarray(traj.phi, float)
    dphi_f = np.asarray(traj.dphi, float)
    idx = np.arange(0, len(t_fine), decimate)
    if len(idx) < 2:
        raise OptionError("decimate", decimate, f"leaves under 2 of the trajectory's {len(t_fine)} instants")
    t = t_fine[idx] - t_fine[0]
    dt = float(t[1] - t[0])
    if noise.jitter_std > 0:
        tq = np.clip(t_fine[idx] + rng.normal(0.0, noise.jitter_std, len(idx)), t_fine[0], t_fine[-1])
        phi = _interp_rows(t_fine, phi_f, tq)
        dphi = _interp_rows(t_fine, dphi_f, tq)
    else:
        phi, dphi = phi_f[idx].copy(), dphi_f[idx].copy()
    if noise.ticks_per_rev:
        q = 2.0 * math.pi / noise.ticks_per_rev
        phi = np.round(phi / q) * q
    if noise.rate_std > 0:
        dphi = dphi + rng.normal(0.0, noise.rate_std, dphi.shape)
    tau = np.asarray(traj.tau, float)[idx] if tau_samples is None else np.asarray(tau_samples, float)
    tau = tau[: len(idx)].copy()
    if noise.effort_rel_std > 0:
        rms = float(np.sqrt(np.mean(tau**2)))
        tau = tau + rng.normal(0.0, noise.effort_rel_std * rms, tau.shape)
    geometry = {k: float(getattr(p, k)) for k in ("R", "r", "sx", "sy")}
    truth = {k: float(np.mean(np.asarray(getattr(p, k)))) for k in PHYSICAL}
    truth.update(model=model, smoothing=smoothing if isinstance(smoothing, str) else float(smoothing))
    truth.update({t.key: t.torque(truth[t.field], float(mj.normal_force(p))) for t in FRICTION})
    return Log(
        t=t, phi=phi, dphi=dphi, tau=tau, dt=dt, hold=hold, geometry=geometry,
        mass=float(mj.platform_mass(p)), truth=truth, joint_names=(), effort_kind="torque",
        source=source, warnings=[], metadata={"truth": {k: str(v) for k, v in truth.items()}},
    )


# Modal torque directions (the eigenvectors of M, (3.27)): e1 forward, e2 sideways, e3 rotation, e4 null mode.
_E = np.array(E)


def synthetic_log(
    p: mj.ModelParams | None = None,
    *,
    duration: float = 10.0,
    rate: float = 200.0,
    model: str = "paper",
    modes: tuple[int, ...] = (1, 2, 3, 4),
    amplitude: float = 0.05,
    offset: Any = 0.0,
    f_min: float = 0.1,
    f_max: float = 2.0,
    seed: int = 0,
    noise: SensorNoise | None = None,
    sim_steps_per_sample: int = 5,
    smoothing: Any = "paper",
    effort_scale: float = 1.0,
    effort_delay: float = 0.0,
) -> Log:
    """Simulate a multisine experiment and return its log.

    The effort is a random-phase multisine per wheel (:func:`mecanum_jax.multisine`), sampled at
    the log rate and held between samples (a motor controller's zero-order hold), projected on
    the wheel modes listed in ``modes`` (1 forward, 2 sideways, 3 rotation, 4 the null mode).
    E.g. ``modes=(1, 2)`` gives a log without rotation.

    Args:
        p: true parameters (default: the paper's robot).
        duration: length [s].
        rate: log rate [Hz].
        model: 'paper' or 'rolling'.
        modes: wheel modes the effort excites.
        amplitude: multisine amplitude per wheel [N m].
        offset: constant torque per wheel [N m] (scalar or (4,)).
        f_min: lowest multisine frequency [Hz].
        f_max: highest multisine frequency [Hz].
        seed: seeds the excitation (``jax.random.key(seed)``) and the noise.
        noise: sensor noise (default none).
        sim_steps_per_sample: RK4 steps per log sample (5 at 200 Hz: dt = 1 ms).
        smoothing: friction sgn approximation of the simulation.
        effort_scale: the log's effort is the torque divided by this (e.g. a torque constant
            [N m/A], giving a current log with ``effort_kind='current'``).
        effort_delay: the motion is driven by the logged effort this much later [s] (rounded
            to the simulation step), as a motor controller's latency would.

    Returns:
        The :class:`Log` (with ``truth``; ``truth['kt'] = effort_scale`` when not 1).
    """
    p = mj.ModelParams.paper() if p is None else p
    n = int(round(duration * rate))
    sample_dt = 1.0 / rate
    sig = mj.multisine(jax.random.key(seed), amplitude=amplitude, f_min=f_min, f_max=f_max,
                       offset=offset, dtype=jnp.float64)
    t = np.arange(n) * sample_dt
    tau = np.asarray(jax.vmap(sig)(jnp.asarray(t)))  # (n, 4)
    proj = sum(np.outer(_E[m - 1], _E[m - 1]) / 4.0 for m in modes)
    tau = tau @ proj.T
    dt = sample_dt / sim_steps_per_sample
    drive, drive_dt = tau, sample_dt
    if effort_delay:
        m = int(round(effort_delay / dt))
        fine = np.repeat(tau, sim_steps_per_sample, axis=0)
        drive = np.concatenate([np.repeat(fine[:1], m, axis=0), fine])[: len(fine)]
        drive_dt = dt
    traj = mj.simulate(p, mj.State.zeros(jnp.float64), jnp.asarray(drive), dt,
                       n_steps=(n - 1) * sim_steps_per_sample, model=model, smoothing=smoothing,
                       hold="zoh", sample_dt=drive_dt)
    log = log_from_trajectory(traj, p, decimate=sim_steps_per_sample, tau_samples=tau,
                              noise=noise, seed=seed + 1_000_003, model=model,
                              smoothing=smoothing, source=f"synthetic:{model}:seed{seed}")
    if effort_delay:
        log.truth["delay"] = float(int(round(effort_delay / dt)) * dt)
    if effort_scale != 1.0:
        log.tau = log.tau / effort_scale
        log.effort_kind = "current"
        log.truth["kt"] = float(effort_scale)
    return log
