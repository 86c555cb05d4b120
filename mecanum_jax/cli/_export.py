"""``mecanum-jax export FIT.json [--mjcf OUT.xml] [--urdf OUT.urdf [--ros2-control]] [--controller-yaml Y] [--sdf S]``.

Parse (at least one output; every output path checked first, none an input or another
output, an existing file only with ``--overwrite``: ``mecanum_jax.cli._outputs``), load (the
fit and calibration JSON, ``identification``'s ``robot_from``: every number with its source,
the refusals), write (the texts made first, then each file atomically; the MJCF loaded by
``mujoco`` first where it is installed), print the numbers and their sources.
"""

from __future__ import annotations

import pathlib

from mecanum_jax.cli._outputs import add_overwrite

_OUTPUTS = (("mjcf", "--mjcf"), ("urdf", "--urdf"), ("controller_yaml", "--controller-yaml"), ("sdf", "--sdf"))


def add_parser(sub) -> None:
    """Register the ``export`` subcommand."""
    p = sub.add_parser(
        "export",
        help="write an identified robot as model files (MJCF, URDF + ros2_control, controller YAML, SDF)",
        description="Turn an identify --json result (and a calibrate --json result) into model files: "
                    "MJCF for MuJoCo (platform, wheels with their spin inertia and friction torque, "
                    "passive rollers at 45 degrees, motors), URDF (with a ros2_control block on "
                    "request), the ros2_controllers mecanum_drive_controller parameters, an SDF model "
                    "with gz-sim's MecanumDrive system. Every number's source (fit, calibration, "
                    "nominal, assumption) is in each file's header.")
    p.add_argument("fit", type=pathlib.Path, metavar="FIT.json", help="an identify --json result")
    p.add_argument("--mjcf", type=pathlib.Path, metavar="OUT.xml", help="the MJCF to write")
    p.add_argument("--urdf", type=pathlib.Path, metavar="OUT.urdf", help="the URDF to write")
    p.add_argument("--ros2-control", action="store_true",
                   help="put a <ros2_control> block for the wheel joints into the URDF")
    p.add_argument("--hardware-plugin", default="mock_components/GenericSystem", metavar="NAME",
                   help="the ros2_control system hardware plugin (a placeholder for your driver; "
                        "default: %(default)s)")
    p.add_argument("--command-interface", choices=("velocity", "effort"), default="velocity",
                   help="the ros2_control command interface of the wheel joints (default: %(default)s)")
    p.add_argument("--controller-yaml", type=pathlib.Path, metavar="OUT.yaml",
                   help="the mecanum_drive_controller parameter file to write")
    p.add_argument("--controller-name", default="mecanum_drive_controller", metavar="NAME",
                   help="the controller's name, the parameter file's top key (default: %(default)s)")
    p.add_argument("--sdf", type=pathlib.Path, metavar="OUT.sdf",
                   help="the SDF model with gz-sim's MecanumDrive system to write")
    p.add_argument("--prefix", default="", metavar="TEXT",
                   help="put before the link and joint names of the URDF, the SDF and the controller YAML")
    p.add_argument("--calibration", type=pathlib.Path, metavar="CAL.json",
                   help="a calibrate --json result: its k = R + r and s = sx + sy replace the fit's")
    p.add_argument("--mass", type=float, metavar="KG",
                   help="the robot's total mass m_pc [kg]; needed when the fit did not identify A "
                        "(a paper-model fit)")
    p.add_argument("--torque", type=float, metavar="N_M", help="the motors' torque limit [N m] (default: none)")
    p.add_argument("--rollers", type=int, default=12, metavar="N", help="rollers per wheel in the MJCF, 8 to 16")
    add_overwrite(p, "existing output files")
    p.set_defaults(func=run)


def run(args) -> int:
    """Build the description, write the files asked for, print its header. Returns 0."""
    from mecanum_jax import OptionError
    from mecanum_jax.cli._outputs import check_outputs
    from mecanum_jax.internal import write_text

    outputs = {name: getattr(args, name) for name, _ in _OUTPUTS if getattr(args, name) is not None}
    if not outputs:
        raise OptionError("export", "no output", "needs at least one of --mjcf, --urdf, --controller-yaml, --sdf")
    if args.ros2_control and "urdf" not in outputs:
        raise OptionError("--ros2-control", "without --urdf", "puts its block into the URDF: give --urdf too")
    inputs = [args.fit] + ([args.calibration] if args.calibration else [])
    flags = dict(_OUTPUTS)
    check_outputs([(path, flags[name]) for name, path in outputs.items()], inputs, overwrite=args.overwrite)
    from identification.export import controller_yaml_text, export_mjcf, robot_from, sdf_text, urdf_text

    robot = robot_from(fit=args.fit, calibration=args.calibration, mass=args.mass, torque=args.torque,
                       rollers=args.rollers)
    texts = {}  # every text made before any file is written
    if "urdf" in outputs:
        texts["urdf"] = urdf_text(robot, prefix=args.prefix, ros2_control=args.ros2_control,
                                  plugin=args.hardware_plugin, command=args.command_interface)
    if "controller_yaml" in outputs:
        texts["controller_yaml"] = controller_yaml_text(robot, controller=args.controller_name, prefix=args.prefix)
    if "sdf" in outputs:
        texts["sdf"] = sdf_text(robot, prefix=args.prefix)
    if "mjcf" in outputs:
        export_mjcf(robot, outputs["mjcf"])
    for name, text in texts.items():
        write_text(outputs[name], text)
    print("\n".join(robot.header_lines()))
    for path in outputs.values():
        print(f"wrote {path}")
    return 0
