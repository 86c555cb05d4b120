"""``simulate_log``: excite the simulated robot, integrate it, and write the run as a log.

Excitations (torques sampled at the log rate and held as ``hold`` says, so the logged effort
is exactly what drove the motion):

* ``multisine``: independent random-phase multi-sines per wheel (``mecanum_jax.multisine``);
  they excite all four wheel modes, the fourth ``[1, 1, -1, -1]`` included (paper model).
* ``chirp``: a chirp per wheel with random phases (``mecanum_jax.chirp``).
* ``paper``: the Section 5 path of [HR2017] (straight line at alpha = pi/6, beta = -pi/4, speed
  profile (4.1) with braking 2 s before the end); torques by inverse dynamics (3.28).
* ``turn``: translate and turn at once: slow sines in the forward and rotation modes plus a
  small multi-sine, the motion where the printed and the corrected (rolling) model differ.
"""

from __future__ import annotations

import dataclasses
import math
import os

from mecanum_jax import OptionError

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from mecanum_jax import ModelParams

    from ._sensor import Sensor

# (NumPy, JAX, the checks and the writer are imported where used: `mecanum-jax simulate
# --help` reads EXCITATIONS without them)
EXCITATIONS = ("multisine", "chirp", "paper", "turn")
"""The excitations [`simulate_log`][mecanum_jax.logs.simulate_log] and ``mecanum-jax simulate --excitation`` know."""
MAX_STEPS = 1e9  # integrator steps of one simulated log (memory: a few GB of float64 state)
CHUNK = 1024  # samples per compiled integration call: a log of any duration runs the same program


def excitation_torque(name: str, p, t, *, seed: int = 0, amplitude: float | None = None,
                      model: str = "paper", duration: float | None = None):
    """Torque samples (len(t), 4) [N m] and the initial state (at ``t[0]``) of one excitation
    lasting ``duration`` [s] (default ``t[-1]``: the chirp's sweep and the Section 5 path's
    braking depend on it; ``t`` may cover only part of it)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from mecanum_jax import State, chirp, inverse_dynamics, multisine, path_wheel_kinematics, section5_path

    key = jax.random.key(seed)
    t = jnp.asarray(t)
    dtype = t.dtype
    duration = float(t[-1]) if duration is None else float(duration)
    state0 = State.zeros(dtype)
    if name == "multisine":
        sig = multisine(key, amplitude=0.05 if amplitude is None else amplitude, dtype=dtype)
        return np.asarray(jax.vmap(sig)(t)), state0
    if name == "chirp":
        sig = chirp(key, amplitude=0.05 if amplitude is None else amplitude,
                    duration=duration, dtype=dtype)
        return np.asarray(jax.vmap(sig)(t)), state0
    if name == "paper":
        t_h = max(duration - 2.0, 2.5)

        def tau_at(ti):
            pt = section5_path(ti, t_r=2.0, t_h=t_h)
            dphi, ddphi = path_wheel_kinematics(p, pt)
            return inverse_dynamics(p, dphi, ddphi, model)

        pt0 = section5_path(t[0], t_r=2.0, t_h=t_h)
        dphi0, _ = path_wheel_kinematics(p, pt0)
        state0 = State(jnp.zeros(4, dtype), dphi0, pt0.pose[0], pt0.pose[1], pt0.pose[2])
        return np.asarray(jax.vmap(tau_at)(t)), state0
    if name == "turn":
        a = 0.04 if amplitude is None else amplitude
        sig = multisine(key, amplitude=0.25 * a, dtype=dtype)
        fwd = np.array([1.0, 1.0, 1.0, 1.0])
        rot = np.array([-1.0, 1.0, -1.0, 1.0])
        tn = np.asarray(t)
        base = (a * np.sin(2 * math.pi * tn / 8.0)[:, None] * fwd
                + 0.75 * a * np.sin(2 * math.pi * tn / 5.0 + 1.0)[:, None] * rot)
        return base + np.asarray(jax.vmap(sig)(t)), state0
    raise OptionError("excitation", name, "must be one of " + ", ".join(EXCITATIONS))


def simulate_log(
    path: str | os.PathLike,
    *,
    excitation: str = "multisine",
    duration: float = 20.0,
    rate: float = 200.0,
    substeps: int = 5,
    model: str = "paper",
    params: ModelParams | None = None,
    seed: int = 0,
    amplitude: float | None = None,
    hold: str = "zoh",
    smoothing: str | float = "paper",
    sensor: Sensor | None = None,
    **write_options,
):
    """Simulate one excitation and write it as an MCAP log (see [`write_log`][mecanum_jax.logs.write_log]).

    Args:
        path: output ``.mcap``.
        excitation: one of ``EXCITATIONS``.
        duration: length [s].
        rate: log (and torque sample) rate [Hz].
        substeps: integrator steps per log sample (RK4 at ``1 / (rate * substeps)``).
        model: 'paper' or 'rolling'.
        params: [`ModelParams`][mecanum_jax.ModelParams] (default: the paper's, Section 4).
        seed: seeds the excitation and the sensor effects.
        amplitude: excitation amplitude [N m] (default per excitation).
        hold: 'zoh' or 'linear': how the torque samples act between samples.
        smoothing: the friction sgn approximation ('paper': sigmoid of sharpness 10, 'sign',
            or a sharpness), recorded as ``simulation.smoothing``.
        sensor: [`Sensor`][mecanum_jax.logs.Sensor] realism, or None.
        **write_options: passed to [`write_log`][mecanum_jax.logs.write_log] (encoding, joint_names, kt, ...).

    Returns:
        ``(path, trajectory)``: the file written and the simulated
        [`Trajectory`][mecanum_jax.Trajectory] (at the log rate).

    Raises:
        OptionError: an argument outside its range (one line naming it).
        OutputError: the output cannot be written (checked before simulating).

    Note:
        Simulates in the default JAX float type: enable ``jax_enable_x64`` for float64 logs
        (the ``mecanum-jax simulate`` command does).

    Examples:
        >>> from mecanum_jax.logs import Sensor, read_log, simulate_log
        >>> path, traj = simulate_log("run.mcap", excitation="multisine", duration=2.0, rate=200.0,
        ...                           sensor=Sensor.realistic(), seed=0)
        >>> read_log(path).phi.shape
        (401, 4)
    """
    from mecanum_jax import ModelParams
    from mecanum_jax.internal import check_choice, check_int, check_output, check_positive, check_range

    from ._writer import write_log

    check_choice("excitation", excitation, EXCITATIONS)
    check_positive("duration", duration)
    check_positive("rate", rate)
    substeps = check_int("substeps", substeps, minimum=1)
    check_int("seed", seed, minimum=0)
    if amplitude is not None:
        check_positive("amplitude", amplitude)
    check_range("duration * rate * substeps", duration * rate * substeps, 2, MAX_STEPS)
    n = int(round(duration * rate))
    if n < 2:
        raise OptionError("duration * rate", duration * rate, "must give at least 2 samples")
    check_output(path)
    p = ModelParams.paper() if params is None else params
    traj = _simulate_chunked(p, excitation, duration, rate, substeps, n, seed=seed, amplitude=amplitude,
                             model=model, hold=hold, smoothing=smoothing)
    sm = smoothing if isinstance(smoothing, str) else repr(float(smoothing))
    info = {"excitation": excitation, "smoothing": sm, "duration": repr(float(duration)),
            "rate": repr(float(rate)), "dt": repr(1.0 / (rate * substeps)),
            "integrator": "rk4", "seed": str(seed), "dtype": str(traj.t.dtype)}
    info.update(write_options.pop("simulation_info", None) or {})
    out = write_log(path, traj, p, model=model, hold=hold, sensor=sensor, seed=seed,
                    simulation_info=info, **write_options)
    return out, traj


def _simulate_chunked(p, excitation, duration, rate, substeps, n, *, seed, amplitude, model, hold,
                      smoothing):
    """The excitation's ``n + 1`` samples integrated in calls of `CHUNK` samples each.

    Shape buckets: every call has the same shapes (``CHUNK + 1`` torque samples,
    ``CHUNK * substeps`` steps), so a log of another duration runs the programs an earlier one
    compiled. Each call starts from the previous one's last state, at a sample instant, and sees
    the same torque samples as one call over the whole log would, so the states are that call's
    up to rounding; the last call's samples past ``n`` are dropped (they change no saved sample).
    The torques are computed chunk by chunk too (their eager programs then have fixed shapes).
    """
    import jax
    import jax.numpy as jnp
    import numpy as np

    from mecanum_jax import State, simulate

    dtype = np.dtype(jnp.result_type(float))  # the default float type (float64 with x64)
    steps = np.arange(CHUNK + 1)
    pieces, state = [], None
    for k in range(-(-n // CHUNK)):
        t = ((k * CHUNK + steps).astype(dtype) / dtype.type(rate)).astype(dtype)
        tau, state0 = excitation_torque(excitation, p, jax.device_put(t), seed=seed,
                                        amplitude=amplitude, model=model, duration=duration)
        tau = np.asarray(tau, dtype)
        traj = simulate(p, state0 if state is None else state, tau, 1.0 / (rate * substeps),
                        CHUNK * substeps, model=model, hold=hold, sample_dt=1.0 / rate,
                        save_every=substeps, smoothing=smoothing)
        traj = jax.tree.map(np.asarray, traj)
        state = State(*(getattr(traj, f)[-1] for f in ("phi", "dphi", "x_S", "y_S", "beta")))
        keep = min(CHUNK, n - k * CHUNK) + (k == -(-n // CHUNK) - 1)  # the last instant once
        pieces.append(jax.tree.map(lambda a, keep=keep: a[:keep], traj))
    out = jax.tree.map(lambda *a: np.concatenate(a), *pieces)
    dt = 1.0 / (rate * substeps)  # the times as one call computes them: dt * (substeps * j)
    t = (dtype.type(dt) * (substeps * np.arange(n + 1)).astype(dtype)).astype(dtype)
    return jax.device_put(dataclasses.replace(out, t=t))
