"""Experiment design: what a designed plan buys over random plans, and what it costs to design.

1. Precision: the designed plan's worst predicted relative std over its targets against the
   baseline's (the median of ``--baseline`` seeded random plans of the same Fourier family,
   duration and limits, each scaled until one limit is active), both from the same prediction
   (``identification.design``'s sandwich covariance of the fit under ``SensorNoise.realistic()``).
2. Speed: designing a ``--duration`` s plan against one ``identification.fit`` of a log of the
   same length (a multisine ``synthetic_log`` at 200 Hz, realistic noise), cold (the first call
   in this fresh process, JAX's persistent cache off: compile + run) and warm (a second call of
   the same structure: run only), with the absolute times beside the ratios.

Run: ``.venv/bin/python benchmarks/design_benchmark.py [--duration 30] [--model rolling]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MECANUM_JAX_CACHE", "off")


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--model", default="rolling")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--baseline", type=int, default=20)
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    import identification as idf
    import mecanum_jax as mj

    p = mj.ModelParams.paper()
    opts = idf.DesignOptions(duration=args.duration, steps=args.steps, starts=args.starts,
                             baseline=args.baseline)
    times = {}
    t0 = time.perf_counter()
    plan = idf.design_excitation(p, opts, model=args.model)
    times["design cold"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    idf.design_excitation(p, opts.replace(seed=1), model=args.model)
    times["design warm"] = time.perf_counter() - t0
    logs = [idf.synthetic_log(p, duration=args.duration, model=args.model, seed=s,
                              noise=idf.SensorNoise.realistic()) for s in (0, 1)]
    t0 = time.perf_counter()
    idf.fit(logs[0], model=args.model)
    times["identify cold"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    idf.fit(logs[1], model=args.model)
    times["identify warm"] = time.perf_counter() - t0

    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores); jax {jax.__version__}")
    print(f"plan: {args.duration:g} s, model {args.model!r}, {args.starts} starts x {args.steps} "
          f"Adam steps, baseline {args.baseline} random plans")
    print(plan.summary())
    worst, base = plan.worst_rel_std(), plan.worst_rel_std("baseline")
    print(f"\nworst predicted relative std: design {worst:.4g}, baseline {base:.4g}: "
          f"{base / worst:.3g}x smaller (target >= 3x)")
    for k, v in times.items():
        print(f"{k:>14}: {v:8.2f} s")
    print(f"design / identify: cold {times['design cold'] / times['identify cold']:.3g}x, warm "
          f"{times['design warm'] / times['identify warm']:.3g}x (target <= 10x)")


if __name__ == "__main__":
    main()
