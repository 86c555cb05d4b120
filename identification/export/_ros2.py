"""ros2_controllers ``mecanum_drive_controller`` parameters of a robot description.

The controller's odometry (its ``odometry.cpp``) is J_od (2.13) with the wheel order and signs of
[HR2017]: ``vx = k/4 (w1 + w2 + w3 + w4)``, ``vy = k/4 (-w1 + w2 + w3 - w4)``,
``wz = k / (4 (sx + sy)) (-w1 + w2 - w3 + w4)``. So ``kinematics.wheels_radius`` is the rolling
radius ``k = R + r`` (hub plus roller, not the hub), and
``kinematics.sum_of_robot_center_projection_on_X_Y_axis`` is ``sx + sy``: the half wheelbase plus
the half track (each wheel's distance from the centre along x plus along y), not the full
wheelbase plus track, nor the distance to a wheel.

Limits, where a torque limit is given (``motion_limits``): all four wheels at the limit against
their friction, ``a = k (tau_max - N f) / (2A + C)`` forward and sideways (the eigenvalue
``2A + C`` of M (3.27) on those modes), ``k (tau_max - N f) / (s (4B + C))`` turning; braking adds
the friction (``tau_max + N f``); the top speeds ``k (tau_max - N f) / b`` (and ``/ s``) where
``b`` was fitted.

Covariances, where a calibration gives its noise: the pose's from its residual noise over a window
(``sigma_position_m^2`` for x and y, ``sigma_heading_rad^2`` for yaw), the twist's from the same
over the window's length plus the calibrated radius's relative uncertainty at the log's rms
speeds; z, roll and pitch, which a planar odometry does not estimate, get ``UNOBSERVED``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

from ._files import write_export
from ._mjcf import joint_names
from ._robot import RobotDescription
from ._urdf import wheel_speed_limit

UNOBSERVED = 1e6  # variance of what a planar odometry does not estimate (z, roll, pitch)
DEFAULT_CONTROLLER = "mecanum_drive_controller"
# the controller's joint-name parameters in the wheel order 1 FL, 2 FR, 3 RL, 4 RR
JOINT_PARAMETERS = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")


def motion_limits(robot: RobotDescription) -> dict[str, float]:
    """The body's velocity and acceleration limits the torque limit implies (module docstring).

    Args:
        robot: the description.

    Returns:
        ``{"linear_acceleration" [m/s^2], "linear_deceleration" [m/s^2, positive],
        "angular_acceleration" [rad/s^2], "angular_deceleration" [rad/s^2]}`` where a torque
        limit above the wheels' friction is given, and ``"linear_velocity"`` [m/s] and
        ``"angular_velocity"`` [rad/s] where ``b`` was fitted too; ``{}`` where no torque limit is given.
    """
    if robot.torque_limit is None:
        return {}
    p = robot.params()
    k, s = robot.k, robot.s
    tau, nf = robot.torque_limit.value, max(robot.wheel_friction())
    if tau <= nf:
        return {}
    lin = float(2 * p.A + p.C)  # M (3.27) on the forward and the sideways mode
    rot = float(4 * p.B + p.C)  # ... on the turning mode
    out = {"linear_acceleration": k * (tau - nf) / lin, "linear_deceleration": k * (tau + nf) / lin,
           "angular_acceleration": k * (tau - nf) / (s * rot), "angular_deceleration": k * (tau + nf) / (s * rot)}
    top = wheel_speed_limit(robot)
    if top is not None:
        out |= {"linear_velocity": k * top, "angular_velocity": k * top / s}
    return out


def covariance_diagonals(robot: RobotDescription) -> dict[str, list[float]] | None:
    """The odometry's pose and twist covariance diagonals from the calibration's noise.

    Args:
        robot: the description (its ``provenance["calibration"]["noise"]``).

    Returns:
        ``{"pose": [x, y, z, roll, pitch, yaw], "twist": [vx, vy, vz, wx, wy, wz]}`` [m^2, rad^2;
        m^2/s^2, rad^2/s^2] (module docstring), or None where there is no calibration with
        ``sigma_position_m``, ``sigma_heading_rad`` and ``window_s``.
    """
    noise = (robot.provenance.get("calibration") or {}).get("noise") or {}
    if not all(n in noise for n in ("sigma_position_m", "sigma_heading_rad", "window_s")) or noise["window_s"] <= 0:
        return None
    sp, sh, t = noise["sigma_position_m"], noise["sigma_heading_rad"], noise["window_s"]
    rel = noise.get("k_relative_std", 0.0)
    vx, vy = noise.get("vx_rms", 0.0), noise.get("vy_rms", 0.0)
    u = UNOBSERVED
    return {"pose": [sp**2, sp**2, u, u, u, sh**2],
            "twist": [(sp / t) ** 2 + (vx * rel) ** 2, (sp / t) ** 2 + (vy * rel) ** 2, u, u, u, (sh / t) ** 2]}


def yaml_double(x: float) -> str:
    """A float as YAML text that every parser reads as a double (``1.0e-05``, ``2.0``, never ``2``)."""
    if not math.isfinite(x):
        return ".nan" if math.isnan(x) else (".inf" if x > 0 else "-.inf")
    t = f"{x:.9g}"
    if "e" in t and "." not in t:
        t = t.replace("e", ".0e")
    elif "e" not in t and "." not in t:
        t += ".0"
    return t


def controller_yaml_text(robot: RobotDescription, *, controller: str = DEFAULT_CONTROLLER, prefix: str = "",
                         state_joints: Sequence[str] | None = None, base_frame: str = "base_link",
                         odom_frame: str = "odom") -> str:
    """The ``mecanum_drive_controller`` parameter file of a robot description.

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        controller: the controller's name in the controller manager (the file's top key).
        prefix: the wheel joints' prefix, as given to the URDF export.
        state_joints: four joints to read the wheels' states from (1 FL, 2 FR, 3 RL, 4 RR),
            where they differ from the command joints (a chained controller); None writes none.
        base_frame: ``base_frame_id`` (the prefix is put before it).
        odom_frame: ``odom_frame_id``.

    Returns:
        The YAML text, ``<controller>: ros__parameters: ...`` with the header comment of
        [`RobotDescription.header_lines`][identification.export.RobotDescription.header_lines]:
        the joint names, ``kinematics.*``, the frames, the covariances where the calibration
        gives them (``covariance_diagonals``) and the limits where known (``motion_limits``).

    Raises:
        OptionError: an empty or non-identifier name, or ``state_joints`` not four names.

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import controller_yaml_text, robot_from
        >>> text = controller_yaml_text(robot_from(nominal=mj.ModelParams.paper()))
        >>> "sum_of_robot_center_projection_on_X_Y_axis: 0.253" in text
        True
    """
    from mecanum_jax import OptionError

    names = {"controller": controller, "prefix": prefix or "x", "base_frame": base_frame, "odom_frame": odom_frame}
    if state_joints is not None:
        if isinstance(state_joints, str) or len(state_joints) != 4:
            raise OptionError("state_joints", state_joints, "must be four joint names (FL, FR, RL, RR)")
        names |= {f"state_joints[{i}]": j for i, j in enumerate(state_joints)}
    for n, v in names.items():
        if not isinstance(v, str) or not v or not all(ch.isalnum() or ch in "_/" for ch in v):
            raise OptionError(n, v, "must be a ROS name (letters, digits, '_', '/')")
    header = ["# " + line for line in robot.header_lines()]
    out = [*header, "#", "# mecanum_drive_controller (ros2_controllers) parameters; the names are the controller's own",
           f"{controller}:", "  ros__parameters:"]
    i = "    "
    for param, joint in zip(JOINT_PARAMETERS, joint_names(prefix), strict=True):
        out.append(f'{i}{param}_command_joint_name: "{joint}"')
    if state_joints is not None:
        for param, joint in zip(JOINT_PARAMETERS, state_joints, strict=True):
            out.append(f'{i}{param}_state_joint_name: "{joint}"')
    out += [f"{i}kinematics:",
            f"{i}  base_frame_offset:  # base_frame_id's pose in the wheels' centre frame [m, m, rad]",
            f"{i}    x: 0.0", f"{i}    y: 0.0", f"{i}    theta: 0.0",
            f"{i}  # the rolling radius k = R + r [m] ({robot.R.source} R, {robot.r.source} r)",
            f"{i}  wheels_radius: {yaml_double(robot.k)}",
            f"{i}  # sx + sy [m]: half wheelbase + half track ({robot.sx.source} sx, {robot.sy.source} sy),"
            " not the full wheelbase + track",
            f"{i}  sum_of_robot_center_projection_on_X_Y_axis: {yaml_double(robot.s)}",
            f'{i}base_frame_id: "{prefix}{base_frame}"', f'{i}odom_frame_id: "{odom_frame}"']
    cov = covariance_diagonals(robot)
    if cov is not None:
        out += [f"{i}# from the calibration's residual noise (pose over its window; twist: that over the window,",
                f"{i}# plus k's relative std at the log's rms speeds); {yaml_double(UNOBSERVED)}: not estimated",
                f"{i}pose_covariance_diagonal: [{', '.join(yaml_double(v) for v in cov['pose'])}]",
                f"{i}twist_covariance_diagonal: [{', '.join(yaml_double(v) for v in cov['twist'])}]"]
    lim = motion_limits(robot)
    if lim:
        out.append(f"{i}# limits from the torque limit {yaml_double(robot.torque_limit.value)} N m, the robot's 2A+C,"
                   " 4B+C and N f (and b for the speeds)")
        for axis, kind in (("linear:\n" + i + "  x", "linear"), ("  y", "linear"), ("angular:\n" + i + "  z",
                                                                                       "angular")):
            out.append(f"{i}{axis}:")
            j = i + "    "
            if f"{kind}_velocity" in lim:
                out += [f"{j}max_velocity: {yaml_double(lim[f'{kind}_velocity'])}",
                        f"{j}min_velocity: {yaml_double(-lim[f'{kind}_velocity'])}"]
            out += [f"{j}max_acceleration: {yaml_double(lim[f'{kind}_acceleration'])}",
                    f"{j}max_deceleration: {yaml_double(-lim[f'{kind}_deceleration'])}"]
    return "\n".join(out) + "\n"


def export_controller_yaml(robot: RobotDescription, path: str | os.PathLike, **options: Any):
    """Write the ``mecanum_drive_controller`` parameter file, atomically.

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        path: the ``.yaml`` to write (an existing file is replaced whole).
        **options: [`controller_yaml_text`][identification.export.controller_yaml_text]'s
            keywords (``controller``, ``prefix``, ``state_joints``, ``base_frame``, ``odom_frame``).

    Returns:
        The path written (``pathlib.Path``).

    Raises:
        OptionError: a bad option.
        OutputError: the file cannot be written.
    """
    return write_export(path, lambda: controller_yaml_text(robot, **options))
