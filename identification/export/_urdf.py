"""URDF of a [`RobotDescription`][identification.export.RobotDescription], with a ros2_control block.

The model: ``base_link`` (the platform: the robot's mass and yaw inertia less the wheels', its
centre of mass at S, the height ``k`` above the floor) and four wheel links on ``continuous``
joints (wheel order 1 FL, 2 FR, 3 RL, 4 RR at ``(+-sx, +-sy, 0)``, axis ``0 1 0`` for all four,
so a positive rate drives forward as in (2.5)-(2.8) and as ``mecanum_drive_controller`` and
gz-sim's ``MecanumDrive`` expect). The rollers are lumped into the wheel link (URDF has no
passive rollers): each wheel link carries the wheel's whole mass and its spin inertia ``C``
(3.11), rollers included. Each joint has ``damping = b`` where fitted and ``friction = N f``
(3.47), and ``limit effort`` the torque limit where one is given.
"""

from __future__ import annotations

import os
from typing import Any

from ._files import write_export
from ._mjcf import WHEELS, joint_names
from ._robot import RobotDescription

COMMAND_INTERFACES = ("velocity", "effort")
DEFAULT_PLUGIN = "mock_components/GenericSystem"  # ros2_control's mock hardware: replace with your robot's
_NO_SPEED_LIMIT = 1e9  # [rad/s] URDF's <limit> needs a velocity; written where none is known, and said so


def fmt(x: float) -> str:
    """A number as the text files write it (9 significant digits)."""
    return f"{x:.9g}"


def xml_comment(robot: RobotDescription, extra: list[str] = ()) -> str:
    """The header comment: ``header_lines()`` and ``extra``, safe inside ``<!-- -->``."""
    lines = [*robot.header_lines(), *extra]
    return "<!--\n" + "\n".join("  " + line.replace("--", "- -") for line in lines) + "\n-->"


def link_inertials(robot: RobotDescription, prefix: str = "") -> list[dict[str, Any]]:
    """The five links' inertial data, as the URDF and SDF exports write them.

    Args:
        robot: the description.
        prefix: put before each link and joint name.

    Returns:
        One dict per link, ``base_link`` first, then the wheels 1 FL, 2 FR, 3 RL, 4 RR:
        ``{"name", "joint" (None for the base), "xyz" (position in base_link) [m], "mass" [kg],
        "inertia": (ixx, iyy, izz) [kg m^2] about the link's centre of mass, axes of base_link}``.
        The platform's roll and pitch inertia is 0.6 of its yaw inertia (an assumption: a
        plate-like body; they do not act on a robot on the floor); a wheel's is ``(0.6 C, C, 0.6 C)``
        with the rollers lumped in.
    """
    izz = robot.platform_yaw_inertia
    out = [{"name": f"{prefix}base_link", "joint": None, "xyz": (0.0, 0.0, 0.0), "mass": robot.platform_mass,
            "inertia": (0.6 * izz, 0.6 * izz, izz)}]
    wy, c = robot.wheel_yaw_inertia.value, robot.wheel_inertia.value
    for w, joint, (x, y) in zip(WHEELS, joint_names(prefix), robot.wheel_positions(), strict=True):
        out.append({"name": f"{prefix}wheel_{w}", "joint": joint, "xyz": (x, y, 0.0),
                    "mass": robot.wheel_mass.value, "inertia": (wy, c, wy)})
    return out


def wheel_speed_limit(robot: RobotDescription) -> float | None:
    """The wheels' top rate under the torque limit, ``(tau_max - N f) / b`` [rad/s], where known.

    Args:
        robot: the description.

    Returns:
        The rate where a torque limit is given, ``b`` was fitted and the limit exceeds ``N f``;
        else None.
    """
    if robot.torque_limit is None or robot.damping is None or robot.damping.value <= 0:
        return None
    spare = robot.torque_limit.value - max(robot.wheel_friction())
    return spare / robot.damping.value if spare > 0 else None


def ros2_control_block(robot: RobotDescription, *, plugin: str = DEFAULT_PLUGIN, command: str = "velocity",
                       prefix: str = "", name: str = "mecanum", indent: str = "  ") -> str:
    """The ``<ros2_control>`` block for the exported URDF's four wheel joints.

    Args:
        robot: the description (the limits of the command interfaces).
        plugin: the system hardware plugin's name (``<hardware><plugin>``), a placeholder for
            your robot's driver (default ros2_control's mock ``mock_components/GenericSystem``).
        command: the command interface, ``"velocity"`` (what ``mecanum_drive_controller``
            commands) or ``"effort"``.
        prefix: the joint names' prefix.
        name: the block's name.
        indent: put before each line.

    Returns:
        The XML text: one ``type="system"`` block, each joint with the command interface
        (``min``/``max`` where known: the torque limit for effort, the top rate for velocity)
        and the ``position`` and ``velocity`` state interfaces.

    Raises:
        OptionError: a ``command`` not in ``COMMAND_INTERFACES``, or an empty ``plugin``.
    """
    from mecanum_jax import OptionError
    from mecanum_jax.internal import check_choice

    check_choice("command", command, COMMAND_INTERFACES)
    if not isinstance(plugin, str) or not plugin.strip() or any(ch in plugin for ch in "<>&\"'"):
        raise OptionError("plugin", plugin, "must be a hardware plugin's name (no XML characters)")
    limit = robot.torque_limit.value if command == "effort" and robot.torque_limit is not None else None
    if command == "velocity":
        limit = wheel_speed_limit(robot)
    i = indent
    out = [f'{i}<ros2_control name="{name}" type="system">', f"{i}  <hardware>",
           f"{i}    <plugin>{plugin.strip()}</plugin>", f"{i}  </hardware>"]
    for joint in joint_names(prefix):
        out.append(f'{i}  <joint name="{joint}">')
        if limit is None:
            out.append(f'{i}    <command_interface name="{command}"/>')
        else:
            out += [f'{i}    <command_interface name="{command}">', f'{i}      <param name="min">{fmt(-limit)}</param>',
                    f'{i}      <param name="max">{fmt(limit)}</param>', f"{i}    </command_interface>"]
        out += [f'{i}    <state_interface name="position"/>', f'{i}    <state_interface name="velocity"/>',
                f"{i}  </joint>"]
    out.append(f"{i}</ros2_control>")
    return "\n".join(out)


def urdf_text(robot: RobotDescription, *, name: str = "mecanum", prefix: str = "", ros2_control: bool = False,
              plugin: str = DEFAULT_PLUGIN, command: str = "velocity") -> str:
    """The URDF of a robot description (layout in the module docstring).

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        name: the robot's name.
        prefix: put before each link and joint name (``""`` for none).
        ros2_control: add the ``<ros2_control>`` block
            ([`ros2_control_block`][identification.export.ros2_control_block]).
        plugin: its hardware plugin's name.
        command: its command interface, ``"velocity"`` or ``"effort"``.

    Returns:
        The URDF text, with the header comment of
        [`RobotDescription.header_lines`][identification.export.RobotDescription.header_lines].

    Raises:
        OptionError: a bad ``command`` or ``plugin``.

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import urdf_text, robot_from
        >>> "<robot" in urdf_text(robot_from(nominal=mj.ModelParams.paper()))
        True
    """
    k = robot.k
    links = link_inertials(robot, prefix)
    speed = wheel_speed_limit(robot)
    notes = ["rollers lumped into each wheel link: its mass and spin inertia C include the rollers'",
             f"platform: {fmt(robot.platform_mass)} kg, yaw inertia {fmt(robot.platform_yaw_inertia)} kg m^2 about S"
             " (totals less four wheels); roll/pitch inertia 0.6 of it (assumption)",
             "joints: friction = N f (3.47) [N m], damping = b [N m s/rad] (0 where not fitted),"
             " limit effort = the torque limit [N m]"]
    if robot.torque_limit is not None and speed is None:
        notes.append(f"limit velocity {fmt(_NO_SPEED_LIMIT)} rad/s: no speed limit known (URDF needs one)")
    block = ros2_control_block(robot, plugin=plugin, command=command, prefix=prefix) if ros2_control else None
    out = ['<?xml version="1.0"?>', xml_comment(robot, notes), f'<robot name="{name}">']
    base = links[0]
    ixx, iyy, izz = base["inertia"]
    sx, sy = robot.sx.value, robot.sy.value
    out += [f'  <link name="{base["name"]}">',
            "    <inertial>", '      <origin xyz="0 0 0" rpy="0 0 0"/>', f'      <mass value="{fmt(base["mass"])}"/>',
            f'      <inertia ixx="{fmt(ixx)}" ixy="0" ixz="0" iyy="{fmt(iyy)}" iyz="0" izz="{fmt(izz)}"/>',
            "    </inertial>",
            "    <visual>", "      <geometry>",
            f'        <box size="{fmt(2 * sx)} {fmt(2 * max(sy - 0.6 * k, 0.3 * sy))} {fmt(0.6 * k)}"/>',
            "      </geometry>", "    </visual>", "  </link>"]
    damping = robot.damping.value if robot.damping is not None else 0.0
    for link, friction in zip(links[1:], robot.wheel_friction(), strict=True):
        wx, wy_, wz = link["inertia"]
        geometry = ["      <origin xyz=\"0 0 0\" rpy=\"1.5707963267949 0 0\"/>", "      <geometry>",
                    f'        <cylinder radius="{fmt(k)}" length="{fmt(0.6 * k)}"/>', "      </geometry>"]
        out += [f'  <link name="{link["name"]}">',
                "    <inertial>", '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                f'      <mass value="{fmt(link["mass"])}"/>',
                f'      <inertia ixx="{fmt(wx)}" ixy="0" ixz="0" iyy="{fmt(wy_)}" iyz="0" izz="{fmt(wz)}"/>',
                "    </inertial>", "    <visual>", *geometry, "    </visual>",
                "    <collision>", *geometry, "    </collision>", "  </link>",
                f'  <joint name="{link["joint"]}" type="continuous">',
                f'    <parent link="{base["name"]}"/>', f'    <child link="{link["name"]}"/>',
                f'    <origin xyz="{" ".join(fmt(v) for v in link["xyz"])}" rpy="0 0 0"/>',
                '    <axis xyz="0 1 0"/>',
                f'    <dynamics damping="{fmt(damping)}" friction="{fmt(friction)}"/>']
        if robot.torque_limit is not None:
            out.append(f'    <limit effort="{fmt(robot.torque_limit.value)}"'
                       f' velocity="{fmt(speed if speed is not None else _NO_SPEED_LIMIT)}"/>')
        out.append("  </joint>")
    if block:
        out.append(block)
    out += ["</robot>", ""]
    return "\n".join(out)


def export_urdf(robot: RobotDescription, path: str | os.PathLike, **options: Any):
    """Write the URDF of a robot description, atomically (an existing file is replaced whole).

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        path: the ``.urdf`` to write.
        **options: [`urdf_text`][identification.export.urdf_text]'s keywords (``name``,
            ``prefix``, ``ros2_control``, ``plugin``, ``command``).

    Returns:
        The path written (``pathlib.Path``).

    Raises:
        OptionError: a bad option.
        OutputError: the file cannot be written.

    Examples:
        >>> import mecanum_jax as mj
        >>> from identification.export import export_urdf, robot_from
        >>> robot = robot_from(nominal=mj.ModelParams.paper(), torque=0.5)
        >>> path = export_urdf(robot, "robot.urdf", ros2_control=True)
        >>> "<ros2_control" in path.read_text()
        True
    """
    return write_export(path, lambda: urdf_text(robot, **options))

