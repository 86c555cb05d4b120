"""Experiment design: what a designed plan buys over random plans, and what it costs to design.

1. Precision, both forms of the design's precision target, from the same prediction
   (``identification.design``'s sandwich covariance of the fit under ``Sensor.realistic()``):
   a. equal duration: the designed ``--duration`` s plan's worst predicted relative std over its
      targets against the baseline's (the median of ``--baseline`` seeded random plans of the
      same Fourier family, duration and limits, each scaled until one limit is active); the
      target is a ratio >= 3;
   b. a third of the duration: a plan designed for ``--duration / 3`` s (same limits, its own
      default harmonics) against the same ``--duration`` s baseline; the target is a ratio
      >= 1 (the same worst std, or better, in at most a third of the time).
2. Speed: designing a ``--duration`` s plan against one ``identification.fit`` of a log of the
   same length (a multisine ``synthetic_log`` at 200 Hz, realistic noise), cold (the first call
   in this fresh process, JAX's persistent cache off: compile + run) and warm (a second call of
   the same structure, another seed / log: run only), with the absolute times beside the ratios;
   the target is a ratio <= 10 both ways. A third warm design with every limit changed (torque,
margin, speeds, acceleration, room, start) is timed beside them, with the programs JAX traced
and compiled for it (counted by ``jax.monitoring`` events; the limits are traced values, so 0).
3. With ``--sweep K1 K2 ...``: the criterion against the harmonics, ``--sweep-duration`` s plans
   (rolling model, mass known, a 3 m x 3 m room) of each family, with the fraction of each limit
   the plan uses (the continuation over harmonics makes the criterion non-increasing in K).

The baseline is of the design's own family (its harmonics); the baseline of the 12-harmonic
family (``--other-harmonics``, the default before one harmonic per 5 s) is printed beside, so
that the gain is not read off a weaker family alone.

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


def load() -> str:
    try:
        return " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--model", default="rolling")
    ap.add_argument("--steps", type=int, default=None, help="default: DesignOptions'")
    ap.add_argument("--starts", type=int, default=None, help="default: DesignOptions'")
    ap.add_argument("--baseline", type=int, default=20)
    ap.add_argument("--criterion", default="d-optimal")
    ap.add_argument("--repeats", type=int, default=1,
                    help="warm designs and warm fits timed alternately this many times (medians)")
    ap.add_argument("--sweep", type=int, nargs="*", default=[], metavar="K",
                    help="also the criterion against these harmonics (e.g. 4 12 24 40)")
    ap.add_argument("--sweep-duration", type=float, default=20.0)
    ap.add_argument("--other-harmonics", type=int, default=None,
                    help="a second baseline of this many harmonics (default: duration x 0.4 Hz)")
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    import identification as idf
    import mecanum_jax as mj
    from mecanum_jax.logs import Sensor

    p = mj.ModelParams.paper()
    opts = idf.DesignOptions(duration=args.duration, baseline=args.baseline,
                             criterion=args.criterion)
    opts = opts.replace(**{k: getattr(args, k) for k in ("steps", "starts")
                           if getattr(args, k) is not None})
    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores); jax {jax.__version__}; load average "
          f"at the start {load()}", flush=True)
    times = {}
    t0 = time.perf_counter()
    plan = idf.design_excitation(p, opts, model=args.model)
    times["design cold"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan_warm = idf.design_excitation(p, opts.replace(seed=1), model=args.model)
    times["design warm"] = time.perf_counter() - t0
    from jax._src import dispatch, monitoring

    counts = {"traces": 0, "compiles": 0}

    def on_event(event, duration, **_):
        key = {dispatch.JAXPR_TRACE_EVENT: "traces", dispatch.BACKEND_COMPILE_EVENT: "compiles"}.get(event)
        if key:
            counts[key] += 1

    other_lim = idf.Limits(torque=0.42, torque_margin=0.25, wheel_speed=18.0, speed=0.55, yaw_rate=1.8,
                           acceleration=0.9, room=(3.2, 2.5), start=(1.4, 1.2, 0.3))
    monitoring.register_event_duration_secs_listener(on_event)
    t0 = time.perf_counter()
    idf.design_excitation(p, opts.replace(seed=2), other_lim, model=args.model)
    times["design warm, other limits"] = time.perf_counter() - t0
    monitoring.unregister_event_duration_listener(on_event)
    logs = [idf.synthetic_log(p, duration=args.duration, model=args.model, seed=s,
                              sensor=Sensor.realistic()) for s in (0, 1)]
    t0 = time.perf_counter()
    idf.fit(logs[0], model=args.model)
    times["identify cold"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    idf.fit(logs[1], model=args.model)
    times["identify warm"] = time.perf_counter() - t0
    if args.repeats > 1:  # alternately, so that both see the same load: medians
        import statistics

        warm = {"design warm": [times["design warm"]], "identify warm": [times["identify warm"]]}
        for r in range(1, args.repeats):
            t0 = time.perf_counter()
            idf.design_excitation(p, opts.replace(seed=10 + r), model=args.model)
            warm["design warm"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            idf.fit(logs[r % 2], model=args.model)
            warm["identify warm"].append(time.perf_counter() - t0)
        for k, v in warm.items():
            times[k] = statistics.median(v)
            print(f"{k}: {', '.join(f'{x:.2f}' for x in v)} s (median {times[k]:.2f} s)", flush=True)
    third = opts.replace(duration=args.duration / 3.0, baseline=0)
    plan_third = idf.design_excitation(p, third, model=args.model)
    k_other = args.other_harmonics or max(3, round(args.duration * 0.4))
    other = idf.design_excitation(p, opts.replace(harmonics=k_other, steps=0, starts=1),
                                  model=args.model)  # its baseline only

    print(f"plan: {args.duration:g} s, model {args.model!r}, {opts.criterion}, {opts.starts} "
          f"starts, {opts.steps} L-BFGS steps (half per start on the first family, 1.5x per later one), "
          f"{opts.n_harmonics()} harmonics, baseline "
          f"{args.baseline} random plans")
    print(plan.summary())
    base = plan.worst_rel_std("baseline")
    print("\nprecision (worst predicted relative std over the targets):")
    for name, pl in ((f"{args.duration:g} s plan, seed 0", plan),
                     (f"{args.duration:g} s plan, seed 1", plan_warm),
                     (f"{args.duration / 3:g} s plan ({third.n_harmonics()} harmonics)", plan_third)):
        w = pl.worst_rel_std()
        per = ", ".join(f"{n} {v.rel_std:.3g}" for n, v in pl.predicted.items())
        print(f"  {name:<34} {w:.4g} ({per}): baseline ({args.duration:g} s) / plan = "
              f"{base / w:.3g}x")
    print(f"  {'baseline, ' + format(args.duration, 'g') + ' s':<34} {base:.4g} (median of "
          f"{args.baseline} random plans)")
    base_o = other.worst_rel_std("baseline")
    print(f"  {'baseline, ' + format(args.duration, 'g') + f' s, {k_other} harmonics':<34} "
          f"{base_o:.4g} (median of {args.baseline} random plans of that family)")
    for name, b in (("own family", base), (f"{k_other}-harmonic family", base_o)):
        print(f"  against the baseline of the {name}: equal duration "
              f"{b / plan.worst_rel_std():.3g}x and {b / plan_warm.worst_rel_std():.3g}x (seeds 0, 1; "
              f"target >= 3x); a third of the duration {b / plan_third.worst_rel_std():.3g}x "
              "(target >= 1x)")
    print("\nspeed:")
    for k, v in times.items():
        print(f"  {k:>14}: {v:8.2f} s")
    print(f"  design / identify: cold {times['design cold'] / times['identify cold']:.3g}x, warm "
          f"{times['design warm'] / times['identify warm']:.3g}x (target <= 10x); other limits, warm "
          f"{times['design warm, other limits'] / times['identify warm']:.3g}x, {counts['traces']} "
          f"traces and {counts['compiles']} compilations")
    if args.sweep:
        mass = float(p.A) * 8.0 / (float(p.R) + float(p.r)) ** 2  # (3.9)
        lim = idf.Limits(room=(3.0, 3.0))
        print(f"\ncriterion against harmonics ({args.sweep_duration:g} s, {args.model}, mass known, "
              "room 3 x 3 m, other limits Limits' defaults):")
        print("| harmonics | criterion | worst predicted rel. std | " + " | ".join(
            ("torque", "acceleration", "speed", "wheel speed", "yaw rate", "room")) + " | design [s] |")
        print("|---" * 10 + "|")
        for K in args.sweep:
            t0 = time.perf_counter()
            pl = idf.design_excitation(p, opts.replace(duration=args.sweep_duration, harmonics=K, baseline=0),
                                       lim, model=args.model, mass=mass)
            u = {k: v["fraction"] for k, v in pl.usage.items()}
            print(f"| {K} | {pl.criterion_value:.4f} | {pl.worst_rel_std():.4g} | " + " | ".join(
                f"{u[k]:.3f}" for k in ("torque", "acceleration", "speed", "wheel_speed", "yaw_rate", "room"))
                + f" | {time.perf_counter() - t0:.1f} |", flush=True)
    print(f"load average at the end {load()}")


if __name__ == "__main__":
    main()
