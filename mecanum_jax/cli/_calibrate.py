"""``mecanum-jax calibrate LOG... [--validate LOG...] [--json F] [--plot F]``: kinematic calibration.

Parse (output paths checked before anything is read: ``mecanum_jax.cli._outputs``, an existing
file only with ``--overwrite``), load (``read_log`` with the read flags,
ground truth required), compute (``identification.calibrate``, then the validation), write
(table on stdout, ``--json``, ``--plot``, both atomically).
"""

from __future__ import annotations

import argparse
import pathlib


def _nominal(text: str) -> dict[str, float]:
    from mecanum_jax.cli._options import assignments

    g = assignments(text, ("k", "s"), "--nominal")
    if set(g) != {"k", "s"} or not all(v > 0 for v in g.values()):
        raise argparse.ArgumentTypeError("--nominal needs k=..,s=.. [m], both > 0")
    return g


def add_parser(sub) -> None:
    """Register the ``calibrate`` subcommand."""
    from mecanum_jax.cli._options import geometry
    from mecanum_jax.cli._outputs import add_overwrite
    from mecanum_jax.cli._read_flags import add_read_arguments

    p = sub.add_parser(
        "calibrate",
        help="calibrate the kinematics (rolling radius, half-sum, capture-body pose, time "
             "offsets) from logs with ground-truth poses",
        description="Fit the rolling radius k = R + r, the half-sum s = sx + sy, a lateral scale, "
                    "the pose of the ground-truth body and the time offsets to logs with "
                    "ground truth (motion capture); say what each log determines; validate by "
                    "10 s dead reckoning on other logs.")
    from mecanum_jax.cli._help import FIT, MODEL, OUTPUTS, VALIDATION, groups

    p.add_argument("logs", nargs="+", type=pathlib.Path, metavar="LOG",
                   help="MCAP files or rosbag2 bag directories (pooled into one calibration; "
                        "anywhere on the line)")
    g = groups(p, MODEL, FIT, VALIDATION, OUTPUTS)
    g[MODEL].add_argument("--nominal", type=_nominal, metavar="k=..,s=..",
                          help="nominal rolling radius and half-sum [m] (default: --geometry, else "
                               "the log's robot metadata)")
    g[MODEL].add_argument("--geometry", type=geometry, metavar="R=..,r=..,sx=..,sy=..|FILE",
                          help="nominal geometry [m], or a result file")
    g[MODEL].add_argument("--per-wheel", action="store_true", help="fit a rolling radius per wheel")
    g[FIT].add_argument("--window", type=float, default=2.0, metavar="SECONDS", help="fit window [s]")
    g[FIT].add_argument("--no-wheel-check", action="store_true",
                        help="calibrate even when a wheel looks swapped or reversed")
    g[VALIDATION].add_argument("--validate", nargs="+", type=pathlib.Path, default=[], metavar="LOG",
                               help="logs to validate on (not used in the fit); the list ends at "
                                    "the next option or --")
    g[VALIDATION].add_argument("--horizon", type=float, default=10.0, metavar="SECONDS",
                               help="validation window [s]")
    g[OUTPUTS].add_argument("--json", type=pathlib.Path, metavar="OUT.json", help="write the result here")
    g[OUTPUTS].add_argument("--plot", type=pathlib.Path, metavar="OUT.png",
                            help="figure: paths dead-reckoned with nominal and calibrated values, "
                                 "residuals")
    add_overwrite(g[OUTPUTS], "existing --json and --plot files")
    add_read_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Read, calibrate, validate, print, write. Returns 0."""
    import jax

    from mecanum_jax.cli._outputs import check_outputs
    from mecanum_jax.cli._read_flags import read_options
    from mecanum_jax.logs import read_log

    inputs = list(args.logs) + list(args.validate)
    check_outputs([(args.json, "--json"), (args.plot, "--plot")], inputs, overwrite=args.overwrite)
    jax.config.update("jax_enable_x64", True)  # a command, not the library: fit in float64
    from identification import calibrate

    opts = read_options(args)
    opts["require_pose"] = True
    if opts.get("effort") == "auto":
        opts["effort"] = "absent"  # calibration uses no effort
    logs = [read_log(p, **opts) for p in args.logs]
    vlogs = [read_log(p, **opts) for p in args.validate]
    result = calibrate(logs, nominal=args.nominal or args.geometry, window=args.window,
                       per_wheel=args.per_wheel, max_gap=opts.get("max_gap", 0.1),
                       check_wheels=not args.no_wheel_check,
                       counts_per_rev=opts.get("counts_per_rev") if opts.get("position_unit") == "ticks" else None,
                       gear_ratio=opts.get("gear_ratio"))
    if vlogs:
        result.validate(vlogs, horizon=args.horizon)
    for lg in logs + vlogs:
        for w in lg.warnings:
            print(f"{lg.source}: warning: {w}")
    print(result.summary())
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")
    if args.plot:
        result.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0
