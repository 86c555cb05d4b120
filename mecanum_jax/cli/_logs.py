"""``mecanum-jax simulate`` (write a simulated log) and ``mecanum-jax log-info`` (describe one).

Both raise :class:`~mecanum_jax.logs.LogError` / ``ValueError`` / ``OSError`` for bad input,
which the dispatcher in ``cli.py`` prints as one line with exit status 2. ``log-info`` exits
with 1 when the log is readable but cannot feed identification (the reason is printed).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import tomllib

_FMT = argparse.ArgumentDefaultsHelpFormatter
_LUMPED = ("A", "B", "C", "f", "R", "r", "sx", "sy", "g")
_PHYSICAL = ("m_p", "m_k", "I_k", "I_pzp", "I_kzp", "f", "R", "r", "sx", "sy", "g")


class ParamsFileError(ValueError):
    """A parameter file that cannot be used (names the file and the problem)."""


def _names(text: str) -> tuple[str, ...]:
    names = tuple(s.strip() for s in text.split(","))
    if len(names) != 4 or not all(names) or len(set(names)) != 4:
        raise argparse.ArgumentTypeError(f"need four distinct comma-separated names, got {text!r}")
    return names


def _signs(text: str) -> tuple[float, ...]:
    try:
        v = tuple(float(s) for s in text.split(","))
    except ValueError:
        v = ()
    if len(v) not in (1, 4) or any(x not in (-1.0, 1.0) for x in v):
        raise argparse.ArgumentTypeError(f"need +1/-1, or four of them comma-separated: {text!r}")
    return v if len(v) == 4 else v * 4


def _smoothing(text: str):
    if text in ("paper", "sign"):
        return text
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"need 'paper', 'sign' or a positive sharpness: {text!r}")
    return v


def add_read_arguments(p) -> None:
    """Add the ``read_log`` flags (topic, joints, signs, effort, clock, gaps) to a parser;
    :func:`read_options` turns the parsed flags back into keyword arguments."""
    p.add_argument("--topic", help="JointState topic (default: /joint_states or the only one)")
    p.add_argument("--joints", type=_names, metavar="FL,FR,RL,RR",
                   help="wheel joint names in wheel order (default: recognised)")
    p.add_argument("--position-sign", type=_signs, default=(1.0,) * 4, metavar="S[,S,S,S]")
    p.add_argument("--velocity-sign", type=_signs, default=(1.0,) * 4, metavar="S[,S,S,S]")
    p.add_argument("--effort-sign", type=_signs, default=(1.0,) * 4, metavar="S[,S,S,S]")
    p.add_argument("--effort", choices=("auto", "torque", "current", "absent"), default="auto",
                   help="what the effort field holds")
    p.add_argument("--kt", type=float, help="torque constant [N m/A] for --effort current")
    p.add_argument("--effort-topic", help="take the effort from this (command) topic")
    p.add_argument("--clock", choices=("auto", "header", "log"), default="auto")
    p.add_argument("--resample", choices=("auto", "snap", "linear"), default="auto")
    p.add_argument("--max-gap", type=float, default=0.1, help="longest gap filled [s]")
    p.add_argument("--min-duration", type=float, default=1.0, help="shortest usable log [s]")
    p.add_argument("--allow-truncated", action="store_true",
                   help="read a truncated file up to its last whole record")
    p.add_argument("--no-crc", action="store_true", help="skip CRC validation")


def read_options(args) -> dict:
    """``read_log`` keyword arguments from the common reading flags (also for ``identify``)."""
    return dict(topic=args.topic, joints=args.joints, position_sign=args.position_sign,
                velocity_sign=args.velocity_sign, effort_sign=args.effort_sign,
                effort=args.effort, kt=args.kt, effort_topic=args.effort_topic,
                clock=args.clock, resample=args.resample, max_gap=args.max_gap,
                min_duration=args.min_duration, allow_truncated=args.allow_truncated,
                validate_crcs=not args.no_crc)


def add_parser(sub) -> None:
    """Register ``simulate`` and ``log-info``."""
    from mecanum_jax.logs import EXCITATIONS

    s = sub.add_parser(
        "simulate", formatter_class=_FMT, help="simulate a run and write it as an MCAP log",
        description="Excite the robot, integrate the model (RK4) and write the run as a ROS 2 "
        "MCAP log (/joint_states, /odom, /tf; metadata 'robot' and 'simulation'), or as a "
        "Foxglove JSON log. The effort is sampled at the log rate and held as --hold says.")
    s.add_argument("--excitation", choices=EXCITATIONS, default="multisine")
    s.add_argument("--duration", type=float, default=20.0, help="[s]")
    s.add_argument("--rate", type=float, default=200.0, help="log and torque sample rate [Hz]")
    s.add_argument("--substeps", type=int, default=5, help="integrator steps per sample")
    s.add_argument("--model", choices=("paper", "rolling"), default="paper")
    s.add_argument("--params", type=pathlib.Path, metavar="FILE",
                   help="parameters: TOML (A, B, C, f, R, r, sx, sy[, g] or the physical m_p, "
                   "m_k, I_k, I_pzp, I_kzp, ...), or an `identify --json` result")
    s.add_argument("--seed", type=int, default=0, help="seeds excitation and sensor noise")
    s.add_argument("--amplitude", type=float, help="excitation amplitude [N m]")
    s.add_argument("--hold", choices=("zoh", "linear"), default="zoh",
                   help="how the torque acts between samples")
    s.add_argument("--smoothing", type=_smoothing, default="paper",
                   help="friction sgn: 'paper' (sigmoid, sharpness 10), 'sign', or a sharpness")
    s.add_argument("--noise", choices=("none", "realistic"), default="none",
                   help="sensor realism preset (the flags below override it)")
    s.add_argument("--ticks", type=int, help="encoder ticks per revolution")
    s.add_argument("--velocity-noise", type=float, help="rate noise std [rad/s]")
    s.add_argument("--effort-noise", type=float, help="effort noise std, fraction of RMS")
    s.add_argument("--stamp-jitter", type=float, help="header.stamp jitter std [s]")
    s.add_argument("--latency", type=float, help="recorder latency [s]")
    s.add_argument("--drop", type=float, help="probability of a dropped message")
    s.add_argument("--encoding", choices=("cdr", "json"), default="cdr")
    s.add_argument("--joints", type=_names, metavar="FL,FR,RL,RR", help="wheel joint names")
    s.add_argument("--kt", type=float, help="log motor current tau/kt instead of torque")
    s.add_argument("--robots", type=int, default=1,
                   help="simulate N robots (seeds SEED..SEED+N-1), one file each: FILE_<i>.mcap, "
                   "or FILE may contain {i}")
    s.add_argument("--out", type=pathlib.Path, required=True, metavar="FILE.mcap")
    s.set_defaults(func=run_simulate)

    i = sub.add_parser(
        "log-info", formatter_class=_FMT, help="describe an MCAP log or rosbag2 bag",
        description="Print duration, topics with rates and types, the wheel joints and their "
        "mapping, effort, time base problems, and whether the log can feed identification "
        "(exit status 1 when it cannot, 2 when it cannot be read).")
    i.add_argument("log", type=pathlib.Path, metavar="FILE.mcap|BAG_DIR")
    add_read_arguments(i)
    i.set_defaults(func=run_log_info)


def load_params(path: pathlib.Path):
    """ModelParams from a TOML file or an ``identify`` JSON result (missing geometry and g
    take the paper's values and are reported)."""
    from mecanum_jax import ModelParams, PhysicalParams

    try:
        text = path.read_bytes()
    except OSError as e:
        raise ParamsFileError(f"{path}: cannot read parameter file: {e.strerror}") from e
    try:
        if path.suffix.lower() == ".json":
            d = json.loads(text)
            src = {}
            for k, v in (d.get("params") or {}).items():
                src[k] = v["value"] if isinstance(v, dict) else v
            src.update(d.get("geometry") or {})
        else:
            d = tomllib.loads(text.decode())
            src = d.get("params", d)
    except (ValueError, UnicodeDecodeError, AttributeError, KeyError, TypeError) as e:
        raise ParamsFileError(f"{path}: not a valid parameter file: {e}") from e
    physical = "m_p" in src
    want = _PHYSICAL if physical else _LUMPED
    paper = PhysicalParams.paper() if physical else ModelParams.paper()
    fields, defaulted = {}, []
    for k in want:
        if k in src:
            try:
                v = src[k]
                fields[k] = [float(x) for x in v] if isinstance(v, list) else float(v)
            except (TypeError, ValueError) as e:
                raise ParamsFileError(f"{path}: parameter {k} is not a number: {src[k]!r}") from e
        else:
            fields[k] = getattr(paper, k)
            defaulted.append(k)
    needed = ("A", "B", "C", "f") if not physical else ("m_p", "m_k", "I_k", "I_pzp", "I_kzp", "f")
    missing = [k for k in needed if k in defaulted]
    if missing:
        raise ParamsFileError(f"{path}: missing parameter(s) {', '.join(missing)}")
    if physical:
        p = PhysicalParams(**fields).to_model()
        fields = {k: getattr(p, k) for k in _LUMPED}
    try:
        p = ModelParams.checked(**fields)
    except ValueError as e:
        raise ParamsFileError(f"{path}: {e}") from e
    return p, defaulted


def _sensor(args):
    from mecanum_jax.logs import Sensor

    s = Sensor.realistic() if args.noise == "realistic" else Sensor()
    over = {"ticks_per_rev": args.ticks, "velocity_std": args.velocity_noise,
            "effort_rel": args.effort_noise, "stamp_jitter": args.stamp_jitter,
            "latency": args.latency, "drop": args.drop}
    over = {k: v for k, v in over.items() if v is not None}
    for k, v in over.items():
        if (isinstance(v, float) and not math.isfinite(v)) or v < 0:
            raise ValueError(f"--{k.replace('_', '-')} must be >= 0, got {v}")
    if over.get("drop", 0) >= 1:
        raise ValueError("--drop must be < 1")
    import dataclasses

    return dataclasses.replace(s, **over)


def run_simulate(args) -> int:
    """Simulate and write one log; prints what was written."""
    import jax

    jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does
    from mecanum_jax.logs import simulate_log

    if args.params is not None:
        p, defaulted = load_params(args.params)
        if defaulted:
            print(f"{args.params}: {', '.join(defaulted)} not given: using the paper's values")
    else:
        from mecanum_jax import ModelParams

        p = ModelParams.paper()
    opts = {}
    if args.joints:
        opts["joint_names"] = args.joints
    if args.kt is not None:
        if not args.kt > 0:
            raise ValueError(f"--kt must be positive, got {args.kt}")
        opts["kt"] = args.kt
    if args.robots < 1:
        raise ValueError(f"--robots must be >= 1, got {args.robots}")
    if args.robots == 1 and "{i" not in args.out.name:
        outs = [args.out]
    else:
        from mecanum_jax.logs import batch_paths

        outs = batch_paths(args.out, args.robots)
    sensor = _sensor(args)
    for i, path in enumerate(outs):
        out, traj = simulate_log(
            path, excitation=args.excitation, duration=args.duration, rate=args.rate,
            substeps=args.substeps, model=args.model, params=p, seed=args.seed + i,
            amplitude=args.amplitude, hold=args.hold, smoothing=args.smoothing, sensor=sensor,
            encoding=args.encoding, **opts)
        print(f"wrote {out}: {len(traj.t)} samples at {args.rate:g} Hz ({args.duration:g} s), "
              f"{args.excitation} excitation, {args.model} model, {args.encoding}, noise "
              f"{args.noise}, seed {args.seed + i}")
    return 0


def run_log_info(args) -> int:
    """Print a log's summary; 0 if identification can use it, 1 if not."""
    from mecanum_jax.logs import inspect_log

    info = inspect_log(args.log, **read_options(args))
    print(info.summary())
    return 0 if info.usable else 1
