"""``mecanum-jax excite``: design the motion to drive so that ``identify`` learns most.

Parse (every number checked: one line naming the value or limit; the rates bounded by the samples
they ask for), check the outputs (``--out``, ``--csv``, ``--plot``, ``--json``: not an input, a
regular file, an existing one only with ``--overwrite``: ``mecanum_jax.cli._outputs``) before
anything is computed, then load the nominal robot (the paper's, ``--params``, ``--from-fit``,
``--geometry``), compute
(``identification.design_excitation``) and write: the summary on stdout (which targets and why,
the predicted intervals beside the baseline's, limits used / allowed), the plan MCAP
(``mecanum_jax.logs.write_plan``: ``/cmd_vel`` to play, ``/plan/joint_states`` expected), the CSV,
the JSON and the figure, each atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import pathlib

from mecanum_jax.cli._help import DESIGN, LIMITS, MODEL, OUTPUTS, SENSOR, groups
from mecanum_jax.cli._options import geometry, number
from mecanum_jax.cli._outputs import add_overwrite, check_outputs, check_samples, seed

_FIGURES = ("png", "pdf", "svg", "jpg", "jpeg")


def _positive(what: str):  # noqa: ARG001 (argparse's message names the option)
    def parse(text: str) -> float:
        return number(text, positive=True)

    return parse


def _dims(what: str):
    """``LxW`` [m], both > 0 (``3x2``)."""

    def parse(text: str) -> tuple[float, float]:
        parts = text.lower().replace("*", "x").split("x")
        if len(parts) != 2:
            raise argparse.ArgumentTypeError(f"expected LENGTHxWIDTH in m (e.g. 3x2), got {text!r}")
        return tuple(number(p.strip(), positive=True) for p in parts)

    return parse


def _start(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,YAW [m, m, rad], got {text!r}")
    return tuple(number(p.strip()) for p in parts)


def _one_of(module: str, name: str):
    """A parser of a name that must be one of the library's tuple ``module.name``.

    The library is imported when the option is parsed (given, or its default), not when the
    parser is built, so that ``mecanum-jax --help`` and ``excite --help`` import neither JAX
    nor NumPy; the message of a bad name is argparse's own for ``choices``.
    """

    def parse(text: str) -> str:
        choices = getattr(importlib.import_module(module), name)
        if text not in choices:
            raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from "
                                             f"{', '.join(map(repr, choices))})")
        return text

    return parse


def _int_at_least(what: str, low: int):
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = low - 1
        if n < low:
            raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= {low}")
        return n

    return parse


def add_parser(sub) -> None:
    """Register the ``excite`` subcommand."""
    from identification.design import CRITERIA  # the names alone: no JAX, no NumPy
    from mecanum_jax import MODELS
    p = sub.add_parser(
        "excite",
        help="design the motion to drive for identify (a plan MCAP to play with ros2 bag play)",
        description="Design a smooth reference path (a Fourier series of the world pose, at rest "
                    "at both ends) that maximises what `identify` learns about the parameters it "
                    "can identify for this model, within the robot's limits and the room; prints "
                    "the targets and why, the predicted 95% intervals beside those of random "
                    "plans, and the limits used. Play it with `ros2 bag play PLAN.mcap --topics "
                    "/cmd_vel`.")
    g = groups(p, MODEL, DESIGN, LIMITS, SENSOR, OUTPUTS)
    g[MODEL].add_argument("--model", choices=tuple(MODELS), default="rolling",
                          help="the model `identify` will fit")
    g[MODEL].add_argument("--params", type=pathlib.Path, metavar="FILE",
                          help="nominal parameters: TOML as `simulate --params` takes (default: "
                               "the paper's robot)")
    g[MODEL].add_argument("--from-fit", type=pathlib.Path, metavar="FIT.json",
                          help="nominal parameters from an `identify --json` result, and the model error "
                               "its residuals show (added to the predicted intervals)")
    g[MODEL].add_argument("--geometry", type=geometry, metavar="R=..,r=..,sx=..,sy=..|RESULT.json",
                          help="wheel geometry [m] (overrides the nominal's)")
    g[MODEL].add_argument("--mass", type=_positive("--mass"), metavar="KG",
                          help="known total mass m_pc [kg] (the fit's --mass: fixes A)")
    d = g[DESIGN]
    d.add_argument("--duration", type=_positive("--duration"), default=30.0, metavar="SECONDS",
                   help="plan length [s]")
    d.add_argument("--seed", type=seed, default=0, metavar="N",
                   help="seeds the optimiser's random starts and the baseline")
    d.add_argument("--criterion", choices=CRITERIA, default=CRITERIA[0],
                   help="log-det of the targets' information, or their worst relative std")
    d.add_argument("--starts", type=_int_at_least("--starts", 1), default=4, metavar="N",
                   help="random starts of the optimiser")
    d.add_argument("--steps", type=_int_at_least("--steps", 0), default=30, metavar="N",
                   help="L-BFGS iterations (half per start on the first family, 1.5x on each later one)")
    d.add_argument("--harmonics", type=_int_at_least("--harmonics", 2), metavar="N",
                   help="Fourier harmonics (default: one per second of plan, at least 3)")
    d.add_argument("--baseline", type=_int_at_least("--baseline", 0), default=20, metavar="N",
                   help="random plans of the baseline (0: none)")
    lim = g[LIMITS]  # each enforced on the nominal robot at every sample
    lim.add_argument("--torque", type=_positive("--torque"), default=0.5, metavar="N_M",
                     help="wheel torque limit [N m], enforced at every sample")
    lim.add_argument("--torque-margin", type=float, default=0.3, metavar="FRACTION",
                     help="fraction of --torque left for the robot's own feedback")
    lim.add_argument("--wheel-speed", type=_positive("--wheel-speed"), default=20.0, metavar="RAD/S",
                     help="wheel rate limit [rad/s]")
    lim.add_argument("--speed", type=_positive("--speed"), default=0.6, metavar="M/S",
                     help="body speed limit [m/s]")
    lim.add_argument("--yaw-rate", type=_positive("--yaw-rate"), default=2.0, metavar="RAD/S",
                     help="yaw rate limit [rad/s]")
    lim.add_argument("--acceleration", type=_positive("--acceleration"), default=1.0, metavar="M/S2",
                     help="planar acceleration limit [m/s^2]")
    lim.add_argument("--room", type=_dims("--room"), default="3x2", metavar="LxW",
                     help="free floor, length along x by width along y [m]")
    lim.add_argument("--footprint", type=_dims("--footprint"), metavar="LxW",
                     help="robot outline [m] (default: from the geometry, 2(sx+R+r) x 2sy+R+r)")
    lim.add_argument("--start", type=_start, metavar="X,Y,YAW",
                     help="start pose in the room [m, m, rad] (default: the room's centre, yaw 0)")
    n = g[SENSOR]  # the log to be recorded; the defaults are mecanum_jax.logs.Sensor.realistic()'s
    n.add_argument("--log-rate", type=_positive("--log-rate"), default=200.0, metavar="HZ",
                   help="rate the robot logs joint states at [Hz]")
    n.add_argument("--velocity-noise", type=lambda s: number(s, positive=True, allow_zero=True),
                   default=0.01, metavar="RAD/S", help="wheel-rate noise std [rad/s]")
    n.add_argument("--effort-noise", type=lambda s: number(s, positive=True, allow_zero=True),
                   default=0.02, metavar="FRACTION", help="effort noise std, fraction of the RMS effort")
    n.add_argument("--stamp-jitter", type=lambda s: number(s, positive=True, allow_zero=True),
                   default=1e-4, metavar="SECONDS", help="timestamp jitter std [s]")
    w = g[OUTPUTS]
    w.add_argument("--out", type=pathlib.Path, metavar="PLAN.mcap", help="the plan MCAP to play")
    w.add_argument("--rate", type=_positive("--rate"), default=50.0, metavar="HZ",
                   help="/cmd_vel rate [Hz]")
    w.add_argument("--cmd-type", type=_one_of("mecanum_jax.logs", "CMD_TYPES"), default="twist_stamped",
                   metavar="TYPE", help="/cmd_vel message type, one of mecanum_jax.logs.CMD_TYPES "
                                        "(twist_stamped: TwistStamped, stamp zero, frame base_link)")
    w.add_argument("--csv", type=pathlib.Path, metavar="PLAN.csv",
                   help="t, world x, y, yaw, body-frame vx, vy, wz")
    w.add_argument("--plot", type=pathlib.Path, metavar="PLAN.png",
                   help="path in the room, signals against their limits, intervals vs baseline")
    w.add_argument("--json", type=pathlib.Path, metavar="OUT.json", help="the plan's summary")
    add_overwrite(w, "existing --out, --csv, --plot, --json files")
    p.set_defaults(func=run_excite)


def _check_args(args) -> None:
    from mecanum_jax import OptionError

    if args.params and args.from_fit:
        raise OptionError("--from-fit", str(args.from_fit), "and --params both give the nominal "
                          "robot: give one of them")
    if not (0.0 <= args.torque_margin < 1.0) or not math.isfinite(args.torque_margin):
        raise OptionError("--torque-margin", args.torque_margin, "must be in [0, 1)")
    inputs = [x for x in (args.params, args.from_fit) if x]
    for src in inputs:
        if not src.is_file():
            raise OptionError("--params" if src == args.params else "--from-fit", str(src), "no such file")
    _check_sizes(args)
    outs = [(args.out, "--out"), (args.csv, "--csv"), (args.plot, "--plot"), (args.json, "--json")]
    check_outputs(outs, inputs, overwrite=args.overwrite)
    if args.plot is not None and args.plot.suffix.lower().lstrip(".") not in _FIGURES:
        raise OptionError("--plot", str(args.plot), f"must end in one of .{', .'.join(_FIGURES)}")


MAX_SAMPLES = 1e6  # samples of the log a plan is designed for (5000 s at 200 Hz)
BYTES_PER_SAMPLE = 2.2e3  # the design's peak memory per log sample (30 s at 2 kHz: 0.86 GB; 200 Hz: 0.75)


def _check_sizes(args) -> None:
    """The rates and the duration size the design's arrays: bounded before anything is computed."""
    from mecanum_jax import OptionError

    per = f"over --duration {args.duration:g} s"
    check_samples("--log-rate", args.log_rate, args.duration * args.log_rate, MAX_SAMPLES, per=per,
                  bytes_per_sample=BYTES_PER_SAMPLE)
    check_samples("--rate", args.rate, args.duration * args.rate, MAX_SAMPLES, per=per)
    if args.harmonics is not None and args.harmonics / args.duration >= args.log_rate / 2:
        raise OptionError("--harmonics", args.harmonics, f"over --duration {args.duration:g} s reach "
                          f"{args.harmonics / args.duration:g} Hz, not below half the --log-rate "
                          f"{args.log_rate:g} Hz: the log could not resolve them")


def _nominal(args):
    import mecanum_jax as mj

    if args.params or args.from_fit:
        p = _load(args.params or args.from_fit, "--params" if args.params else "--from-fit")
    else:
        p = mj.ModelParams.paper()
    if args.geometry:
        p = p.replace(**{k: float(v) for k, v in args.geometry.items()})
    return p


def _load(path, what: str):
    """The nominal robot of ``--params`` or ``--from-fit`` (an ``identify --json`` fit), its
    errors naming the option."""
    from mecanum_jax import OptionError
    from mecanum_jax.cli._simulate import ParamsFileError, load_params

    if what == "--from-fit":
        from mecanum_jax.internal import read_result_file

        res = read_result_file(path, what)
        if res.kind != "fit":
            raise OptionError(what, str(path), f"is a {res.kind} result, not an identify fit")
    try:
        return load_params(path, what)[0]
    except ParamsFileError as e:
        raise OptionError(what, str(path), str(e).removeprefix(f"{path}: ")) from None


def run_excite(args) -> int:
    """Design the plan and write what was asked."""
    _check_args(args)
    import jax

    import identification as idf
    from identification.design import DesignOptions, Limits, ModelError
    from mecanum_jax.logs import Sensor

    lim = Limits(torque=args.torque, torque_margin=args.torque_margin,
                 wheel_speed=args.wheel_speed, speed=args.speed, yaw_rate=args.yaw_rate,
                 acceleration=args.acceleration, room=args.room, footprint=args.footprint,
                 start=args.start).checked()
    opts = DesignOptions(duration=args.duration, criterion=args.criterion, seed=args.seed,
                         starts=args.starts, steps=args.steps, harmonics=args.harmonics,
                         baseline=args.baseline).checked()
    noise = dataclasses.replace(Sensor.realistic(), velocity_std=args.velocity_noise,
                                effort_rel=args.effort_noise, stamp_jitter=args.stamp_jitter).checked()
    p = _nominal(args)
    jax.config.update("jax_enable_x64", True)  # a command, not the library: design, plot in float64
    model_error = ModelError.from_fit(args.from_fit, fallback=ModelError()) if args.from_fit else None
    plan = idf.design_excitation(p, opts, lim, model=args.model, mass=args.mass, noise=noise,
                                 log_rate=args.log_rate, model_error=model_error)
    print(plan.summary())
    if args.out:
        from mecanum_jax.logs import write_plan

        robot = {k: repr(float(getattr(plan.nominal, k))) for k in ("R", "r", "sx", "sy", "g")}
        write_plan(args.out, plan.t, plan.v_body, dphi=plan.dphi, tau=plan.tau, rate=args.rate,
                   cmd_type=args.cmd_type, metadata={"plan": plan.metadata()}, robot=robot)
        print(f"wrote {args.out} (/cmd_vel at {args.rate:g} Hz, {args.cmd_type}; play it with "
              f"`ros2 bag play {args.out} --topics /cmd_vel`)")
    if args.csv:
        plan.write_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.json:
        from mecanum_jax.internal import write_text

        write_text(args.json, plan.to_json())
        print(f"wrote {args.json}")
    if args.plot:
        plan.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0
