"""``mecanum-jax export FIT.json --mjcf OUT.xml [--calibration CAL.json] [--mass KG] [--torque N_M]``.

Parse (output path checked first), load (the fit and calibration JSON, ``identification``'s
``robot_from``: every number with its source, the refusals), write (the MJCF, atomically,
loaded by ``mujoco`` first where it is installed), print the numbers and their sources.
"""

from __future__ import annotations

import pathlib


def add_parser(sub) -> None:
    """Register the ``export`` subcommand."""
    p = sub.add_parser(
        "export",
        help="write an identified robot as a model file (MJCF for MuJoCo)",
        description="Turn an identify --json result (and a calibrate --json result) into an MJCF "
                    "model: platform mass and yaw inertia, wheels with their spin inertia and "
                    "friction torque, passive rollers at 45 degrees, motors. Every number's "
                    "source (fit, calibration, nominal, assumption) is in the file's header.")
    p.add_argument("fit", type=pathlib.Path, metavar="FIT.json", help="an identify --json result")
    p.add_argument("--mjcf", type=pathlib.Path, metavar="OUT.xml", required=True,
                   help="the MJCF to write (replaced atomically)")
    p.add_argument("--calibration", type=pathlib.Path, metavar="CAL.json",
                   help="a calibrate --json result: its k = R + r and s = sx + sy replace the fit's")
    p.add_argument("--mass", type=float, metavar="KG",
                   help="the robot's total mass m_pc [kg]; needed when the fit did not identify A "
                        "(a paper-model fit)")
    p.add_argument("--torque", type=float, metavar="N_M", help="the motors' torque limit [N m] (default: none)")
    p.add_argument("--rollers", type=int, default=12, metavar="N", help="rollers per wheel, 8 to 16")
    p.set_defaults(func=run)


def run(args) -> int:
    """Build the description, write the MJCF, print its header. Returns 0."""
    from mecanum_jax.internal import check_output

    inputs = [args.fit] + ([args.calibration] if args.calibration else [])
    check_output(args.mjcf, inputs, what="--mjcf")
    from identification.export import export_mjcf, robot_from

    robot = robot_from(fit=args.fit, calibration=args.calibration, mass=args.mass, torque=args.torque,
                       rollers=args.rollers)
    export_mjcf(robot, args.mjcf)
    print("\n".join(robot.header_lines()))
    print(f"wrote {args.mjcf}")
    return 0
