"""Experiment design: which family of plans identifies best on the independent MuJoCo plant.

For each candidate family (harmonics of a ``--duration`` s plan, i.e. the highest frequency),
a plan is designed for the paper's robot (rolling model, mass known, a 3 m x 3 m room, the
torque limit the peak of the ``--duration`` s torque multisine that
``identification.export.mujoco_log`` drives by default, the other limits
``Limits``' defaults); its torques are driven open loop in the MuJoCo robot with passive
rollers (``identification.export.mujoco_log(torque=plan.tau)``), logged with
``Sensor.realistic()`` (``--seeds`` noise seeds) and fitted by ``identification.fit`` with the
mass known. Printed per family: the design's predicted worst relative std over B, C, f, the
achieved one (the fit's cluster-robust std) and each target's, the limits used, the design's
time; the multisine itself (the same peak torque) beside. The plan's path is not followed in
open loop (the torques are the nominal's, the plant drifts): the family is judged by what its
torques buy the fit.

Run: ``.venv/bin/python benchmarks/design_family.py [--duration 20] [--harmonics 4 10 20 40]``.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time

os.environ.setdefault("MECANUM_JAX_CACHE", "off")

TARGETS = ("B", "C", "f")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--harmonics", type=int, nargs="+", default=[4, 10, 20, 40])
    ap.add_argument("--seeds", type=int, default=2, help="sensor-noise seeds per plan")
    ap.add_argument("--steps", type=int, default=None, help="default: DesignOptions'")
    ap.add_argument("--torque", type=float, default=0.29,
                    help="the torque limit [N m], and the peak the multisine is scaled to")
    ap.add_argument("--disturbance", type=float, nargs="+", default=[None],
                    help="DesignOptions.disturbance values to try [N m] (default: its default)")
    ap.add_argument("--no-multisine", action="store_true", help="skip the multisine's row")
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np
    from design_benchmark import cpu_model, load  # noqa: I001 (benchmarks/ is the script's folder)

    import identification as idf
    import mecanum_jax as mj
    from identification.export import mujoco_log
    from mecanum_jax.logs import Sensor, read_log

    p = mj.ModelParams.paper()
    mass = float(p.A) * 8.0 / (float(p.R) + float(p.r)) ** 2  # (3.9)
    n = int(round(args.duration * 200.0))
    with jax.enable_x64(True):
        sig = mj.multisine(jax.random.key(0), amplitude=0.05, dtype=jnp.float64)
        ms_tau = np.asarray(jax.vmap(sig)(jnp.arange(n + 1, dtype=jnp.float64) / 200.0))
    ms_tau = ms_tau * (args.torque / np.abs(ms_tau).max())
    peak = args.torque
    lim = idf.Limits(torque=peak, room=(3.0, 3.0))
    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores); jax {jax.__version__}; load average at "
          f"the start {load()}; {args.duration:g} s plans, torque limit {peak:.3g} N m (the "
          f"multisine's peak), room 3 x 3 m, mass {mass:.3g} kg known", flush=True)

    def fit_worst(tau, tag):
        out = []
        with tempfile.TemporaryDirectory() as tmp:
            for s in range(args.seeds):
                path, traj = mujoco_log(pathlib.Path(tmp) / f"{tag}{s}.mcap", p, duration=args.duration,
                                        torque=tau, sensor=Sensor.realistic(), seed=s)
                res = idf.fit([read_log(path)], model="rolling", mass=mass)
                out.append({k: res.params[k].rel_std for k in TARGETS})
        exc = float(np.hypot(traj.x_S, traj.y_S).max())
        return out, exc

    rows = []
    if not args.no_multisine:
        t0 = time.perf_counter()
        ms, exc = fit_worst(ms_tau, "ms")
        rows.append(("multisine (open loop, the same peak)", None, ms, exc, None, time.perf_counter() - t0))
        print(rows[-1], flush=True)
    for K, dist in ((K, e) for e in args.disturbance for K in args.harmonics):
        opts = idf.DesignOptions(duration=args.duration, harmonics=K, baseline=0)
        if args.steps is not None:
            opts = opts.replace(steps=args.steps)
        t0 = time.perf_counter()
        if dist is not None:
            opts = opts.replace(disturbance=dist)
        plan = idf.design_excitation(p, opts, lim, model="rolling", mass=mass)
        t_design = time.perf_counter() - t0
        got, exc = fit_worst(plan.tau, f"k{K}")
        use = {k: v["fraction"] for k, v in plan.usage.items()}
        name = f"{K} harmonics ({K / args.duration:.2g} Hz), disturbance {opts.disturbance:g} N m"
        rows.append((name, plan, got, exc, use, t_design))
        print(rows[-1][0], plan.worst_rel_std(), got, use, t_design, flush=True)

    print("\n| plan | predicted worst | achieved worst (per seed) | achieved B, C, f (seed 0) | "
          "torque | acceleration | speed | wheel speed | yaw rate | room | open-loop excursion [m] | design [s] |")
    print("|---" * 12 + "|")
    for name, plan, got, exc, use, t in rows:
        worst = ", ".join(f"{100 * max(g.values()):.3g}%" for g in got)
        per = ", ".join(f"{100 * got[0][k]:.3g}%" for k in TARGETS)
        pred = f"{100 * plan.worst_rel_std():.3g}%" if plan else "-"
        lims = (" | ".join(f"{use[k]:.2f}" for k in ("torque", "acceleration", "speed", "wheel_speed",
                                                    "yaw_rate", "room")) if use else
                " | ".join(["-"] * 6))
        print(f"| {name} | {pred} | {worst} | {per} | {lims} | {exc:.2f} | {t:.1f} |")
    print(f"load average at the end {load()}")


if __name__ == "__main__":
    main()
