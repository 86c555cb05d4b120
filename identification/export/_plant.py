"""The MuJoCo test plant: a robot's MJCF simulated in MuJoCo, written as an MCAP log.

An engine independent of this project's models: the rollers of
[`mjcf_text`][identification.export.mjcf_text] roll on a floor plane under MuJoCo's soft
contacts, the wheels carry their friction torque as ``frictionloss``, and the motors take a
torque input. What it records is what a robot's driver publishes: the wheel angles and rates
and the applied efforts, sampled at the log rate (the torque is held between samples, as a
controller running at that rate holds it), and the platform's pose as ground truth. The log is
written by [`mecanum_jax.logs.write_log`][mecanum_jax.logs.write_log], with a
[`Sensor`][mecanum_jax.logs.Sensor]'s noise where given, so ``mecanum-jax identify`` reads it
like any other; its ``simulation`` record says ``engine: mujoco``.

Given an experiment-design plan instead of a torque, the robot tracks it in closed loop, as an
owner's robot would: a wheel PD on the planned wheel motion plus the plan's feed-forward torque
(computed from the nominal robot), saturated at the torque limit
([`WheelPD`][identification.export.WheelPD], ``_tracking``); the efforts logged are the
applied torques.

``mujoco`` is an optional dependency (``pip install 'mecanum-jax[sim]'``), imported when a
function here runs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from mecanum_jax import ModelParams, OptionError, Trajectory

from ._mjcf import DEFAULT_TIMESTEP, WHEELS, import_mujoco, mjcf_text, settle_sink
from ._robot import RobotDescription, robot_from
from ._tracking import WheelPD, plan_reference

SETTLE = 0.5  # [s] the robot settles on its rollers, torque-free, before the log starts


def _robot(robot: RobotDescription | ModelParams) -> RobotDescription:
    if isinstance(robot, ModelParams):
        return robot_from(nominal=robot)
    if isinstance(robot, RobotDescription):
        return robot
    raise OptionError("robot", type(robot).__name__, "must be a RobotDescription or a ModelParams")


def simulate_mujoco(
    robot: RobotDescription | ModelParams,
    torque: Callable[[float], Any] | np.ndarray | None = None,
    *,
    duration: float | None = None,
    rate: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    settle: float = SETTLE,
    plan: Any = None,
    controller: WheelPD | None = None,
) -> Trajectory:
    """Simulate a robot in MuJoCo under a wheel-torque input, or tracking a plan in closed loop.

    Args:
        robot: a [`RobotDescription`][identification.export.RobotDescription], or a
            ``ModelParams`` (made one with ``robot_from(nominal=...)``: its A, B, C, f exactly).
        torque: the wheel torques [N m], wheel order 1 FL, 2 FR, 3 RL, 4 RR: a callable of the
            time [s] returning four values (e.g. a ``mecanum_jax.multisine``), evaluated at each
            log instant, or an array of shape ``(n + 1, 4)`` of samples at the log instants;
            held between them (zero-order hold). None with ``plan``.
        duration: length of the log [s] (default: the plan's, else 20).
        rate: the log rate [Hz]; a whole number of MuJoCo steps per sample (default: the
            plan's ``log_rate``, else 200).
        timestep: MuJoCo's step [s].
        settle: time [s] the robot rests, torque-free, on its rollers before ``t = 0`` (the
            contacts settle); the log's time and pose start after it.
        plan: instead of ``torque``: an [`ExcitationPlan`][identification.ExcitationPlan]
            that the robot's wheel controller tracks (closed loop,
            ``identification.export._tracking``): its wheel motion, with its torques (the
            nominal's) as feed-forward.
        controller: the [`WheelPD`][identification.export.WheelPD] that tracks ``plan``
            (default ``WheelPD()``), saturated at the plan's torque limit.

    Returns:
        A [`mecanum_jax.Trajectory`][mecanum_jax.Trajectory] at the log rate: wheel angles
        and rates from the hinge joints, ``ddphi`` by finite differences, the applied ``tau``
        (the controller's, clipped, with ``plan``), the pose of S (``x_S``, ``y_S`` from the
        start, ``beta``, in the robot's start frame) and ``v_body``, ``v_world``.

    Raises:
        OptionError: bad options, a torque of the wrong shape, both or neither of ``torque``
            and ``plan``, a bad controller, no ``mujoco``.

    Examples:
        The paper's robot as MuJoCo bodies (rollers and all), driven forward for 1 s:

        >>> import numpy as np
        >>> import mecanum_jax as mj
        >>> from identification.export import simulate_mujoco
        >>> traj = simulate_mujoco(mj.ModelParams.paper(), lambda t: np.full(4, 0.05), duration=1.0, rate=100.0)
        >>> traj.t.shape
        (101,)
    """
    from mecanum_jax.internal import check_positive

    if (torque is None) == (plan is None):
        raise OptionError("torque", type(torque).__name__, "give the torque or a plan to track, not both or neither")
    if controller is not None and plan is None:
        raise OptionError("controller", type(controller).__name__, "tracks a plan: give plan=")
    if duration is None:
        duration = float(plan.duration) if plan is not None else 20.0
    if rate is None:
        rate = float(plan.log_rate) if plan is not None else 200.0
    mujoco = import_mujoco()
    rb = _robot(robot)
    check_positive("duration", duration)
    check_positive("rate", rate)
    check_positive("timestep", timestep)
    if settle < 0:
        raise OptionError("settle", settle, "must be >= 0")
    sub = int(round(1.0 / (rate * timestep)))
    if sub < 1 or abs(sub * timestep * rate - 1.0) > 1e-9:
        raise OptionError("rate", rate, f"must be 1 / (a whole number of timesteps of {timestep} s)")
    n = int(round(duration * rate))
    if n < 2:
        raise OptionError("duration * rate", duration * rate, "must give at least 2 samples")
    t = np.arange(n + 1) / rate
    ref = plan_reference(plan, controller, t) if plan is not None else None
    if ref is not None:
        tau = np.zeros((n + 1, 4))
    elif callable(torque):
        tau = np.stack([np.asarray(torque(float(ti)), dtype=float).reshape(4) for ti in t])
    else:
        tau = np.asarray(torque, dtype=float)
        if tau.shape != (n + 1, 4):
            raise OptionError("torque", tau.shape, f"must be of shape ({n + 1}, 4): one sample per log instant")
    m = mujoco.MjModel.from_xml_string(mjcf_text(rb, timestep=timestep, sink=settle_sink(rb, timestep=timestep)))
    d = mujoco.MjData(m)
    qa = [m.joint(f"wheel_{w}_joint").qposadr[0] for w in WHEELS]
    va = [m.joint(f"wheel_{w}_joint").dofadr[0] for w in WHEELS]
    for _ in range(int(round(settle / timestep))):
        mujoco.mj_step(m, d)
    phi0 = d.qpos[qa].copy()
    x0, y0 = d.qpos[0], d.qpos[1]
    out = {key: np.zeros((n + 1,) + shape) for key, shape in
           (("phi", (4,)), ("dphi", (4,)), ("pose", (3,)), ("vw", (3,)))}

    def record(i):
        q = d.qpos[3:7]
        beta = 2.0 * math.atan2(q[3], q[0])  # yaw of a level body's quaternion (w, 0, 0, z)
        out["phi"][i] = d.qpos[qa] - phi0
        out["dphi"][i] = d.qvel[va]
        out["pose"][i] = (d.qpos[0] - x0, d.qpos[1] - y0, beta)
        out["vw"][i] = (d.qvel[0], d.qvel[1], d.qvel[5])  # world linear, body angular (level: z alike)

    record(0)
    for i in range(n):
        if ref is not None:
            tau[i] = ref.torque(i, out["phi"][i], out["dphi"][i])
        d.ctrl[:] = tau[i]
        for _ in range(sub):
            mujoco.mj_step(m, d)
        record(i + 1)
    if ref is not None:
        tau[n] = ref.torque(n, out["phi"][n], out["dphi"][n])
    beta = np.unwrap(out["pose"][:, 2])
    c, s = np.cos(beta), np.sin(beta)
    vw = out["vw"]
    v_body = np.stack([c * vw[:, 0] + s * vw[:, 1], -s * vw[:, 0] + c * vw[:, 1], vw[:, 2]], axis=1)
    ddphi = np.gradient(out["dphi"], 1.0 / rate, axis=0)
    return Trajectory(t=t, phi=out["phi"], dphi=out["dphi"], ddphi=ddphi, tau=tau, x_S=out["pose"][:, 0],
                      y_S=out["pose"][:, 1], beta=beta, v_body=v_body, v_world=vw.copy())


def mujoco_log(
    path: str | os.PathLike,
    robot: RobotDescription | ModelParams,
    *,
    duration: float | None = None,
    rate: float | None = None,
    seed: int = 0,
    amplitude: float = 0.05,
    torque: Callable[[float], Any] | np.ndarray | None = None,
    sensor: Any = None,
    timestep: float = DEFAULT_TIMESTEP,
    plan: Any = None,
    controller: WheelPD | None = None,
    **write_options: Any,
) -> tuple[Any, Trajectory]:
    """Simulate a robot in MuJoCo and write the run as an MCAP log.

    Args:
        path: the ``.mcap`` to write (replaced atomically).
        robot: a [`RobotDescription`][identification.export.RobotDescription] or ``ModelParams``.
        duration: length [s] (default: the plan's, else 20).
        rate: log rate [Hz] (default: the plan's ``log_rate``, else 200).
        seed: seeds the multisine and the sensor effects.
        amplitude: the multisine's amplitude per wheel [N m] (``mecanum_jax.multisine``'s).
        torque: instead of the multisine: a callable of t [s] or ``(n + 1, 4)`` samples [N m].
        sensor: a [`mecanum_jax.logs.Sensor`][mecanum_jax.logs.Sensor] (noise, quantisation, ...)
            or None for the exact samples.
        timestep: MuJoCo's step [s].
        plan: instead of a torque: an [`ExcitationPlan`][identification.ExcitationPlan] the
            robot tracks in closed loop ([`simulate_mujoco`][identification.export.simulate_mujoco]);
            the log's efforts are the applied torques.
        controller: the [`WheelPD`][identification.export.WheelPD] tracking ``plan``.
        **write_options: [`write_log`][mecanum_jax.logs.write_log]'s options (``joint_names``,
            ``encoding``, ...).

    Returns:
        ``(path, trajectory)``: the file written and the [`Trajectory`][mecanum_jax.Trajectory].

    Raises:
        OptionError: bad options, no ``mujoco``.
        OutputError: the log cannot be written (checked before simulating).

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import mujoco_log
        >>> from mecanum_jax.logs import Sensor, read_log
        >>> path, traj = mujoco_log("mujoco.mcap", mj.ModelParams.paper(), duration=2.0, sensor=Sensor.realistic())
        >>> read_log(path).phi.shape  # 2 s at 200 Hz, the four wheels
        (401, 4)
    """
    import jax
    import jax.numpy as jnp

    import mecanum_jax as mj
    from mecanum_jax.internal import check_output
    from mecanum_jax.logs import write_log

    check_output(path)
    rb = _robot(robot)
    if duration is None:
        duration = float(plan.duration) if plan is not None else 20.0
    if rate is None:
        rate = float(plan.log_rate) if plan is not None else 200.0
    if torque is None and plan is None:
        with jax.enable_x64(True):
            sig = mj.multisine(jax.random.key(seed), amplitude=amplitude, dtype=jnp.float64)
            n = int(round(duration * rate))
            torque = np.asarray(jax.vmap(sig)(jnp.arange(n + 1, dtype=jnp.float64) / rate))
    traj = simulate_mujoco(rb, torque, duration=duration, rate=rate, timestep=timestep, plan=plan,
                           controller=controller)
    excitation = "multisine" if plan is None else "plan, closed loop (wheel PD + feed-forward)"
    info = {"engine": f"mujoco {import_mujoco().__version__}", "excitation": excitation,
            "duration": repr(float(duration)), "rate": repr(float(rate)), "dt": repr(float(timestep)),
            "integrator": "implicitfast", "seed": str(seed), "smoothing": "sign"}
    info.update(write_options.pop("simulation_info", None) or {})
    out = write_log(path, traj, rb.params(), model="mujoco", hold="zoh", sensor=sensor, seed=seed,
                    simulation_info=info, **write_options)
    return out, traj
