"""``mecanum-jax montecarlo``: a Monte Carlo study of many robots tracking a reference path.

Examples:
    ```sh
    mecanum-jax montecarlo --robots 100000 --duration 10 --dt 1e-3 \\
        --spread A=5%,B=10%,C=10%,f=30% --plant-model rolling --controller-model paper --out mc/
    ```

writes ``mc/robots.npz`` (per-robot parameters, outcomes, status), ``mc/paths.npz``,
``mc/summary.json`` (quantiles with bootstrap errors), ``mc/chunks/`` (resumable) and, with
matplotlib installed, ``mc/histograms.png`` and ``mc/paths.png``; prints a summary table.
Every file is written atomically; the output folder is checked before anything is computed: a
folder of the same study is resumed, one of another study refused, and result files in a
folder that holds no study are replaced only with ``--overwrite`` (``mecanum_jax.cli._outputs``).
"""

from __future__ import annotations

import math
import os
import pathlib
import sys
import warnings

from mecanum_jax import MODELS, OptionError
from mecanum_jax.cli._help import MODEL, OUTPUTS, STUDY, groups
from mecanum_jax.cli._options import geometry
from mecanum_jax.cli._outputs import MAX_SEED, add_overwrite

_CONTROLLERS = ("computed-torque", "feedforward")
_PATHS = ("line", "circle", "eight")
_SPREAD = "A=5%,B=10%,C=10%,f=30%"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo study: many robots with spread parameters tracking a path",
        description="Draw per-robot parameters (log-normal spreads, or a fit's covariance), run "
        "them in chunks on all JAX devices with a computed-torque controller (3.28) built on the "
        "nominal model, and summarise the tracking errors. Rerunning with the same settings "
        "resumes an interrupted study.",
    )
    g = groups(p, MODEL, STUDY, OUTPUTS)
    g[MODEL].add_argument("--spread", default=None, metavar="NAME=PCT,...",
                          help="relative standard deviations of log-normal draws (default: "
                          + _SPREAD.replace("%", "%%") + ")")
    g[MODEL].add_argument("--from-fit", metavar="FIT.json", default=None,
                          help="draw from an `identify` fit and its covariance instead of --spread "
                               "(not both)")
    g[MODEL].add_argument("--geometry", type=geometry, default=None, metavar="R=..,r=..,sx=..,sy=..|FILE",
                          help="nominal geometry [m], or an identify / calibrate result file "
                               "(default: the paper's)")
    g[MODEL].add_argument("--plant-model", choices=tuple(MODELS), default="paper",
                          help="model the robots follow")
    g[MODEL].add_argument("--controller-model", choices=tuple(MODELS), default="paper",
                          help="model the controller is built on")
    g[STUDY].add_argument("--robots", type=int, default=10_000, metavar="N", help="number of robots")
    g[STUDY].add_argument("--duration", type=float, default=10.0, metavar="SECONDS",
                          help="simulated time [s]")
    g[STUDY].add_argument("--dt", type=float, default=1e-3, metavar="SECONDS", help="RK4 step [s]")
    g[STUDY].add_argument("--controller", choices=_CONTROLLERS, default="computed-torque",
                          help="closed loop, or open-loop feed-forward torques of the nominal model")
    g[STUDY].add_argument("--path", choices=_PATHS, default="line",
                          help="reference: the Section 5 line, a circle or a figure eight")
    g[STUDY].add_argument("--turn", type=float, default=0.0, metavar="RAD/RAD",
                          help="platform turn per radian of path (circle, eight)")
    g[STUDY].add_argument("--size", type=float, default=1.0, metavar="M",
                          help="radius / size of circle or eight [m]")
    g[STUDY].add_argument("--tau-max", type=float, default=math.inf, metavar="NM",
                          help="motor torque limit [N m] (inf: none)")
    g[STUDY].add_argument("--kp", type=float, default=5.0, metavar="1/S", help="pose-error gain [1/s]")
    g[STUDY].add_argument("--kd", type=float, default=50.0, metavar="1/S",
                          help="wheel-rate error gain [1/s]")
    g[STUDY].add_argument("--precision", choices=("float32", "float64"), default="float32",
                          help="floating-point type of the rollouts")
    g[STUDY].add_argument("--cpu-devices", type=int, default=None, metavar="N",
                          help="on CPU, split the host into this many JAX devices (default: one per "
                               "core, unless XLA_FLAGS sets --xla_force_host_platform_device_count)")
    g[STUDY].add_argument("--seed", type=int, default=0, metavar="N", help="0 .. 2**32 - 1")
    g[STUDY].add_argument("--chunk-size", type=int, default=10_000, metavar="N", help="robots per chunk")
    g[OUTPUTS].add_argument("--out", required=True, metavar="DIR", help="output directory (required)")
    g[OUTPUTS].add_argument("--n-paths", type=int, default=50, metavar="N",
                            help="robots whose paths are kept")
    g[OUTPUTS].add_argument("--no-plots", action="store_true", help="skip the figures")
    add_overwrite(g[OUTPUTS], "result files in an --out folder that holds no study")
    g[OUTPUTS].add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _check(args) -> None:
    """The options argparse cannot check alone, and the outputs, before anything is computed."""
    from mecanum_jax import OptionError
    from mecanum_jax.internal import check_int, check_output, check_positive, check_range

    for name in ("duration", "dt", "size"):
        check_positive(f"--{name}", getattr(args, name))
    check_range("--turn", args.turn)
    check_range("--kp", args.kp, 0.0)
    check_range("--kd", args.kd, 0.0)
    if not args.tau_max > 0:  # inf: no limit
        raise OptionError("--tau-max", args.tau_max, "must be > 0 (inf: no limit)")
    check_int("--robots", args.robots, 1)
    check_int("--chunk-size", args.chunk_size, 1)
    check_int("--n-paths", args.n_paths, 0)
    check_int("--seed", args.seed, 0, MAX_SEED)
    if args.cpu_devices is not None:
        check_int("--cpu-devices", args.cpu_devices, 1)
    if args.duration < args.dt:
        raise OptionError("--duration", args.duration, f"must be at least one step (--dt {args.dt})")
    if args.from_fit is not None:
        if args.spread is not None:
            raise OptionError("--spread", args.spread, "cannot be combined with --from-fit, which draws "
                              "from the fit's covariance: drop one of them")
        if not os.path.isfile(args.from_fit):
            raise OptionError("--from-fit", args.from_fit, "no such file")
    check_output(args.out, inputs=[args.from_fit] if args.from_fit else [], what="--out", directory=True)
    _check_results(args.out, RESULTS[:3] if args.no_plots else RESULTS, args.overwrite)


RESULTS = ("robots.npz", "paths.npz", "summary.json", "histograms.png", "paths.png")  # what a study writes


def _check_results(out: str, names: tuple[str, ...], overwrite: bool) -> None:
    """A folder without a study (no ``study.json``) whose result files would be replaced is
    refused without ``--overwrite``; a study's own folder is resumed (same settings) or refused
    (other settings, by the study itself)."""
    from mecanum_jax.cli._outputs import check_outputs

    folder = pathlib.Path(out)
    if not folder.is_dir() or (folder / "study.json").exists():
        check_outputs([(folder / name, "--out") for name in names if (folder / name).exists()],
                      overwrite=True)  # not devices or folders, whatever the study
        return
    check_outputs([(folder / name, f"--out {name}") for name in names], overwrite=overwrite)


def _cpu_devices(n: int | None) -> None:
    """One JAX CPU device per core, so that the robots are split over all cores (two host devices
    ran rollouts 1.6-2x faster than one on a 2-core machine, benchmarks/RESULTS.md). Only takes
    effect before JAX starts its backends; the CLI is an application, the library never does this.
    Accelerators are unaffected (JAX still picks the GPU)."""
    import jax

    explicit = n is not None
    if not explicit:
        if "xla_force_host_platform_device_count" in os.environ.get("XLA_FLAGS", ""):
            return
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    try:
        jax.config.update("jax_num_cpu_devices", int(n))
    except RuntimeError:  # JAX already running (the CLI called from a program)
        if explicit:
            print(f"mecanum-jax montecarlo: warning: --cpu-devices {n} ignored: JAX has already "
                  "started its devices in this process", file=sys.stderr)


def _has_avx512() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return any(line.startswith("flags") and " avx512f" in line for line in f)
    except OSError:  # not Linux: keep XLA's default
        return False


def _vector_width() -> None:
    """512-bit vectors on a CPU with AVX-512, where XLA:CPU prefers 256: the rollouts ran
    1.25-1.4x (open loop) and 1.4-1.7x (closed loop) faster with them on a 2-core AMD EPYC
    (benchmarks/RESULTS.md). An ``xla_cpu_prefer_vector_width`` in ``XLA_FLAGS`` is kept; XLA
    reads the flags when it starts its CPU backend, so this too only takes effect before that."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_prefer_vector_width" not in flags and _has_avx512():
        os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_prefer_vector_width=512".strip()


def run(args) -> int:
    _check(args)
    _cpu_devices(args.cpu_devices)
    _vector_width()
    import jax

    if args.precision == "float64":
        jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does
    import jax.numpy as jnp

    from mecanum_jax import ModelParams
    from mecanum_jax.montecarlo import (
        REFERENCES,
        ComputedTorque,
        FitSampler,
        Plant,
        SavePaths,
        StudyWarning,
        parse_spread,
        run_study,
    )

    nominal = ModelParams.paper()
    if args.geometry is not None:
        if args.from_fit:
            raise OptionError("--geometry", "given with --from-fit",
                              "the fit carries the geometry it was made with: drop --geometry")
        nominal = nominal.replace(**args.geometry)
    if args.from_fit:
        sampler = FitSampler.from_json(args.from_fit, nominal)
    else:
        sampler = parse_spread(_SPREAD if args.spread is None else args.spread, nominal)
    cls = REFERENCES[args.path]
    if args.path == "line":
        reference = cls()
    elif args.path == "circle":
        reference = cls(radius=args.size, turn=args.turn)
    else:
        reference = cls(size=args.size, turn=args.turn)
    dtype = jnp.float64 if args.precision == "float64" else jnp.float32
    controller = ComputedTorque(None, reference, kp=args.kp, kd=args.kd, tau_max=args.tau_max,
                                model=args.controller_model, feedback=args.controller == "computed-torque")
    with warnings.catch_warnings():
        warnings.simplefilter("always", StudyWarning)
        warnings.showwarning = _one_line
        res = run_study(
            args.robots, sampler, duration=args.duration, dt=args.dt, seed=args.seed,
            reference=reference, controller=controller, plant=Plant(model=args.plant_model),
            dtype=dtype, chunk_size=args.chunk_size, save=SavePaths(n=args.n_paths), out=args.out,
            progress=False if args.no_progress else None,
        )
    print(f"{args.robots} robots, {args.duration} s at dt={args.dt} s ({args.precision}), "
          f"plant {args.plant_model}, controller {args.controller} ({args.controller_model} model), "
          f"path {args.path}, devices: {len(jax.devices())} x {jax.devices()[0].platform}")
    print(format_table(res.summary))
    if not args.no_plots:
        try:
            written = plot_study(res, args.out)
        except ImportError:
            print("matplotlib not installed: no figures (pip install 'mecanum-jax[plot]')")
        else:
            print("figures: " + ", ".join(written))
    print(f"results: {os.path.join(args.out, 'robots.npz')}, summary.json, paths.npz")
    return 0


_UNITS = {"path_deviation": "m", "final_position_error": "m", "final_heading_error": "rad",
          "heading_deviation": "rad", "peak_torque": "N m", "peak_wheel_rate": "rad/s"}


def _one_line(message, category, filename, lineno, file=None, line=None):
    print(f"mecanum-jax montecarlo: warning: {message}", file=sys.stderr)


def format_table(summary: dict) -> str:
    """Quantiles (with bootstrap standard errors) of each outcome, one row per outcome, the
    number of robots per status in each row, and under the table which robots were left out.
    A study with no robot to summarise gives one line instead."""
    from mecanum_jax.montecarlo import no_valid_robot

    counts = ", ".join(f"{k}: {v}" for k, v in summary["status_counts"].items())
    empty = no_valid_robot(summary)
    if empty:
        return empty
    rows = [n for n in summary if n not in ("status_counts", "excluded")]
    statuses = sorted({k for n in rows for k in summary[n].get("n_by_status", {})})
    head = f"{'outcome':<26}{'n':>8}" + "".join(f"{k:>13}" for k in statuses) + f"{'mean':>11}" + "".join(
        f"{q:>22}" for q in ("q05", "q50", "q95", "q99"))
    lines = [head]
    for name in rows:
        s = summary[name]
        label = f"{name} [{_UNITS.get(name, '-')}]"
        row = f"{label:<26}{s['n']:>8}" + "".join(f"{s['n_by_status'].get(k, 0):>13}" for k in statuses)
        row += f"{s['mean']:>11.3e}"
        for q in ("q05", "q50", "q95", "q99"):
            v, e = s[q]
            row += f"{f'{v:.3e} +- {e:.1e}':>22}"
        lines.append(row)
    lines.append(f"status: {counts}")
    excluded = summary.get("excluded") or {}
    if excluded:
        lines.append("left out of the statistics: " + ", ".join(f"{k}: {v}" for k, v in excluded.items())
                     + " (a diverged or invalid draw has no meaningful outcome)")
    else:
        lines.append("statistics over every robot (a status is a flag: torque-limited robots are counted)")
    return "\n".join(lines)


def plot_study(res, out: str) -> list[str]:
    """Histograms of the outcomes and a spaghetti plot of the saved paths; returns the files
    (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from mecanum_jax.internal import atomic_write
    from mecanum_jax.montecarlo import DIVERGED, INVALID

    names = [n for n in res.summary if n not in ("status_counts", "excluded")]
    used = ~np.isin(res.robots["status"], (DIVERGED, INVALID))
    cols = 3
    fig, axes = plt.subplots(math.ceil(len(names) / cols), cols, figsize=(3 * cols, 2.4 * math.ceil(len(names) / cols)),
                             squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        x = res.robots[name][used]
        ax.hist(x[np.isfinite(x)], bins=60)
        ax.set_title(f"{name} [{_UNITS.get(name, '-')}]", fontsize=10)
        ax.xaxis.set_major_locator(plt.MaxNLocator(4))  # narrow spreads: keep tick labels apart
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3), useMathText=True)  # 1e-5: a x10^-5
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    files = [os.path.join(out, "histograms.png")]
    with atomic_write(files[0]) as fh:
        fig.savefig(fh, format="png", dpi=147)  # 1320 px wide; text legible at 700 px
    plt.close(fig)
    if res.paths.size:
        # the paths, and each robot's distance from the robots' mean path: in closed loop the
        # paths lie within a millimetre of each other, one line at the scale of the path
        fig, (ax, dev) = plt.subplots(1, 2, figsize=(9, 4), layout="constrained")
        xy = res.paths[..., :2]
        gap = 1e3 * np.linalg.norm(xy - xy.mean(axis=1, keepdims=True), axis=-1)  # [mm]
        t = res.t_paths if len(res.t_paths) == len(xy) else np.arange(len(xy))
        for j in range(res.paths.shape[1]):
            ax.plot(xy[:, j, 0], xy[:, j, 1], lw=0.6, alpha=0.6)
            dev.plot(t, gap[:, j], lw=0.6, alpha=0.7)
        ax.set_xlabel("x_S [m]")
        ax.set_ylabel("y_S [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"paths of {res.paths.shape[1]} robots")
        dev.set_xlabel("t [s]" if len(res.t_paths) == len(xy) else "saved instant")
        dev.set_ylabel("distance [mm]")
        dev.set_title("each robot's distance from their mean path")
        files.append(os.path.join(out, "paths.png"))
        with atomic_write(files[1]) as fh:
            fig.savefig(fh, format="png", dpi=110)  # 990 px wide
        plt.close(fig)
    return files
