"""``mecanum-jax identify LOG.mcap [LOG2.mcap ...]``: fit A, B, C and f to logs.

Parse, then load (``read_log``: NumPy, validated), then compute (``fit``: JAX), then write
(table on stdout, ``--json``, ``--plot``). Bad input raises ``ValueError`` / ``OSError`` with
a one-line message naming the file; the dispatcher in ``mecanum_jax.cli`` prints it and exits
with status 2 (``--debug`` for the traceback).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

_FMT = argparse.ArgumentDefaultsHelpFormatter
_GEOMETRY = ("R", "r", "sx", "sy")


def _assignments(text: str, allowed: tuple[str, ...], what: str) -> dict[str, float]:
    out = {}
    for part in text.split(","):
        if not part.strip():
            continue
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or key not in allowed:
            raise argparse.ArgumentTypeError(
                f"{what}: expected NAME=VALUE with NAME in {', '.join(allowed)}, got {part!r}")
        try:
            out[key] = float(val)
        except ValueError as e:
            raise argparse.ArgumentTypeError(f"{what}: {key} must be a number, got {val!r}") from e
    return out


def _geometry(text: str) -> dict[str, float]:
    g = _assignments(text, _GEOMETRY, "--geometry")
    missing = [k for k in _GEOMETRY if k not in g]
    if missing:
        raise argparse.ArgumentTypeError(f"--geometry needs R, r, sx and sy; missing {missing}")
    return g


def _fix(text: str) -> dict[str, float]:
    return _assignments(text, ("A", "B", "C", "Nf", "f", "kt"), "--fix")


def _mass(text: str):
    if text == "metadata":
        return text
    try:
        return float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"--mass must be a number [kg] or 'metadata', got {text!r}") from e


def add_parser(sub) -> None:
    """Register the ``identify`` subcommand."""
    from mecanum_jax.cli._logs import add_read_arguments

    p = sub.add_parser(
        "identify", formatter_class=_FMT,
        help="fit A, B, C and f (and nuisance parameters) to logs, with 95%% intervals",
        description="Fit the dynamics parameters of [HR2017] to one or more logs: closed-form "
                    "weighted least squares, then multiple-shooting simulation-error refinement; "
                    "prints the estimates with 95%% intervals, what the log can and cannot "
                    "identify, and whether the model fits.")
    p.add_argument("logs", nargs="+", type=pathlib.Path, metavar="LOG.mcap",
                   help="MCAP files or rosbag2 bag directories")
    p.add_argument("--model", choices=("paper", "rolling"),
                   help="model to fit (default: the one the log's metadata names, else rolling)")
    p.add_argument("--geometry", type=_geometry, metavar="R=..,r=..,sx=..,sy=..",
                   help="wheel geometry [m] (default: the log's robot metadata)")
    p.add_argument("--mass", type=_mass, metavar="KG|metadata",
                   help="known total mass m_pc [kg] (fixes A), or 'metadata' for the log's")
    p.add_argument("--fix", type=_fix, action="append", metavar="NAME=VALUE[,...]",
                   help="hold parameters at known values, e.g. C=5e-4 or kt=0.05")
    p.add_argument("--per-log", action="store_true",
                   help="fleet mode: one parameter set per log (default: one shared set)")
    p.add_argument("--bias", action="store_true", help="fit a constant effort bias per wheel")
    p.add_argument("--viscous", choices=("scalar", "wheel"), help="fit viscous friction b dphi")
    p.add_argument("--per-wheel-f", action="store_true", help="fit N f per wheel")
    p.add_argument("--delay", action="store_true",
                   help="fit a constant delay (up to one sample) between effort and motion")
    p.add_argument("--window", type=float, default=1.0, help="shooting window [s]")
    p.add_argument("--sharpness", type=float,
                   help="friction sigmoid sharpness (default: the log's, else the paper's 10)")
    p.add_argument("--method", choices=("lm", "lbfgs", "adam"), default="lm",
                   help="optimiser of the refinement")
    p.add_argument("--max-iter", type=int, default=100, help="iterations of the final stage")
    p.add_argument("--initial", choices=("regression", "given"), default="regression",
                   help="start from the closed-form estimate or from the paper's robot")
    p.add_argument("--json", type=pathlib.Path, metavar="OUT.json", help="write the result here")
    p.add_argument("--plot", type=pathlib.Path, metavar="OUT.png",
                   help="figure of measured vs simulated wheel rates and residuals")
    p.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    p.add_argument("--split", action="store_true",
                   help="a log with gaps longer than --max-gap is fitted as its gap-free segments "
                        "(one shared parameter set) instead of being refused")
    add_read_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Read the logs, fit, print the table, write the JSON and figure. Returns 0."""
    import jax

    from mecanum_jax.logs import read_log, read_log_segments

    jax.config.update("jax_enable_x64", True)  # a command, not the library: fit in float64
    from identification import choose_model, fit

    if args.max_iter < 1:
        raise ValueError(f"--max-iter must be >= 1, got {args.max_iter}")
    if args.effort == "current" and args.kt is not None:
        # read the raw current; --kt is then the starting value of the fitted torque constant
        opts_kt = None
    else:
        opts_kt = args.kt
    from mecanum_jax.cli._logs import read_options

    opts = read_options(args)
    opts["kt"] = opts_kt
    logs = []
    for path in args.logs:
        segs = read_log_segments(path, **opts) if args.split else [read_log(path, **opts)]
        for lg in segs:
            lg.warnings = [w for w in lg.warnings if "pass kt to convert" not in w]
            logs.append(lg)
    if args.split and args.per_log:
        raise ValueError("--split and --per-log together would fit each segment on its own; "
                         "use one of them")
    fix = {}
    for d in args.fix or []:
        fix.update(d)
    init = {"kt": args.kt} if (args.effort == "current" and args.kt is not None) else None
    model, reason = choose_model(logs, args.model)
    print(f"model: {model} ({reason})")
    result = fit(
        logs, model=args.model, geometry=args.geometry, mass=args.mass, fix=fix or None,
        init=init, initial=args.initial, window=args.window, sharpness=args.sharpness,
        bias=args.bias, viscous=args.viscous, per_wheel_f=args.per_wheel_f, delay=args.delay,
        per_log=args.per_log, method=args.method, max_iter=args.max_iter,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    results = result if isinstance(result, list) else [result]
    for i, r in enumerate(results):
        if len(results) > 1:
            print(f"\n== {r.fit['logs'][0]} ==")
        print(r.summary().split("\n", 1)[1] if i == 0 or len(results) > 1 else r.summary())
    if args.json:
        if len(results) == 1:
            text = results[0].to_json()
        else:
            import json

            text = json.dumps({"fleet": [r.to_dict() for r in results]}, indent=2, allow_nan=False)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
        print(f"wrote {args.json}")
    if args.plot:
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        if len(results) == 1:
            results[0].plot(args.plot)
            print(f"wrote {args.plot}")
        else:
            for i, r in enumerate(results):
                out = args.plot.with_name(f"{args.plot.stem}_{i}{args.plot.suffix}")
                r.plot(out)
                print(f"wrote {out}")
    return 0
