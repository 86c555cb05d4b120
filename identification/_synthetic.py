"""Synthetic logs from the simulator, with realistic sensor noise (tests, benchmarks, demos).

A [`Log`][mecanum_jax.logs.Log] built here looks like what ``read_log`` returns for a
simulated MCAP file: uniform time, wheel angles and rates sampled at the log rate, the effort
samples that drove the motion held between samples (``hold="zoh"``), the geometry, and the
true parameters in ``truth``. The sensor is [`mecanum_jax.logs.Sensor`][mecanum_jax.logs.Sensor], the one the
written logs use ([`measure`][mecanum_jax.logs.Sensor.measure]):

* encoder quantisation: ``phi`` rounded to ``2 pi / ticks_per_rev``;
* white noise on the wheel rates (``velocity_std`` [rad/s]);
* effort noise: white, ``effort_std`` plus ``effort_rel`` times each wheel's RMS effort (the
  motion is driven by the clean effort; the log records the noisy one, as a current sensor
  would);
* timestamp jitter: each sample is taken at ``t_j + e_j`` with ``e_j ~ N(0, stamp_jitter)``
  but stamped ``t_j`` (values interpolated linearly from the fine simulation grid).

``SensorNoise`` is the deprecated earlier model (``rate_std``, ``effort_rel_std``,
``jitter_std``, ``log_rate``), now a [`Sensor`][mecanum_jax.logs.Sensor] under its old names.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax import OptionError
from mecanum_jax.internal import E, check_int
from mecanum_jax.logs import Log, Sensor

from ._params import FRICTION, PHYSICAL

_DEPRECATED = ("identification.SensorNoise is deprecated; use mecanum_jax.logs.Sensor (rate_std -> "
               "velocity_std, effort_rel_std -> effort_rel, jitter_std -> stamp_jitter; the log rate: "
               "design_excitation(log_rate=))")
_OLD_NAMES = {"rate_std": "velocity_std", "effort_rel_std": "effort_rel", "jitter_std": "stamp_jitter"}


@dataclasses.dataclass(frozen=True, init=False)
class SensorNoise(Sensor):
    """Deprecated: use [`mecanum_jax.logs.Sensor`][mecanum_jax.logs.Sensor] (and ``design_excitation(log_rate=)``).

    A [`Sensor`][mecanum_jax.logs.Sensor] built from the old names, which stay readable:

    * ``rate_std`` is ``velocity_std``;
    * ``effort_rel_std`` is ``effort_rel``;
    * ``jitter_std`` is ``stamp_jitter``;
    * ``log_rate`` [Hz] is what ``design_excitation`` counts samples at when it is given no
      ``log_rate``.

    ``SensorNoise.realistic()`` is ``Sensor.realistic()`` under these names.

    Args:
        ticks_per_rev: encoder counts per wheel revolution, or None for exact angles.
        rate_std: ``velocity_std``, white wheel-rate noise [rad/s].
        effort_rel_std: ``effort_rel``, effort noise as a fraction of the RMS effort.
        jitter_std: ``stamp_jitter``, timestamp jitter [s].
        log_rate: the rate the log is sampled at [Hz].
        sensor: other [`Sensor`][mecanum_jax.logs.Sensor] fields, under their own names.
    """

    log_rate: float = 200.0

    def __init__(self, ticks_per_rev: int | None = None, rate_std: float | None = None,
                 effort_rel_std: float | None = None, jitter_std: float | None = None,
                 log_rate: float = 200.0, **sensor):
        warnings.warn(_DEPRECATED, DeprecationWarning, stacklevel=2)
        for old, value in (("rate_std", rate_std), ("effort_rel_std", effort_rel_std),
                           ("jitter_std", jitter_std)):
            if value is not None:
                sensor[_OLD_NAMES[old]] = value
        Sensor.__init__(self, ticks_per_rev=ticks_per_rev, **sensor)
        object.__setattr__(self, "log_rate", log_rate)

    @property
    def rate_std(self) -> float:
        return self.velocity_std

    @property
    def effort_rel_std(self) -> float:
        return self.effort_rel

    @property
    def jitter_std(self) -> float:
        return self.stamp_jitter

    @classmethod
    def realistic(cls) -> SensorNoise:
        """``Sensor.realistic()``, the one preset (4096-count encoders, 0.01 rad/s rate noise,
        2% effort noise, 0.1 ms stamp jitter, the recorder's latency and drops), logged at 200 Hz.

        Returns:
            The preset as a (deprecated) ``SensorNoise``.
        """
        warnings.warn(_DEPRECATED, DeprecationWarning, stacklevel=2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return cls(**dataclasses.asdict(Sensor.realistic()), log_rate=200.0)

    def checked(self) -> SensorNoise:
        """This noise model, its values checked (``OptionError`` naming the first bad one)."""
        from mecanum_jax.internal import check_positive

        for old, new in _OLD_NAMES.items():
            check_positive(old, getattr(self, new), allow_zero=True)
        check_positive("log_rate", self.log_rate)
        Sensor.checked(self)
        return self


def _renamed(fn: str, old: str, value, new: str, current, default):
    """``current``, or the deprecated keyword's ``value`` (with a DeprecationWarning) when given."""
    if value is None:
        return current
    warnings.warn(f"{fn}({old}=...) is deprecated; use {new}=...", DeprecationWarning, stacklevel=3)
    if current is not default and current != default:
        raise OptionError(old, value, f"and {new} are the same setting: give one of them")
    return value


def _interp_rows(t_fine: np.ndarray, y: np.ndarray, t_query: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t_query, t_fine, y[:, i]) for i in range(y.shape[1])], axis=1)


def log_from_trajectory(
    traj: mj.Trajectory,
    p: mj.ModelParams,
    *,
    substeps: int = 1,
    tau_samples: Any = None,
    sensor: Sensor | None = None,
    seed: int = 0,
    model: str = "paper",
    smoothing: Any = "paper",
    hold: str = "zoh",
    source: str = "synthetic",
    decimate: int | None = None,
    noise: Sensor | None = None,
) -> Log:
    """Turn a simulated trajectory into a [`Log`][mecanum_jax.logs.Log], optionally with sensor effects.

    Args:
        traj: trajectory saved on a fine uniform grid (``simulate`` with ``save_every=1``).
        p: the true parameters (stored in ``truth``; geometry and mass from them).
        substeps: grid steps per log sample: every ``substeps``-th instant is kept (log period
            = ``substeps`` x grid step).
        tau_samples: the effort samples that drove the simulation, one per log sample (shape
            (T, 4)); default: the trajectory's torque at the kept instants.
        sensor: a [`mecanum_jax.logs.Sensor`][mecanum_jax.logs.Sensor] (quantisation, noise, jitter), default none.
        seed: seed of the sensor effects.
        model: the model that produced the trajectory, recorded in ``truth``.
        smoothing: the friction sgn approximation it used, recorded in ``truth``.
        hold: how the effort acted between samples ('zoh' or 'linear').
        source: text for ``Log.source``.
        decimate: deprecated name of ``substeps``.
        noise: deprecated name of ``sensor``.

    Returns:
        A Log with ``truth = {'A', 'B', 'C', 'f', 'model', 'smoothing'}``.

    Raises:
        OptionError: if ``substeps`` < 1 or leaves under two instants.

    Note:
        The recorder's effects of a [`Sensor`][mecanum_jax.logs.Sensor] (``latency``,
        ``latency_jitter``, ``drop``) concern log times and lost messages, which an in-memory
        log does not have: they are not applied here.
    """
    substeps = _renamed("log_from_trajectory", "decimate", decimate, "substeps", substeps, 1)
    sensor = _renamed("log_from_trajectory", "noise", noise, "sensor", sensor, None)
    substeps = check_int("substeps", substeps, minimum=1)
    sensor = sensor or Sensor()
    rng = np.random.default_rng(seed)
    t_fine = np.asarray(traj.t, float)
    phi_f = np.asarray(traj.phi, float)
    dphi_f = np.asarray(traj.dphi, float)
    idx = np.arange(0, len(t_fine), substeps)
    if len(idx) < 2:
        raise OptionError("substeps", substeps, f"leaves under 2 of the trajectory's {len(t_fine)} instants")
    t = t_fine[idx] - t_fine[0]
    dt = float(t[1] - t[0])
    if sensor.stamp_jitter > 0:
        tq = np.clip(t_fine[idx] + rng.normal(0.0, sensor.stamp_jitter, len(idx)), t_fine[0], t_fine[-1])
        phi = _interp_rows(t_fine, phi_f, tq)
        dphi = _interp_rows(t_fine, dphi_f, tq)
    else:
        phi, dphi = phi_f[idx], dphi_f[idx]
    tau = np.asarray(traj.tau, float)[idx] if tau_samples is None else np.asarray(tau_samples, float)
    phi, dphi, tau = sensor.measure(phi, dphi, tau[: len(idx)], rng)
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
    noise: Sensor | None = None,
    sim_steps_per_sample: int | None = None,
    smoothing: Any = "paper",
    effort_scale: float = 1.0,
    effort_delay: float = 0.0,
    substeps: int = 5,
    sensor: Sensor | None = None,
) -> Log:
    """Simulate a multisine experiment and return its log.

    The effort is a random-phase multisine per wheel ([`mecanum_jax.multisine`][mecanum_jax.multisine]), sampled at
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
        seed: seeds the excitation (``jax.random.key(seed)``) and the sensor effects.
        noise: deprecated name of ``sensor``.
        sim_steps_per_sample: deprecated name of ``substeps``.
        smoothing: friction sgn approximation of the simulation.
        effort_scale: the log's effort is the torque divided by this (e.g. a torque constant
            [N m/A], giving a current log with ``effort_kind='current'``).
        effort_delay: the motion is driven by the logged effort this much later [s] (rounded
            to the simulation step), as a motor controller's latency would.
        substeps: RK4 steps per log sample (5 at 200 Hz: dt = 1 ms), as ``simulate_log``'s.
        sensor: a [`mecanum_jax.logs.Sensor`][mecanum_jax.logs.Sensor] (default none), applied as
            [`log_from_trajectory`][identification.log_from_trajectory] does.

    Returns:
        The [`Log`][mecanum_jax.logs.Log] (with ``truth``; ``truth['kt'] = effort_scale`` when not 1).
    """
    substeps = _renamed("synthetic_log", "sim_steps_per_sample", sim_steps_per_sample, "substeps",
                        substeps, 5)
    sensor = _renamed("synthetic_log", "noise", noise, "sensor", sensor, None)
    p = mj.ModelParams.paper() if p is None else p
    n = int(round(duration * rate))
    sample_dt = 1.0 / rate
    sig = mj.multisine(jax.random.key(seed), amplitude=amplitude, f_min=f_min, f_max=f_max,
                       offset=offset, dtype=jnp.float64)
    t = np.arange(n) * sample_dt
    tau = np.asarray(jax.vmap(sig)(jnp.asarray(t)))  # (n, 4)
    proj = sum(np.outer(_E[m - 1], _E[m - 1]) / 4.0 for m in modes)
    tau = tau @ proj.T
    dt = sample_dt / substeps
    drive, drive_dt = tau, sample_dt
    if effort_delay:
        m = int(round(effort_delay / dt))
        fine = np.repeat(tau, substeps, axis=0)
        drive = np.concatenate([np.repeat(fine[:1], m, axis=0), fine])[: len(fine)]
        drive_dt = dt
    traj = mj.simulate(p, mj.State.zeros(jnp.float64), jnp.asarray(drive), dt,
                       n_steps=(n - 1) * substeps, model=model, smoothing=smoothing,
                       hold="zoh", sample_dt=drive_dt)
    log = log_from_trajectory(traj, p, substeps=substeps, tau_samples=tau,
                              sensor=sensor, seed=seed + 1_000_003, model=model,
                              smoothing=smoothing, source=f"synthetic:{model}:seed{seed}")
    if effort_delay:
        log.truth["delay"] = float(int(round(effort_delay / dt)) * dt)
    if effort_scale != 1.0:
        log.tau = log.tau / effort_scale
        log.effort_kind = "current"
        log.truth["kt"] = float(effort_scale)
    return log
