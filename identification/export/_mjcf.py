"""MJCF (MuJoCo) of a [`RobotDescription`][identification.export.RobotDescription].

The model: a free ``base_link`` body (the platform: the robot's mass and yaw inertia less the
wheels'), four wheel bodies on hinges along their axles (wheel order 1 FL, 2 FR, 3 RL, 4 RR at
``(+-sx, +-sy)``, axis ``+y`` so a positive rate drives forward as in (2.5)-(2.8)), each with
``frictionloss = N f`` (3.47) and ``damping = b`` where fitted, and a ring of passive rollers,
each a body on a hinge along its own axis with a capsule that alone touches the floor. A motor
per wheel takes the torque (``ctrlrange`` the torque limit).

Rollers. A roller's axis, where it touches the floor, lies in the floor's plane at 45 degrees
to the axle: along ``(1, -1)`` for wheels 1 and 4 and ``(1, 1)`` for wheels 2 and 3 (body x, y),
which is what makes ``dphi = J v`` of (2.11) (the ground allows the contact to slide only along
the roller's axis). Each roller is an ellipsoid of radius ``r`` and semi-axis ``c`` along its
axis, at ``rho`` from the axle: at a wheel angle ``d`` from its lowest point it reaches down to
``rho cos d + sqrt(r^2 + (c^2 - r^2) sin^2(d) / 2)``, which ``c^2 = r^2 + 2 rho r`` makes flat
to second order, and its lowest point slides smoothly along the roller as a real barrel
roller's does. (A capsule's lowest point jumps from one end to the other as the roller passes
under the axle, so the axle's height zigzags and every roller knocks the robot: in MuJoCo that
costs as much torque as the fitted friction. Spheres dip between rollers.) ``rho`` is set so the
envelope's mean radius is ``k = R + r`` (plus the contacts' static sink, measured in MuJoCo),
and with 12 rollers the envelope's radius varies by 0.06 mm on the paper's wheel (0.13% of k,
``roller_layout``); 12 also keeps the roller-passing frequency high, with 48 roller bodies.
Sideways a roller's axis, tilted out of the floor's plane by up to ``pi / N`` as it passes,
projects a little off 45 degrees: the wheels run 1.2% ahead of ``J v`` (0.6% with 16 rollers);
forward and turning match ``J`` to 0.1% and 0.4%.

Contacts (chosen on the round trip of ``benchmarks/mujoco_round_trip.py``): ``condim 3``,
sliding friction 1 and none torsional or rolling (a rolling resistance would read as ``f``);
an elliptic cone with ``impratio 10`` (less tangential creep); ``solref 0.005 1`` (stiffer,
0.004 with capsules, lets the wheels leave the floor a third of the time; softer, 0.01, creeps
enough to raise the fitted ``N f`` by 11%; 0.005 by 4.5%); ``implicitfast`` at 0.5 ms (RK4 gives
the same accelerations to 0.1%); no ``noslip`` iterations (they did not change the friction).

Inertia. The spin inertia ``C`` goes into the wheel bodies (hub plus rollers, about the axle),
not into ``armature``: ``C`` is what the ground-bound robot's mass matrix (3.27) sees of a
wheel's own rotation, and a body inertia also carries the wheel's mass and yaw inertia with it
(what the platform equations need); a motor's reflected rotor inertia would be ``armature``,
but the fit cannot tell the two apart, so the file has ``armature = 0`` and says so.
"""

from __future__ import annotations

import math
import os
from typing import Any

from mecanum_jax import OptionError

from ._robot import RobotDescription

WHEELS = ("fl", "fr", "rl", "rr")  # wheel order 1 FL, 2 FR, 3 RL, 4 RR
_ROLLER_DIR = ((1, -1), (1, 1), (1, 1), (1, -1))  # the roller's axis at the contact, in body (x, y)
DEFAULT_TIMESTEP = 0.0005  # [s]


def joint_names(prefix: str = "") -> tuple[str, str, str, str]:
    """The four wheel joints' names in the exported files, wheel order 1 FL, 2 FR, 3 RL, 4 RR.

    Args:
        prefix: put before each name (``""`` for none).

    Returns:
        ``("wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint")`` with the prefix.

    Example:
        >>> from identification.export import joint_names
        >>> joint_names()[0]
        'wheel_fl_joint'
    """
    return tuple(f"{prefix}wheel_{w}_joint" for w in WHEELS)


def roller_layout(robot: RobotDescription, sink: float = 0.0) -> dict[str, float]:
    """The rollers' size and placement (module docstring): ``rho``, ``half_length``, ``radius`` [m].

    Args:
        robot: the description.
        sink: the contacts' static penetration under the robot's weight [m], added to
            ``rho`` so the loaded wheel rolls at ``k`` (``settle_sink``).

    Returns:
        ``{"rho": axis distance from the axle, "half_length": the ellipsoid's semi-axis c along
        the roller's axis, "radius": r, "envelope_variation": the envelope radius's peak-to-peak
        variation}`` [m].

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import roller_layout, robot_from
        >>> round(roller_layout(robot_from(nominal=mj.ModelParams.paper()))["half_length"], 4)
        0.0357
    """
    r, n = robot.r.value, robot.rollers
    deltas = [math.pi / n * i / 64 for i in range(65)]
    rho = robot.R.value + sink
    for _ in range(3):  # rho such that the mean depth over a roller is k + sink
        c = math.sqrt(r**2 + 2.0 * rho * r)  # the depth flat to second order at d = 0
        depth = [rho * math.cos(d) + math.sqrt(r**2 + (c**2 - r**2) * math.sin(d) ** 2 / 2.0) for d in deltas]
        rho += robot.R.value + r + sink - sum(depth) / len(depth)
    return {"rho": rho, "half_length": c, "radius": r, "envelope_variation": max(depth) - min(depth)}


def _rot_y(theta: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    c, s = math.cos(theta), math.sin(theta)
    return (c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2])


def _roller_inertia(m: float, r: float, half: float) -> tuple[float, float]:
    """Axial and transverse inertia of a solid ellipsoid of semi-axes r, r, half."""
    return 0.4 * m * r**2, 0.2 * m * (r**2 + half**2)


def _fmt(x: float) -> str:
    return f"{x:.9g}"


def _vec(v) -> str:
    return " ".join(_fmt(x) for x in v)


def wheel_bodies(robot: RobotDescription, sink: float = 0.0) -> dict[str, Any]:
    """The hub's and the rollers' inertial data, so that each wheel totals the description's.

    Args:
        robot: the description.
        sink: as for ``roller_layout``.

    Returns:
        ``{"hub_mass", "hub_inertia": (xx, yy, zz), "rollers": [(pos, axis), ...],
        "roller_mass", "roller_inertia": (axial, transverse)}`` in the wheel's frame (x forward,
        y along the axle, z up) [kg, kg m^2, m]; the rollers' axes are those of wheel 1.

    Raises:
        DataError: the rollers would leave the hub a negative inertia.
    """
    from mecanum_jax import DataError

    lay = roller_layout(robot, sink)
    n, rho = robot.rollers, lay["rho"]
    m_r = robot.roller_mass.value
    ia, it = _roller_inertia(m_r, lay["radius"], lay["half_length"])
    sums = [0.0, 0.0, 0.0]
    rollers = []
    for j in range(n):
        th = 2.0 * math.pi * j / n
        pos = _rot_y(th, (0.0, 0.0, -rho))
        u = _rot_y(th, (math.sqrt(0.5), -math.sqrt(0.5), 0.0))
        rollers.append((pos, u))
        for i in range(3):
            d2 = sum(pos[a] ** 2 for a in range(3) if a != i)
            sums[i] += it + (ia - it) * u[i] ** 2 + m_r * d2
    want = (robot.wheel_yaw_inertia.value, robot.wheel_inertia.value, robot.wheel_yaw_inertia.value)
    hub = tuple(w - s for w, s in zip(want, sums, strict=True))
    hub_mass = robot.wheel_mass.value - n * m_r
    if min(hub) <= 0 or hub_mass <= 0 or hub[0] + hub[2] < hub[1]:
        raise DataError(f"the rollers ({n} of {m_r:.3g} kg) leave the wheel hub no physical inertia {hub}")
    return {"hub_mass": hub_mass, "hub_inertia": hub, "rollers": rollers, "roller_mass": m_r,
            "roller_inertia": (ia, it)}


def mjcf_text(robot: RobotDescription, *, timestep: float = DEFAULT_TIMESTEP, friction: float = 1.0,
              floor: bool = True, name: str = "mecanum", sink: float = 0.0) -> str:
    """The MJCF of a robot description (layout and choices in the module docstring).

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        timestep: the simulation step [s] (default 0.5 ms: the stiffest roller contact resolves
            in ten steps).
        friction: the roller-floor sliding friction coefficient (high: the rollers roll, they
            do not slide, as (2.1)-(2.4) assume).
        floor: include a floor plane and a light (a scene that runs as it is).
        name: the model's name.
        sink: the contacts' static penetration [m] the rollers' axes are moved out by
            ([`settle_sink`][identification.export.settle_sink] measures it).

    Returns:
        The MJCF text, with the header comment of
        [`RobotDescription.header_lines`][identification.export.RobotDescription.header_lines].

    Raises:
        OptionError: a timestep or friction that is not positive.
        DataError: a wheel that cannot hold its rollers (``wheel_bodies``).

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import mjcf_text, robot_from
        >>> "<mujoco" in mjcf_text(robot_from(nominal=mj.ModelParams.paper()))
        True
    """
    from mecanum_jax.internal import check_positive

    check_positive("timestep", timestep)
    check_positive("friction", friction)
    lay = roller_layout(robot, sink)
    wb = wheel_bodies(robot, sink)
    k, sx, sy = robot.k, robot.sx.value, robot.sy.value
    # the platform: the totals less the wheels (about S; its centre of mass at S)
    m_p = robot.platform_mass
    izz = robot.platform_yaw_inertia
    ixx, iyy = 0.6 * izz, 0.6 * izz  # roll and pitch (assumption: a plate-like body; they do not act)
    header = "\n".join(["  " + line.replace("--", "- -") for line in robot.header_lines()])
    notes = [f"  rollers: {robot.rollers} per wheel, ellipsoids of radius {_fmt(lay['radius'])} m, half-length "
             f"{_fmt(lay['half_length'])} m, axes {_fmt(lay['rho'])} m from the axle; envelope radius",
             f"  varies by {lay['envelope_variation'] * 1e3:.3g} mm peak to peak about k = {_fmt(k)} m;"
             " the axes moved out",
             f"  by {sink * 1e3:.4g} mm, the contacts' static penetration under the robot's weight, so it rolls at k",
             f"  platform: {_fmt(m_p)} kg, yaw inertia {_fmt(izz)} kg m^2 about S (totals less four wheels);"
             f" roll/pitch inertia 0.6 of it (assumption)",
             "  wheel spin inertia C is body inertia (hub plus rollers), armature 0"
             " (the fit lumps rotor inertia into C)"]
    damping = robot.damping.value if robot.damping is not None else 0.0
    ia, it = wb["roller_inertia"]
    out = [f'<mujoco model="{name}">', "<!--", header, *notes, "-->",
           '  <compiler angle="radian" autolimits="true"/>',
           f'  <option timestep="{_fmt(timestep)}" integrator="implicitfast" cone="elliptic" impratio="10"'
           f' gravity="0 0 {_fmt(-robot.g.value)}"/>',
           "  <default>",
           '    <geom contype="0" conaffinity="0" density="0"/>',
           '    <default class="roller">',
           f'      <geom type="ellipsoid" contype="1" conaffinity="0" condim="3" friction="{_fmt(friction)} 0 0"'
           ' solref="0.005 1" solimp="0.95 0.99 0.001" priority="1"/>',
           '      <joint type="hinge" axis="0 0 1" damping="0" frictionloss="0" armature="0"/>',
           "    </default>",
           "  </default>",
           "  <worldbody>"]
    if floor:
        out += ['    <light pos="0 0 3" dir="0 0 -1" directional="true"/>',
                f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" condim="3"'
                f' friction="{_fmt(friction)} 0 0"/>']
    out += [f'    <body name="base_link" pos="0 0 {_fmt(k)}">',
            '      <freejoint name="base"/>',
            f'      <inertial pos="0 0 0" mass="{_fmt(m_p)}" diaginertia="{_vec((ixx, iyy, izz))}"/>',
            f'      <geom name="platform" type="box" size="{_vec((sx, max(sy - 0.6 * k, 0.3 * sy), 0.3 * k))}"'
            ' rgba="0.3 0.4 0.6 1"/>']
    for w, (wx, wy), (rx, ry), friction_loss in zip(WHEELS, robot.wheel_positions(), _ROLLER_DIR,
                                                    robot.wheel_friction(), strict=True):
        out += [f'      <body name="wheel_{w}" pos="{_vec((wx, wy, 0.0))}">',
                f'        <joint name="wheel_{w}_joint" type="hinge" axis="0 1 0" frictionloss="{_fmt(friction_loss)}"'
                f' damping="{_fmt(damping)}" armature="0"/>',
                f'        <inertial pos="0 0 0" mass="{_fmt(wb["hub_mass"])}"'
                f' diaginertia="{_vec(wb["hub_inertia"])}"/>',
                f'        <geom name="hub_{w}" type="cylinder" size="{_fmt(0.8 * robot.R.value)} {_fmt(0.3 * k)}"'
                ' zaxis="0 1 0" rgba="0.2 0.2 0.2 1"/>']
        for j, (pos, _) in enumerate(wb["rollers"]):
            th = 2.0 * math.pi * j / robot.rollers
            u = _rot_y(th, (rx * math.sqrt(0.5), ry * math.sqrt(0.5), 0.0))
            out += [f'        <body name="roller_{w}_{j}" pos="{_vec(pos)}" zaxis="{_vec(u)}">',
                    f'          <joint name="roller_{w}_{j}_joint" class="roller"/>',
                    f'          <inertial pos="0 0 0" mass="{_fmt(wb["roller_mass"])}"'
                    f' diaginertia="{_vec((it, it, ia))}"/>',
                    f'          <geom name="roller_{w}_{j}" class="roller" size="{_fmt(lay["radius"])}'
                    f' {_fmt(lay["radius"])} {_fmt(lay["half_length"])}" rgba="0.8 0.5 0.2 1"/>',
                    "        </body>"]
        out.append("      </body>")
    out += ["    </body>", "  </worldbody>", "  <actuator>"]
    limit = (f' ctrlrange="{_fmt(-robot.torque_limit.value)} {_fmt(robot.torque_limit.value)}"'
             if robot.torque_limit is not None else ' ctrllimited="false"')
    for w in WHEELS:
        out.append(f'    <motor name="motor_{w}" joint="wheel_{w}_joint" gear="1"{limit}/>')
    out += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(out)


def settle_sink(robot: RobotDescription, *, timestep: float = DEFAULT_TIMESTEP, friction: float = 1.0) -> float:
    """The rollers' static penetration into the floor under the robot's weight, measured in MuJoCo.

    The soft contacts (``solref`` 0.005 s: soft enough that the wheels stay on the floor over
        the rollers' hand-overs, stiff enough that tangential creep costs little torque) sink by
    a fraction of a millimetre, which would make the loaded rolling radius smaller than ``k``
    by as much; the exported rollers are moved out by it (two settles of 1 s, the second to
    correct the first).

    Args:
        robot: the description.
        timestep: MuJoCo's step [s].
        friction: the roller-floor friction coefficient.

    Returns:
        The sink [m]: ``k`` less the axles' height at rest.

    Raises:
        OptionError: ``mujoco`` is not installed.

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import settle_sink, robot_from
        >>> settle_sink(robot_from(nominal=mj.ModelParams.paper())) < 1e-3
        True
    """
    mujoco = import_mujoco()
    sink = 0.0
    for _ in range(2):
        m = mujoco.MjModel.from_xml_string(mjcf_text(robot, timestep=timestep, friction=friction, sink=sink))
        d = mujoco.MjData(m)
        for _ in range(int(round(1.0 / timestep))):
            mujoco.mj_step(m, d)
        sink += robot.k - float(d.qpos[2])
    return sink


def load_mjcf(text_or_path: str | os.PathLike):
    """Load an MJCF with the ``mujoco`` package (the optional extra ``sim``).

    Args:
        text_or_path: the MJCF text, or a path to it.

    Returns:
        The ``mujoco.MjModel``.

    Raises:
        OptionError: ``mujoco`` is not installed (``pip install 'mecanum-jax[sim]'``), or MuJoCo
            rejects the model (its message, on one line).

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import load_mjcf, mjcf_text, robot_from
        >>> model = load_mjcf(mjcf_text(robot_from(nominal=mj.ModelParams.paper())))
    """
    mujoco = import_mujoco()
    try:
        if isinstance(text_or_path, os.PathLike) or (isinstance(text_or_path, str) and "<mujoco" not in text_or_path):
            return mujoco.MjModel.from_xml_path(os.fspath(text_or_path))
        return mujoco.MjModel.from_xml_string(text_or_path)
    except ValueError as e:
        raise OptionError("mjcf", "model", "MuJoCo rejects it: " + " ".join(str(e).split())) from None


def import_mujoco():
    """The ``mujoco`` module, or an ``OptionError`` saying how to install it."""
    try:
        import mujoco
    except ImportError:
        raise OptionError("mujoco", "not installed", "is needed: pip install 'mecanum-jax[sim]'") from None
    return mujoco


def export_mjcf(robot: RobotDescription, path: str | os.PathLike, *, check: bool = True, **options: Any):
    """Write the MJCF of a robot description, atomically (an existing file is replaced whole).

    Args:
        robot: the [`RobotDescription`][identification.export.RobotDescription].
        path: the ``.xml`` to write.
        check: load the text with ``mujoco`` first and refuse what MuJoCo rejects. Where
            ``mujoco`` is installed the rollers' static sink is measured first
            ([`settle_sink`][identification.export.settle_sink]); without it the file is written
            unchecked with no sink (its header says so).
        **options: [`mjcf_text`][identification.export.mjcf_text]'s keywords (``timestep``,
            ``friction``, ``floor``, ``name``).

    Returns:
        The path written (``pathlib.Path``).

    Raises:
        OptionError: a bad option, or a model MuJoCo rejects.
        OutputError: the file cannot be written.

    Examples:
        >>> import mecanum_jax as mj
        >>> from identification.export import export_mjcf, robot_from
        >>> robot = robot_from(nominal=mj.ModelParams.paper(), torque=0.5)
        >>> export_mjcf(robot, "robot.xml").name  # checked: MuJoCo loads it
        'robot.xml'
    """
    import pathlib

    from mecanum_jax.internal import check_output, write_text

    check_output(path)
    try:
        import_mujoco()
        have = True
    except OptionError:
        have = False
    if have and "sink" not in options:
        options["sink"] = settle_sink(robot, **{k: v for k, v in options.items() if k in ("timestep", "friction")})
    text = mjcf_text(robot, **options)
    if check and have:
        load_mjcf(text)
    write_text(path, text)
    return pathlib.Path(path)
