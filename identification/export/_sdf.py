"""SDF (gz-sim) of a robot description, with the ``MecanumDrive`` system.

The model has the URDF's links and inertias (``link_inertials``: the rollers lumped into the
wheels) on ``revolute`` joints about ``0 1 0`` with ``damping = b``, ``friction = N f`` (3.47)
and the torque limit as ``effort``. A wheel's collision is a cylinder of radius ``k`` whose
friction is anisotropic, as a mecanum wheel's contact is: ``mu = 1`` along the roller's axis at
the contact (``fdir1``, in ``base_link``: ``(1, -1)`` for wheels 1 and 4, ``(1, 1)`` for 2 and
3, as in the MJCF) and ``mu2 = 0`` across it, where the roller turns freely.

gz-sim's ``MecanumDrive`` system (``gz-sim-mecanum-drive-system``) turns a twist into wheel
rates with the same J (2.11): ``wheel_separation`` is the track ``2 sy``, ``wheelbase`` is
``2 sx``, ``wheel_radius`` is ``k = R + r``, and ``(wheel_separation + wheelbase) / 2 = sx + sy``.
Its limits apply to the forward speed and the yaw rate alike (one speed limiter's numbers for
both): the file writes the linear ones (``motion_limits``), and says so.
"""

from __future__ import annotations

import os
from typing import Any

from ._files import write_export
from ._mjcf import joint_names
from ._robot import RobotDescription
from ._ros2 import motion_limits
from ._urdf import fmt, link_inertials, wheel_speed_limit, xml_comment

PLUGIN_FILENAME = "gz-sim-mecanum-drive-system"
PLUGIN_NAME = "gz::sim::systems::MecanumDrive"
SDF_VERSION = "1.9"
_ROLLER_DIR = ((1, -1), (1, 1), (1, 1), (1, -1))  # the rollers' axis at the contact, body (x, y), 1 FL .. 4 RR
_GZ_TAGS = ("front_left_joint", "front_right_joint", "back_left_joint", "back_right_joint")  # 1 FL .. 4 RR


def mecanum_drive_block(robot: RobotDescription, *, prefix: str = "", indent: str = "  ") -> str:
    """The ``<plugin>`` block of gz-sim's ``MecanumDrive`` system for the exported joints.

    Args:
        robot: the description.
        prefix: the wheel joints' prefix.
        indent: put before each line.

    Returns:
        The XML text: the four joints, ``wheel_separation = 2 sy``, ``wheelbase = 2 sx``,
        ``wheel_radius = k`` [m], and ``min/max_velocity`` [m/s], ``min/max_acceleration``
        [m/s^2] where the torque limit gives them.
    """
    i = indent
    out = [f'{i}<plugin filename="{PLUGIN_FILENAME}" name="{PLUGIN_NAME}">']
    out += [f"{i}  <{tag}>{joint}</{tag}>" for tag, joint in zip(_GZ_TAGS, joint_names(prefix), strict=True)]
    out += [f"{i}  <wheel_separation>{fmt(2 * robot.sy.value)}</wheel_separation>  <!-- 2 sy [m] -->",
            f"{i}  <wheelbase>{fmt(2 * robot.sx.value)}</wheelbase>  <!-- 2 sx [m] -->",
            f"{i}  <wheel_radius>{fmt(robot.k)}</wheel_radius>  <!-- k = R + r [m] -->"]
    lim = motion_limits(robot)
    if lim:
        own = (f"{fmt(lim['angular_velocity'])} rad/s and " if "angular_velocity" in lim else "") + \
            f"{fmt(lim['angular_acceleration'])} rad/s^2"
        out.append(f"{i}  <!-- the linear limits [m/s, m/s^2]; gz-sim applies the same numbers to the yaw rate,"
                   f" whose own are {own} -->")
        if "linear_velocity" in lim:
            out += [f"{i}  <min_velocity>{fmt(-lim['linear_velocity'])}</min_velocity>",
                    f"{i}  <max_velocity>{fmt(lim['linear_velocity'])}</max_velocity>"]
        out += [f"{i}  <min_acceleration>{fmt(-lim['linear_deceleration'])}</min_acceleration>",
                f"{i}  <max_acceleration>{fmt(lim['linear_acceleration'])}</max_acceleration>"]
    out.append(f"{i}</plugin>")
    return "\n".join(out)


def _inertial(link: dict[str, Any], i: str) -> list[str]:
    ixx, iyy, izz = link["inertia"]
    return [f"{i}<inertial>", f"{i}  <mass>{fmt(link['mass'])}</mass>", f"{i}  <inertia>",
            f"{i}    <ixx>{fmt(ixx)}</ixx><iyy>{fmt(iyy)}</iyy><izz>{fmt(izz)}</izz>",
            f"{i}    <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>", f"{i}  </inertia>", f"{i}</inertial>"]


def sdf_text(robot: RobotDescription, *, name: str = "mecanum", prefix: str = "") -> str:
    """The SDF model of a robot description with the ``MecanumDrive`` system (module docstring).

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        name: the model's name.
        prefix: put before each link and joint name.

    Returns:
        The SDF text (``<sdf version="1.9">``, one model), with the header comment of
        [`RobotDescription.header_lines`][identification.export.RobotDescription.header_lines].

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import sdf_text, robot_from
        >>> "gz::sim::systems::MecanumDrive" in sdf_text(robot_from(nominal=mj.ModelParams.paper()))
        True
    """
    k = robot.k
    links = link_inertials(robot, prefix)
    notes = ["rollers lumped into each wheel link; the wheel contact's friction is anisotropic instead"
             " (mu 1 along the roller axis, fdir1, and 0 across it)",
             "joints: friction = N f (3.47) [N m], damping = b [N m s/rad] (0 where not fitted),"
             " effort = the torque limit [N m]"]
    base = links[0]
    out = ['<?xml version="1.0"?>', xml_comment(robot, notes),
           f'<sdf version="{SDF_VERSION}" xmlns:gz="http://gazebosim.org/schema">', f'  <model name="{name}">',
           f"    <pose>0 0 {fmt(k)} 0 0 0</pose>",
           f'    <link name="{base["name"]}">', *_inertial(base, "      "),
           f'      <visual name="{base["name"]}_visual">', "        <geometry><box><size>"
           f"{fmt(2 * robot.sx.value)} {fmt(2 * max(robot.sy.value - 0.6 * k, 0.3 * robot.sy.value))} {fmt(0.6 * k)}"
           "</size></box></geometry>", "      </visual>", "    </link>"]
    damping = robot.damping.value if robot.damping is not None else 0.0
    speed = wheel_speed_limit(robot)
    for link, friction, (rx, ry) in zip(links[1:], robot.wheel_friction(), _ROLLER_DIR, strict=True):
        geometry = ["        <pose>0 0 0 1.5707963267949 0 0</pose>",
                    f"        <geometry><cylinder><radius>{fmt(k)}</radius><length>{fmt(0.6 * k)}</length>"
                    "</cylinder></geometry>"]
        x, y, z = link["xyz"]
        out += [f'    <link name="{link["name"]}">', f'      <pose relative_to="{base["name"]}">{fmt(x)} {fmt(y)}'
                f" {fmt(z)} 0 0 0</pose>", *_inertial(link, "      "),
                f'      <collision name="{link["name"]}_collision">', *geometry,
                "        <surface><friction><ode>", "          <mu>1</mu><mu2>0</mu2>",
                f'          <fdir1 gz:expressed_in="{base["name"]}">{rx} {ry} 0</fdir1>',
                "        </ode></friction></surface>", "      </collision>",
                f'      <visual name="{link["name"]}_visual">', *geometry, "      </visual>", "    </link>",
                f'    <joint name="{link["joint"]}" type="revolute">', f"      <parent>{base['name']}</parent>",
                f"      <child>{link['name']}</child>", "      <axis>", "        <xyz>0 1 0</xyz>",
                "        <limit>", "          <lower>-1e16</lower><upper>1e16</upper>"]
        if robot.torque_limit is not None:
            out.append(f"          <effort>{fmt(robot.torque_limit.value)}</effort>")
        if speed is not None:
            out.append(f"          <velocity>{fmt(speed)}</velocity>")
        out += ["        </limit>",
                f"        <dynamics><damping>{fmt(damping)}</damping><friction>{fmt(friction)}</friction></dynamics>",
                "      </axis>", "    </joint>"]
    out += [mecanum_drive_block(robot, prefix=prefix, indent="    "), "  </model>", "</sdf>", ""]
    return "\n".join(out)


def export_sdf(robot: RobotDescription, path: str | os.PathLike, **options: Any):
    """Write the SDF model with the ``MecanumDrive`` system, atomically.

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        path: the ``.sdf`` to write (an existing file is replaced whole).
        **options: [`sdf_text`][identification.export.sdf_text]'s keywords (``name``, ``prefix``).

    Returns:
        The path written (``pathlib.Path``).

    Raises:
        OutputError: the file cannot be written.
    """
    return write_export(path, lambda: sdf_text(robot, **options))
