"""``mecanum-jax montecarlo``: a Monte Carlo study of many robots tracking a reference path.

Example::

    mecanum-jax montecarlo --robots 100000 --duration 10 --dt 1e-3 \\
        --spread A=5%,B=10%,C=10%,f=30% --plant-model rolling --controller-model paper --out mc/

writes ``mc/robots.npz`` (per-robot parameters, outcomes, status), ``mc/paths.npz``,
``mc/summary.json`` (quantiles with bootstrap errors), ``mc/chunks/`` (resumable) and, with
matplotlib installed, ``mc/histograms.png`` and ``mc/paths.png``; prints a summary table.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

_CONTROLLERS = ("computed-torque", "feedforward")
_PATHS = ("line", "circle", "eight")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo study: many robots with spread parameters tracking a path",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Draw per-robot parameters (log-normal spreads, or a fit's covariance), run "
        "them in chunks on all JAX devices with a computed-torque controller (3.28) built on the "
        "nominal model, and summarise the tracking errors. Rerunning with the same settings "
        "resumes an interrupted study.",
    )
    p.add_argument("--robots", type=int, default=10_000, help="number of robots")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s]")
    p.add_argument("--spread", default="A=5%,B=10%,C=10%,f=30%",
                   help="relative standard deviations of log-normal draws, NAME=PCT%%,...")
    p.add_argument("--from-fit", metavar="FIT.json", default=None,
                   help="draw from an `identify` fit and its covariance instead of --spread")
    p.add_argument("--controller", choices=_CONTROLLERS, default="computed-torque",
                   help="closed loop, or open-loop feed-forward torques of the nominal model")
    p.add_argument("--plant-model", choices=("paper", "rolling"), default="paper")
    p.add_argument("--controller-model", choices=("paper", "rolling"), default="paper")
    p.add_argument("--path", choices=_PATHS, default="line",
                   help="reference: the Section 5 line, a circle or a figure eight")
    p.add_argument("--turn", type=float, default=0.0,
                   help="platform turn per radian of path (circle, eight)")
    p.add_argument("--size", type=float, default=1.0, help="radius / size of circle or eight [m]")
    p.add_argument("--tau-max", type=float, default=math.inf, help="motor torque limit [N m]")
    p.add_argument("--kp", type=float, default=5.0, help="pose-error gain [1/s]")
    p.add_argument("--kd", type=float, default=50.0, help="wheel-rate error gain [1/s]")
    p.add_argument("--precision", choices=("float32", "float64"), default="float32")
    p.add_argument("--cpu-devices", type=int, default=None,
                   help="on CPU, split the host into this many JAX devices (default: one per core, "
                        "unless XLA_FLAGS sets --xla_force_host_platform_device_count)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--chunk-size", type=int, default=10_000, help="robots per chunk")
    p.add_argument("--n-paths", type=int, default=50, help="robots whose paths are kept")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=run)


def _check(args) -> None:
    if args.robots < 1:
        raise ValueError(f"--robots must be >= 1, got {args.robots}")
    if not (args.dt > 0 and math.isfinite(args.dt)):
        raise ValueError(f"--dt must be positive, got {args.dt}")
    if not (args.duration >= args.dt and math.isfinite(args.duration)):
        raise ValueError(f"--duration must be at least one step (--dt {args.dt}), got {args.duration}")
    if args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    if not args.tau_max > 0:
        raise ValueError(f"--tau-max must be positive, got {args.tau_max}")
    if args.from_fit is not None and not os.path.isfile(args.from_fit):
        raise ValueError(f"--from-fit {args.from_fit}: no such file")
    if args.size <= 0:
        raise ValueError(f"--size must be positive, got {args.size}")
    if args.cpu_devices is not None and args.cpu_devices < 1:
        raise ValueError(f"--cpu-devices must be >= 1, got {args.cpu_devices}")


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


def run(args) -> int:
    _check(args)
    _cpu_devices(args.cpu_devices)
    import jax

    if args.precision == "float64":
        jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does
    import jax.numpy as jnp

    from mecanum_jax import ModelParams
    from mecanum_jax.montecarlo import REFERENCES, FitSampler, parse_spread, run_study

    nominal = ModelParams.paper()
    if args.from_fit:
        sampler = FitSampler.from_json(args.from_fit, nominal)
    else:
        sampler = parse_spread(args.spread, nominal)
    cls = REFERENCES[args.path]
    if args.path == "line":
        reference = cls()
    elif args.path == "circle":
        reference = cls(radius=args.size, turn=args.turn)
    else:
        reference = cls(size=args.size, turn=args.turn)
    dtype = jnp.float64 if args.precision == "float64" else jnp.float32
    res = run_study(
        args.robots, sampler, duration=args.duration, dt=args.dt, seed=args.seed,
        reference=reference, plant_model=args.plant_model, controller_model=args.controller_model,
        feedback=args.controller == "computed-torque", tau_max=args.tau_max, kp=args.kp,
        kd=args.kd, dtype=dtype, chunk_size=args.chunk_size, n_paths=args.n_paths, out=args.out,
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


def format_table(summary: dict) -> str:
    """Quantiles (with bootstrap standard errors) of each outcome, one row per outcome."""
    head = f"{'outcome':<26}{'n':>8}{'mean':>11}" + "".join(
        f"{q:>22}" for q in ("q05", "q50", "q95", "q99"))
    lines = [head]
    for name, s in summary.items():
        if name == "status_counts":
            continue
        label = f"{name} [{_UNITS.get(name, '-')}]"
        row = f"{label:<26}{s['n']:>8}{s['mean']:>11.3e}"
        for q in ("q05", "q50", "q95", "q99"):
            v, e = s[q]
            row += f"{f'{v:.3e} +- {e:.1e}':>22}"
        lines.append(row)
    counts = ", ".join(f"{k}: {v}" for k, v in summary["status_counts"].items())
    lines.append(f"status: {counts}")
    return "\n".join(lines)


def plot_study(res, out: str) -> list[str]:
    """Histograms of the outcomes and a spaghetti plot of the saved paths; returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from mecanum_jax.montecarlo import OK

    names = [n for n in res.summary if n != "status_counts"]
    ok = res.robots["status"] == OK
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        x = res.robots[name][ok]
        x = x[np.isfinite(x)]
        ax.hist(x, bins=60)
        ax.set_title(f"{name} [{_UNITS.get(name, '-')}]", fontsize=9)
        ax.xaxis.set_major_locator(plt.MaxNLocator(5))  # narrow spreads: keep tick labels apart
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    files = [os.path.join(out, "histograms.png")]
    fig.savefig(files[0], dpi=110)
    plt.close(fig)
    if res.paths.size:
        fig, ax = plt.subplots(figsize=(6, 5))
        for j in range(res.paths.shape[1]):
            ax.plot(res.paths[:, j, 0], res.paths[:, j, 1], lw=0.6, alpha=0.6)
        ax.set_xlabel("x_S [m]")
        ax.set_ylabel("y_S [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"paths of {res.paths.shape[1]} robots")
        files.append(os.path.join(out, "paths.png"))
        fig.savefig(files[1], dpi=110)
        plt.close(fig)
    return files
