"""``mecanum-jax identify LOG.mcap [LOG2.mcap ...]``: fit A, B, C and f to logs.

Parse (every number checked: one line naming the value and the allowed range), check the
outputs (``--json``, ``--plot``: not an input, a regular file, an existing one only with
``--overwrite``, folder writable; ``mecanum_jax.cli._outputs``) before anything is read, then
load (``read_log``), compute (``identification.fit``), and write (table on stdout, the JSON and
the figure atomically: a full disk or Ctrl-C leaves an earlier file as it was). A user error is
a ``MecanumError`` (or ``OSError``) with a one-line message; the dispatcher in
``mecanum_jax.cli`` prints it and exits with status 2 (``--debug`` for the traceback).

One meaning per option: ``--kt K`` is the read conversion (effort in A x K = torque: the
torque constant is known, and held as ``fix["kt"]``, not fitted); ``--kt-start K`` is the
starting value of a fitted torque constant. Options that contradict each other are refused, naming the one to drop.
"""

from __future__ import annotations

import argparse
import functools
import pathlib
import sys

from mecanum_jax import MODELS
from mecanum_jax.cli._assumed import add_arguments as add_assumed
from mecanum_jax.cli._assumed import assumption_std, geometry_arg
from mecanum_jax.cli._help import FIT, MODEL, OUTPUTS, VALIDATION, groups
from mecanum_jax.cli._options import assignments, number
from mecanum_jax.cli._outputs import add_overwrite, check_outputs

_FIGURES = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "tif", "tiff", "webp")  # matplotlib writes these


def _fix(text: str) -> dict[str, float]:
    from identification import FIXABLE  # lazy: no JAX, no NumPy

    out = assignments(text, FIXABLE, "--fix")
    bad = [k for k, v in out.items() if not v > 0]
    if bad:
        raise argparse.ArgumentTypeError(f"--fix {bad[0]}: {out[bad[0]]!r} must be > 0")
    return out


def _number_or(word: str, what: str, unit: str = ""):
    """A parser of a number > 0 or the keyword ``word`` (``--mass 3.2`` or ``--mass metadata``)."""

    def parse(text: str):
        if text == word:
            return text
        try:
            return number(text, what, positive=True)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"{what} must be a number{unit} > 0 or {word!r}, "
                                             f"got {text!r}") from None

    return parse


def _positive(what: str):
    def parse(text: str) -> float:
        return number(text, what, positive=True)

    return parse


def _max_iter(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--max-iter: {text!r} must be an integer >= 1")
    return n


class _Deprecated(argparse.Action):
    """A deprecated alias: stores into the new option's ``dest`` and says so on stderr."""

    def __init__(self, *args, new: str, **kwargs):
        self.new = new
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: ARG002
        print(f"mecanum-jax identify: {option_string} is deprecated; use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_parser(sub) -> None:
    """Register the ``identify`` subcommand."""
    from identification import INITIALS, METHODS, VISCOUS  # lazy: no JAX, no NumPy
    from mecanum_jax.cli._logs import add_read_arguments

    p = sub.add_parser(
        "identify",
        help="fit A, B, C and f (and nuisance parameters) to logs, with 95%% intervals",
        description="Fit the dynamics parameters of [HR2017] to one or more logs: closed-form "
                    "weighted least squares, then multiple-shooting simulation-error refinement; "
                    "prints the estimates with 95% intervals, what the log can and cannot "
                    "identify, and whether the model fits.")
    p.add_argument("logs", nargs="+", type=pathlib.Path, metavar="LOG.mcap",
                   help="MCAP files or rosbag2 bag directories (anywhere on the line)")
    g = groups(p, MODEL, FIT, VALIDATION, OUTPUTS)
    g[MODEL].add_argument("--model", choices=tuple(MODELS),
                          help="model to fit (default: the one the log's metadata names, else rolling)")
    g[MODEL].add_argument("--geometry", type=geometry_arg, metavar="R=..,r=..,sx=..,sy=..|RESULT.json",
                          help="wheel geometry [m], or an identify/calibrate result file (default: "
                               "the log's robot metadata)")
    g[MODEL].add_argument("--mass", type=_number_or("metadata", "--mass", " [kg]"), metavar="KG|metadata",
                          help="known total mass m_pc [kg] (fixes A), or 'metadata' for the log's; "
                               "not with --fix A=")
    g[MODEL].add_argument("--fix", type=_fix, action="append", metavar="NAME=VALUE[,...]",
                          help="hold parameters at known values, e.g. C=5e-4 or kt=0.05")
    g[MODEL].add_argument("--kt-start", type=_positive("--kt-start"), metavar="K",
                          help="starting value of the fitted torque constant [N m/A] (current logs; "
                               "--kt instead converts the current with a known K)")
    add_assumed(g[MODEL])
    g[MODEL].add_argument("--bias", action="store_true", help="fit a constant effort bias per wheel")
    g[MODEL].add_argument("--viscous", choices=VISCOUS, help="fit viscous friction b dphi")
    g[MODEL].add_argument("--per-wheel-f", action="store_true", help="fit N f per wheel")
    g[MODEL].add_argument("--per-wheel-gain", action="store_true",
                          help="fit a relative effort gain per wheel (a weak drive; the four multiply to 1)")
    g[MODEL].add_argument("--delay", action="store_true",
                          help="fit a constant delay (up to one sample) between effort and motion")
    g[MODEL].add_argument("--smoothing", type=_number_or("paper", "--smoothing"), metavar="paper|K",
                          help="friction sigmoid sharpness fitted (default: the log's, else the paper's 10)")
    g[MODEL].add_argument("--sharpness", type=_number_or("paper", "--sharpness"), dest="smoothing",
                          action=_Deprecated, metavar="paper|K", new="--smoothing",
                          help="deprecated alias of --smoothing")
    g[FIT].add_argument("--structure", choices=("off", "report", "auto"), default="report",
                        help="where the model misfits or fails its residual tests, fit the extensions it "
                             "may lack (--viscous, --delay, --bias, --per-wheel-f, --per-wheel-gain, the other "
                             "--model, a sharper --smoothing) and print the table and the flag that explains it; "
                             "auto also adopts that fit; off: no search")
    g[FIT].add_argument("--per-log", action="store_true",
                        help="fleet mode: one parameter set per log (default: one shared set)")
    g[FIT].add_argument("--split", action="store_true",
                        help="a log with gaps longer than --max-gap is fitted as its gap-free segments "
                             "(one shared parameter set) instead of being refused")
    g[FIT].add_argument("--window", type=_positive("--window"), default=1.0, metavar="SECONDS",
                        help="shooting window [s]")
    g[FIT].add_argument("--method", choices=METHODS, default=METHODS[0],
                        help="optimiser of the refinement")
    g[FIT].add_argument("--max-iter", type=_max_iter, default=100, metavar="N",
                        help="iterations of the final stage")
    g[FIT].add_argument("--initial", choices=INITIALS, default=INITIALS[0],
                        help="start from the closed-form estimate or from the paper's robot")
    g[VALIDATION].add_argument("--validate", nargs="+", action="extend", type=pathlib.Path, default=[], metavar="LOG",
                               help="held-out logs (not fitted) to validate on: simulation error of the "
                                    "wheel rates and body velocities in 1 s and 5 s windows restarted from "
                                    "the measured state and in a free run, nominal beside identified; the "
                                    "list ends at the next option or --; repeated, the lists add up")
    g[VALIDATION].add_argument("--from-fit", type=pathlib.Path, metavar="FIT.json",
                               help="with --validate: an earlier identify result to compare against "
                                    "instead of the nominal robot")
    g[OUTPUTS].add_argument("--json", type=pathlib.Path, metavar="OUT.json", help="write the result here")
    g[OUTPUTS].add_argument("--plot", type=pathlib.Path, metavar="OUT.png",
                            help="figure of measured vs simulated wheel rates and residuals (and the "
                                 "validation, with --validate)")
    add_overwrite(g[OUTPUTS], "existing --json and --plot files")
    g[OUTPUTS].add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    add_read_arguments(p)
    p.set_defaults(func=run)


def _known(args) -> tuple[dict[str, float], dict[str, float] | None]:
    """``fix`` and ``init`` of the fit from the options, contradictions refused."""
    from mecanum_jax import OptionError
    from mecanum_jax.internal import check_positive

    fix: dict[str, float] = {}
    for d in args.fix or []:
        for k, v in d.items():
            if k in fix and fix[k] != v:
                raise OptionError("--fix", k, f"is given twice ({fix[k]:g} and {v:g}): keep one")
            fix[k] = v
    if args.kt is not None:
        check_positive("--kt", args.kt)
        if args.effort in ("torque", "absent"):
            raise OptionError("--kt", args.kt, f"converts a motor current, but --effort is "
                              f"{args.effort}: drop --kt")
    if args.mass is not None and "A" in fix:
        raise OptionError("--mass", args.mass, "and --fix A= both set A: drop one of them")
    for opt, val in (("--kt", args.kt), ("--kt-start", args.kt_start)):
        if val is not None and "kt" in fix:
            raise OptionError(opt, val, "and --fix kt= both give the torque constant: drop one")
    if args.kt is not None and args.kt_start is not None:
        raise OptionError("--kt-start", args.kt_start, "starts a fitted torque constant, but --kt "
                          "says it is known: drop one of them")
    return fix, ({"kt": args.kt_start} if args.kt_start is not None else None)


def _current(logs, args, fix: dict[str, float]) -> None:
    """A known ``--kt`` converts the current (held as ``fix["kt"]``: torque = kt x current);
    ``--kt-start`` needs a current to fit a torque constant to."""
    from mecanum_jax import OptionError

    current = [lg.effort_kind == "current" for lg in logs]
    if args.kt is not None:
        if not all(current):
            bad = next(lg.source for lg, c in zip(logs, current, strict=True) if not c)
            raise OptionError("--kt", args.kt, f"converts a motor current, but {bad}'s effort is "
                              "a torque: drop --kt")
        fix["kt"] = args.kt
    if args.kt_start is not None and not any(current):
        raise OptionError("--kt-start", args.kt_start, "starts a fitted torque constant, but the "
                          "logs' effort is a torque: drop --kt-start")


def _outputs(args) -> list[pathlib.Path]:
    """Check --json and --plot (and the per-log figures) before anything is read."""
    from mecanum_jax import OptionError

    inputs = list(args.logs) + list(args.validate) + ([args.from_fit] if args.from_fit else [])
    per_log = args.per_log and len(args.logs) > 1  # then --plot names FILE_<i>.png, not itself
    check_outputs([(args.json, "--json"), (None if per_log else args.plot, "--plot")], inputs,
                  overwrite=args.overwrite)
    plots = []
    if args.plot is not None:
        suffix = args.plot.suffix.lstrip(".").lower()
        if suffix and suffix not in _FIGURES:
            raise OptionError("--plot", str(args.plot), "must end in one of " +
                              ", ".join("." + f for f in _FIGURES) + " (or have no suffix: PNG)")
        plots = [args.plot]
        if per_log:
            plots = [args.plot.with_name(f"{args.plot.stem}_{i}{args.plot.suffix}")
                     for i in range(len(args.logs))]
            check_outputs([(args.json, "--json")] + [(q, "--plot") for q in plots], inputs,
                          overwrite=args.overwrite)
    return plots


def run(args) -> int:
    """Read the logs, fit, print the table, write the JSON and figure. Returns 0."""
    import jax

    from mecanum_jax import OptionError
    from mecanum_jax.internal import write_text
    from mecanum_jax.logs import read_log, read_log_segments

    jax.config.update("jax_enable_x64", True)  # a command, not the library: fit in float64
    from identification import FitOptions, choose_model, fit
    from mecanum_jax.cli._logs import read_options

    if args.split and args.per_log:
        raise OptionError("--split", True, "and --per-log together would fit each segment on its "
                          "own: drop one of them")
    if args.validate and args.per_log:
        raise OptionError("--validate", " ".join(map(str, args.validate)), "validates one shared "
                          "fit: with --per-log, fit and validate each robot on its own")
    if args.from_fit is not None and not args.validate:
        raise OptionError("--from-fit", str(args.from_fit), "is the baseline of --validate: give "
                          "held-out logs with --validate")
    fix, init = _known(args)
    plots = _outputs(args)
    baseline = _baseline(args.from_fit) if args.from_fit is not None else None
    opts = FitOptions(initial=args.initial, window=args.window, smoothing=args.smoothing,
                      bias=args.bias, viscous=args.viscous,
                      per_wheel_f=args.per_wheel_f, per_wheel_gain=args.per_wheel_gain, delay=args.delay,
                      per_log=args.per_log,
                      method=args.method, max_iter=args.max_iter, assumption_std=assumption_std(args),
                      progress=not args.no_progress and sys.stderr.isatty()).checked()
    ropts = {**read_options(args), "kt": None}  # a known --kt is applied as fix["kt"]
    def read(paths):
        out = []
        for path in paths:
            for lg in read_log_segments(path, **ropts) if args.split else [read_log(path, **ropts)]:
                # the fit turns the current into torque (a fitted or a known --kt)
                lg.warnings = [w for w in lg.warnings if "pass kt to convert" not in w]
                out.append(lg)
        return out

    logs = read(args.logs)
    held_out = read(args.validate)
    _current(logs, args, fix)
    if held_out:
        from identification import check_held_out

        check_held_out(held_out, logs, geometry=args.geometry, mass=args.mass)
    model, reason = choose_model(logs, args.model)
    print(f"model: {model} ({reason})")
    result = fit(logs, opts, model=args.model, geometry=args.geometry, mass=args.mass,
                 fix=fix or None, init=init)
    results = result if isinstance(result, list) else [result]
    fitted = list(results)
    if args.structure != "off":  # the extensions the model may lack, where it misfits
        from identification import structure_search

        groups_ = [[lg] for lg in logs] if args.per_log else [logs]
        results = [structure_search(lgs, r, opts, mode=args.structure, geometry=args.geometry,
                                    mass=args.mass, fix=fix or None).result
                   for lgs, r in zip(groups_, results, strict=True)]
    if held_out:
        for lg in held_out:
            for w in lg.warnings:
                print(f"{lg.source}: warning: {w}")
        label = f"--from-fit {args.from_fit}" if args.from_fit is not None else None
        results[0].validate(held_out, baseline=baseline, baseline_label=label)
    for i, r in enumerate(results):
        if len(results) > 1:
            print(f"\n== {r.fit['logs'][0]} ==")
        adopted = r is not fitted[i]  # --structure auto: say which model the adopted fit is of
        print(r.summary().split("\n", 1)[1] if (i == 0 or len(results) > 1) and not adopted else r.summary())
    if args.json:
        if len(results) == 1:
            text = results[0].to_json()
        else:
            import json

            text = json.dumps({"fleet": [r.to_dict() for r in results]}, indent=2, allow_nan=False)
        _write(args.json, lambda: write_text(args.json, text + "\n"))
    for r, out in zip(results, plots, strict=False):
        _write(out, functools.partial(r.plot, out))
    return 0


def _baseline(path: pathlib.Path) -> dict[str, float]:
    """The parameter values of an earlier ``identify`` result (``--from-fit``)."""
    from identification import FRICTION
    from mecanum_jax import OptionError
    from mecanum_jax.internal import read_result_file

    res = read_result_file(path, "--from-fit")
    if res.kind != "fit":
        raise OptionError("--from-fit", str(path), f"is a {res.kind} result, not an identify fit")
    missing = [k for k in ("A", "B", "C") if k not in res.values]
    if missing or any(t.field not in res.values and t.key not in res.values for t in FRICTION):
        raise OptionError("--from-fit", str(path), "lacks the values of "
                          + ", ".join(missing + [t.field for t in FRICTION if t.field not in res.values]))
    return dict(res.values)


def _write(path: pathlib.Path, write) -> None:
    """Run ``write`` (atomic: an earlier file stays as it was on failure), naming ``path`` in
    the error of a failed write (a full disk, a file-size limit)."""
    from mecanum_jax import OutputError

    try:
        write()
    except OSError as e:
        if isinstance(e, OutputError):
            raise
        raise OutputError(path, f"cannot be written ({e.strerror or e}); an earlier file there "
                          "is left as it was") from None
    print(f"wrote {path}")
