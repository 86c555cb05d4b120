"""``mecanum-jax simulate``: excite the model, integrate it and write the run as an MCAP log.

Every option is checked before anything is computed (one line naming the value and the allowed
range, exit status 2), and so is the output: an existing file is refused unless ``--overwrite``
is given, an input (``--params``) is never an output, and the file is written to a temporary
beside the target and renamed when complete (``mecanum_jax.internal.atomic_write``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import tomllib

import mecanum_jax as mj
from mecanum_jax.cli._help import MODEL, OUTPUTS, SENSOR, SIMULATION, groups
from mecanum_jax.cli._options import geometry
from mecanum_jax.cli._outputs import MAX_SEED, check_outputs, check_samples
from mecanum_jax.cli._read_flags import joint_names as _names

MAX_SAMPLES = 1e6  # samples of one log: 5000 s at 200 Hz
BYTES_PER_SAMPLE = 2.4e3  # peak memory per sample (20 s at 20 kHz: 1.24 GB, at 200 Hz: 0.30 GB)
_OPTIONAL = ("b",)  # viscous friction: zero unless the file gives it


class ParamsFileError(mj.MecanumError, ValueError):
    """A parameter file that cannot be used (names the file and the problem)."""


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


def add_parser(sub) -> None:
    """Register ``simulate``."""
    from mecanum_jax.logs import EXCITATIONS

    s = sub.add_parser(
        "simulate", help="simulate a run and write it as an MCAP log",
        description="Excite the robot, integrate the model (RK4) and write the run as a ROS 2 "
        "MCAP log (/joint_states, /odom, /tf; metadata 'robot' and 'simulation'), or as a "
        "Foxglove JSON log. The effort is sampled at the log rate and held as --hold says.")
    g = groups(s, MODEL, SIMULATION, SENSOR, OUTPUTS)
    g[MODEL].add_argument("--model", choices=tuple(mj.MODELS), default="paper", help="model simulated")
    g[MODEL].add_argument("--params", type=pathlib.Path, metavar="FILE",
                          help="parameters: TOML (A, B, C, f, R, r, sx, sy[, g] or the physical m_p, "
                          "m_k, I_k, I_pzp, I_kzp, ...), or an `identify --json` result (default: "
                          "the paper's robot)")
    g[MODEL].add_argument("--geometry", type=lambda text: (text, geometry(text)),
                          metavar="R=..,r=..,sx=..,sy=..|RESULT.json",
                          help="wheel geometry [m] of the simulated robot, or an identify / calibrate "
                          "result file (overrides --params' geometry; A, B, C, f stay as given)")
    g[MODEL].add_argument("--smoothing", type=_smoothing, default="paper", metavar="paper|sign|K",
                          help="friction sgn: 'paper' (sigmoid, sharpness 10), 'sign', or a sharpness")
    g[SIMULATION].add_argument("--excitation", choices=EXCITATIONS, default="multisine",
                               help="the torques that drive the robot")
    g[SIMULATION].add_argument("--duration", type=float, default=20.0, metavar="SECONDS",
                               help="simulated time [s]")
    g[SIMULATION].add_argument("--rate", type=float, default=200.0, metavar="HZ",
                               help="log and torque sample rate [Hz]")
    g[SIMULATION].add_argument("--substeps", type=int, default=5, metavar="N",
                               help="integrator steps per sample")
    g[SIMULATION].add_argument("--seed", type=int, default=0, metavar="N",
                               help="seeds excitation and sensor noise")
    g[SIMULATION].add_argument("--amplitude", type=float, metavar="NM",
                               help="excitation amplitude [N m] (default: the excitation's own)")
    g[SIMULATION].add_argument("--hold", choices=("zoh", "linear"), default="zoh",
                               help="how the torque acts between samples")
    g[SIMULATION].add_argument("--robots", type=int, default=1, metavar="N",
                               help="simulate N robots (seeds SEED..SEED+N-1), one file each: "
                               "FILE_<i>.mcap, or FILE may contain {i}")
    g[SENSOR].add_argument("--noise", choices=("none", "realistic"), default="none",
                           help="sensor realism preset (the flags below override it)")
    g[SENSOR].add_argument("--ticks", type=int, metavar="N", help="encoder ticks per revolution")
    g[SENSOR].add_argument("--velocity-noise", type=float, metavar="STD",
                           help="rate noise std [rad/s]")
    g[SENSOR].add_argument("--effort-noise", type=float, metavar="FRACTION",
                           help="effort noise std, fraction of RMS")
    g[SENSOR].add_argument("--stamp-jitter", type=float, metavar="SECONDS",
                           help="header.stamp jitter std [s]")
    g[SENSOR].add_argument("--latency", type=float, metavar="SECONDS", help="recorder latency [s]")
    g[SENSOR].add_argument("--drop", type=float, metavar="P", help="probability of a dropped message")
    g[OUTPUTS].add_argument("--out", type=pathlib.Path, required=True, metavar="FILE.mcap",
                            help="the log to write (required)")
    g[OUTPUTS].add_argument("--overwrite", action="store_true",
                            help="replace an existing --out file (refused otherwise)")
    g[OUTPUTS].add_argument("--encoding", choices=("cdr", "json"), default="cdr",
                            help="ROS 2 CDR messages, or Foxglove JSON")
    g[OUTPUTS].add_argument("--joints", type=_names, metavar="FL,FR,RL,RR",
                            help="wheel joint names (default: front_left_wheel_joint, ...)")
    g[OUTPUTS].add_argument("--kt", type=float, metavar="K",
                            help="log motor current tau/kt [A] instead of torque")
    s.set_defaults(func=run_simulate)


def _fields(cls) -> tuple[str, ...]:
    """The field names of a parameter class (ModelParams, PhysicalParams)."""
    return tuple(f.name for f in dataclasses.fields(cls))


def _why_missing(raw: dict, name: str) -> str:
    """Why an ``identify`` result holds no value of ``name`` (its ``reason``), as a suffix."""
    entry = (raw.get("params") or {}).get(name)
    reason = entry.get("reason") if isinstance(entry, dict) else None
    return f" (not identified by that fit: {reason})" if isinstance(reason, str) else ""


def load_params(path: pathlib.Path, what: str = "--params"):
    """ModelParams from a TOML file or an ``identify`` JSON result (missing geometry and g
    take the paper's values and are reported); ``what`` is the option messages name."""
    from mecanum_jax import ModelParams, PhysicalParams
    from mecanum_jax.internal import read_result_file

    src_raw: dict = {}
    if path.suffix.lower() == ".json":
        res = read_result_file(path, what)
        src = {**res.values, **res.geometry}
        src_raw = res.raw
    else:
        try:
            d = tomllib.loads(path.read_bytes().decode())
            src = d.get("params", d)
        except OSError as e:
            raise ParamsFileError(f"{path}: cannot read parameter file: {e.strerror}") from e
        except (ValueError, UnicodeDecodeError) as e:
            raise ParamsFileError(f"{path}: not a valid parameter file: {e}") from e
        if not isinstance(src, dict):
            raise ParamsFileError(f"{path}: not a valid parameter file: 'params' is not a table")
    physical = "m_p" in src
    want = _fields(PhysicalParams if physical else ModelParams)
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
            if k not in _OPTIONAL:
                defaulted.append(k)
    needed = ("A", "B", "C", "f") if not physical else ("m_p", "m_k", "I_k", "I_pzp", "I_kzp", "f")
    missing = [k for k in needed if k in defaulted]
    if missing:
        why = _why_missing(src_raw, missing[0])
        raise ParamsFileError(f"{path}: missing parameter(s) {', '.join(missing)}{why}")
    if physical:
        p = PhysicalParams(**fields).to_model()
        fields = {k: getattr(p, k) for k in _fields(ModelParams)}
    try:
        p = ModelParams.checked(**fields)
    except ValueError as e:
        raise ParamsFileError(f"{path}: {e}") from e
    return p, defaulted


def _sensor(args):
    from mecanum_jax.internal import check_int, check_positive, check_range
    from mecanum_jax.logs import Sensor

    s = Sensor.realistic() if args.noise == "realistic" else Sensor()
    over = {"ticks_per_rev": args.ticks, "velocity_std": args.velocity_noise,
            "effort_rel": args.effort_noise, "stamp_jitter": args.stamp_jitter,
            "latency": args.latency, "drop": args.drop}
    over = {k: v for k, v in over.items() if v is not None}
    flag = {"ticks_per_rev": "--ticks", "velocity_std": "--velocity-noise",
            "effort_rel": "--effort-noise", "stamp_jitter": "--stamp-jitter",
            "latency": "--latency", "drop": "--drop"}
    for k, v in over.items():
        if k == "ticks_per_rev":
            check_int(flag[k], v, minimum=1)
        elif k == "drop":
            check_range(flag[k], v, 0.0, 1.0, high_open=True)
        else:
            check_positive(flag[k], v, allow_zero=True)
    return dataclasses.replace(s, **over)


def check_args(args) -> list[pathlib.Path]:
    """Check every option and the output paths before computing; return the outputs.

    Raises:
        OptionError: an option outside its range (one line naming it).
        OutputError: an output that exists (without ``--overwrite``), is an input, or whose
            folder is missing or not writable.
    """
    from mecanum_jax.internal import check_int, check_positive, check_range

    check_positive("--duration", args.duration)
    check_positive("--rate", args.rate)
    check_int("--substeps", args.substeps, minimum=1, maximum=100_000)
    check_int("--robots", args.robots, minimum=1, maximum=100_000)
    check_int("--seed", args.seed, minimum=0, maximum=MAX_SEED - (args.robots - 1))
    if args.amplitude is not None:
        check_positive("--amplitude", args.amplitude)
    if args.kt is not None:
        check_positive("--kt", args.kt)
    check_samples("--rate", args.rate, args.duration * args.rate, MAX_SAMPLES, per=f"over --duration "
                  f"{args.duration:g} s", bytes_per_sample=BYTES_PER_SAMPLE)
    n = args.duration * args.rate * args.substeps
    if not n <= 1e9:
        check_range("--duration * --rate * --substeps", n, 1, 1e9)
    if args.robots == 1 and "{i" not in args.out.name:
        outs = [args.out]
    else:
        from mecanum_jax.logs import batch_paths

        outs = batch_paths(args.out, args.robots)
    inputs = [args.params] if args.params is not None else []
    if args.geometry is not None and "=" not in args.geometry[0]:
        inputs.append(args.geometry[0])  # a result file
    return check_outputs([(out, "--out") for out in outs], inputs, overwrite=args.overwrite)


def run_simulate(args) -> int:
    """Simulate and write one log per robot; prints what was written."""
    outs = check_args(args)
    sensor = _sensor(args)
    if args.params is not None:
        p, defaulted = load_params(args.params)
        if defaulted:
            print(f"{args.params}: {', '.join(defaulted)} not given: using the paper's values")
    else:
        from mecanum_jax import ModelParams

        p = ModelParams.paper()
    if args.geometry is not None:
        p = p.replace(**args.geometry[1])
    import jax

    jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does
    from mecanum_jax.logs import simulate_log

    opts = {}
    if args.joints:
        opts["joint_names"] = args.joints
    if args.kt is not None:
        opts["kt"] = args.kt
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
