"""Experiment design on the MuJoCo plant: a plan for a wrong nominal, tracked in closed loop, identified.

The MuJoCo robot with passive rollers (``identification.export``) made from the paper's
robot is the truth. The reference a user would drive is a 20 s open-loop torque multisine
(``mujoco_log``'s, seed 0): its log is fitted, and its torque peak and motion envelope become
the plan's limits (torque = the peak; wheel speed, body speed, yaw rate and acceleration = the
multisine's largest), in a 3 m x 3 m room. The nominal the plan is designed for is 20-50% off
(B x 1.35, C x 0.7, f x 1.45; the mass known, so A is the truth's). The plan is then driven in
MuJoCo by the robot's wheel PD with the plan's feed-forward (``mujoco_log(plan=)``), logged with
``Sensor.realistic()``, and fitted (rolling model, mass known). Printed:

* worst relative std of B, C, f: the plan's log against the multisine's;
* the base inside the room (footprint corners on the plant) and every limit on the plant;
* the model error each fit sees (``ModelError.from_fit``: the default's measurement);
* for robots 10-30% off the nominal (B, C, f; the same mass) driving the same plan: the fit's
  std against the plan's predicted std for that robot (``ExcitationPlan.predict_for``, with and
  without the model-error term) per target, and the truth inside the fit's 95% interval.

    .venv/bin/python benchmarks/design_plant.py [--quick] [--robots N] [--figures DIR]

``--quick``: an 8 s plan, a small design, 2 robots (a smoke run, minutes). Needs ``mujoco``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import identification as idf  # noqa: E402
import mecanum_jax as mj  # noqa: E402
from identification.design import DesignOptions, Limits, ModelError  # noqa: E402
from identification.export import mujoco_log, robot_from  # noqa: E402
from mecanum_jax.logs import Sensor, read_log  # noqa: E402

TARGETS = ("B", "C", "f")
ROOM = (3.0, 3.0)
CORR_SWEEP = (0.005, 0.02, 0.1, 0.5)  # [s] --calibrate: the model error's correlation times tried
OFF = {"B": 1.35, "C": 0.7, "f": 1.45}  # the nominal: 20-50% off the truth


def envelope(traj) -> dict[str, float]:
    """The largest torque, wheel speed, body speed, yaw rate and planar acceleration of a run."""
    dt = float(traj.t[1] - traj.t[0])
    acc = np.gradient(np.asarray(traj.v_world)[:, :2], dt, axis=0)
    k = 5  # MuJoCo's contacts make the differentiated velocity rough: a 25 ms moving mean
    acc = np.stack([np.convolve(acc[:, i], np.ones(k) / k, mode="same") for i in range(2)], axis=1)
    v = np.asarray(traj.v_body)
    return {"torque": float(np.max(np.abs(traj.tau))), "wheel_speed": float(np.max(np.abs(traj.dphi))),
            "speed": float(np.max(np.hypot(v[:, 0], v[:, 1]))), "yaw_rate": float(np.max(np.abs(v[:, 2]))),
            "acceleration": float(np.max(np.hypot(acc[:, 0], acc[:, 1])))}


def room_margin(traj, plan) -> float:
    """Smallest distance [m] of a footprint corner to a wall on the plant (negative: outside)."""
    x0, y0, yaw0 = plan.limits.start_pose()
    c0, s0 = np.cos(yaw0), np.sin(yaw0)
    x = x0 + c0 * np.asarray(traj.x_S) - s0 * np.asarray(traj.y_S)
    y = y0 + s0 * np.asarray(traj.x_S) + c0 * np.asarray(traj.y_S)
    b = yaw0 + np.asarray(traj.beta)
    L, W = plan.footprint
    m = np.inf
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        cx = x + np.cos(b) * sx * L / 2 - np.sin(b) * sy * W / 2
        cy = y + np.sin(b) * sx * L / 2 + np.cos(b) * sy * W / 2
        m = min(m, float(np.min([cx, plan.limits.room[0] - cx, cy, plan.limits.room[1] - cy])))
    return m


def rel_std(res, n: str) -> float:
    e = res.params[n] if n in res.params else res.combinations[n]
    return float(e.rel_std)


def worst(res) -> float:
    return max(rel_std(res, n) for n in TARGETS)


def fit(path, mass):
    return idf.fit(read_log(path), model="rolling", mass=mass)


def perturbed(nominal: mj.ModelParams, seed: int) -> mj.ModelParams:
    """B, C, f each 10-30% off the nominal (random sign); A (the mass) kept."""
    rng = np.random.default_rng(20_000 + seed)
    out = {k: float(getattr(nominal, k)) * (1.0 + rng.uniform(0.1, 0.3) * rng.choice([-1.0, 1.0]))
           for k in TARGETS}
    return nominal.replace(**out)


def _noise_only(plan, robot):
    return dataclasses.replace(plan, model_error=ModelError.none()).predict_for(robot)


def calibrate(raw: list[dict]) -> tuple[float, float, dict]:
    """The model error (rel, corr_time) whose prediction best matches the fits' std on the plant:
    the most (robot, target) ratios achieved / predicted within 0.67-1.5, then the least squares
    in their logs, from the sweep at 1%: the term's variance scales with rel^2, so
    ``v(rel) = v0 + (rel / 0.01)^2 (v_1% - v0)``."""
    best = ((np.inf, np.inf), None, None)
    for c in CORR_SWEEP:
        a = np.array([[r["achieved"][n] for n in TARGETS] for r in raw])
        v0 = np.array([[r["noise_only"][n] ** 2 for n in TARGETS] for r in raw])
        v1 = np.array([[r["sweep"][str(c)][n] ** 2 for n in TARGETS] for r in raw])
        for rel in np.geomspace(1e-3, 0.2, 400):
            pred = np.sqrt(v0 + (rel / 0.01) ** 2 * (v1 - v0))
            r = a / pred
            cost = (-int(np.sum((r >= 0.67) & (r <= 1.5))), float(np.sum(np.log(r) ** 2)))
            if cost < best[0]:
                best = (cost, float(rel), c)
    _, rel, c = best
    ratio = {}
    for k, n in enumerate(TARGETS):
        a = np.array([r["achieved"][n] for r in raw])
        v0 = np.array([r["noise_only"][n] ** 2 for r in raw])
        v1 = np.array([r["sweep"][str(c)][n] ** 2 for r in raw])
        ratio[n] = a / np.sqrt(v0 + (rel / 0.01) ** 2 * (v1 - v0))
        del k
    return rel, c, ratio


def _print_calibration(raw) -> None:
    rel, c, ratio = calibrate(raw)
    print(f"\nbest model error on this plant (--calibrate): {100 * rel:.3g}% of the RMS wheel rate, "
          f"correlation time {1000 * c:g} ms (the default: {100 * ModelError().rel:.3g}%, "
          f"{1000 * ModelError().corr_time:g} ms); achieved / predicted std with it:")
    for n, r in ratio.items():
        print(f"  {n}: median {np.median(r):.3g}, range {r.min():.3g}-{r.max():.3g}, within 0.67-1.5x "
              f"{int(np.sum((r >= 0.67) & (r <= 1.5)))}/{len(r)}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="8 s plan, small design, 2 robots")
    ap.add_argument("--robots", type=int, default=None, help="robots 10-30%% off (default 20; quick 2)")
    ap.add_argument("--figures", type=pathlib.Path, default=None, help="write the figures into DIR")
    ap.add_argument("--data", type=pathlib.Path, default=None,
                    help="write each robot's numbers (and the model-error sweep) as JSON")
    ap.add_argument("--calibrate", action="store_true",
                    help="also predict each robot with model errors of 1%% at several correlation times")
    ap.add_argument("--from-data", type=pathlib.Path, default=None,
                    help="only the calibration, from an earlier run's --data JSON (no simulation)")
    args = ap.parse_args(argv)
    if args.from_data:
        _print_calibration(json.loads(args.from_data.read_text())["robots"])
        return
    T = 8.0 if args.quick else 20.0
    n_rob = args.robots if args.robots is not None else (2 if args.quick else 20)
    opts = (DesignOptions(duration=T, starts=2, steps=20, baseline=3) if args.quick
            else DesignOptions(duration=T))
    sensor = Sensor.realistic()
    truth = mj.ModelParams.paper()
    rb = robot_from(nominal=truth)
    mass = float(rb.mass.value)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="design_plant_"))
    t0 = time.perf_counter()
    path, ms = mujoco_log(tmp / "multisine.mcap", rb, duration=T, seed=0, sensor=sensor)
    res_ms = fit(path, mass)
    env = envelope(ms)
    lim = Limits(torque=env["torque"], wheel_speed=env["wheel_speed"], speed=env["speed"],
                 yaw_rate=env["yaw_rate"], acceleration=env["acceleration"], room=ROOM)
    nominal = truth.replace(**{k: float(getattr(truth, k)) * v for k, v in OFF.items()})
    t1 = time.perf_counter()
    plan = idf.design_excitation(nominal, opts, lim, model="rolling", mass=mass, noise=sensor)
    t_design = time.perf_counter() - t1
    print(plan.summary())
    path, tr = mujoco_log(tmp / "plan.mcap", rb, plan=plan, sensor=sensor, seed=1)
    res_plan = fit(path, mass)
    env_plan = envelope(tr)
    print(f"\n## {T:g} s, truth = the paper's robot in MuJoCo, nominal B x{OFF['B']}, C x{OFF['C']}, "
          f"f x{OFF['f']}, mass known ({mass:.4g} kg), room {ROOM[0]:g} x {ROOM[1]:g} m")
    print("multisine envelope (the limits): " + ", ".join(f"{k} {v:.3g}" for k, v in env.items()))
    print(f"design {t_design:.1f} s; predicted worst std (B, C, f) "
          f"{max(plan.predicted[n].rel_std for n in TARGETS):.4g}"
          f" (noise only: {max(_noise_only(plan, plan.nominal)[n].rel_std for n in TARGETS):.4g})")
    w_ms, w_pl = worst(res_ms), worst(res_plan)
    print("| log | " + " | ".join(f"std {n}" for n in TARGETS) + " | worst | error vs truth (B, C, f) |")
    print("|---|" + "---|" * (len(TARGETS) + 2))
    for name, res in (("multisine (open loop)", res_ms), ("plan (closed loop)", res_plan)):
        errs = ", ".join(f"{100 * (float(getattr(res.model_params, n)) / float(getattr(truth, n)) - 1):+.2f}%"
                         for n in TARGETS)
        print(f"| {name} | " + " | ".join(f"{100 * rel_std(res, n):.3g}%" for n in TARGETS)
              + f" | {100 * worst(res):.3g}% | {errs} |")
    print(f"plan / multisine worst std: {w_pl / w_ms:.3g} (acceptance: <= 0.5)")
    print(f"room on the plant: smallest corner distance to a wall {room_margin(tr, plan):+.3f} m")
    allow = {n: u["allowed"] for n, u in plan.usage.items()} | {"torque": plan.limits.torque}
    print("limits on the plant (largest / allowed; torque against the motor limit): "
          + ", ".join(f"{k} {env_plan[k]:.3g}/{allow[k]:.3g}" for k in env_plan))
    for name, res in (("multisine", res_ms), ("plan", res_plan)):
        me = ModelError.from_fit(res)
        print(f"model error the {name} fit sees: {me.describe()}")
    rows, raw = [], []
    for i in range(n_rob):
        p = perturbed(plan.nominal, i)
        rbi = robot_from(nominal=p)
        path, tri = mujoco_log(tmp / f"robot{i}.mcap", rbi, plan=plan, sensor=sensor, seed=100 + i)
        res = fit(path, mass)
        pred = plan.predict_for(p)
        pred0 = _noise_only(plan, p)
        row = {}
        for n in TARGETS:
            e = res.params[n]
            tv = float(getattr(p, n))
            row[n] = (float(e.rel_std), pred[n].rel_std, pred0[n].rel_std,
                      bool(e.ci95[0] <= tv <= e.ci95[1]), float(np.log(e.value / tv)))
        rows.append(row)
        me_fit = ModelError.from_fit(res)
        raw.append({"robot": {k: float(getattr(p, k)) for k in TARGETS}, "achieved": {n: row[n][0] for n in TARGETS},
                    "predicted": {n: row[n][1] for n in TARGETS}, "noise_only": {n: row[n][2] for n in TARGETS},
                    "inside": {n: row[n][3] for n in TARGETS}, "log_error": {n: row[n][4] for n in TARGETS},
                    "fit_model_error": me_fit.as_dict(), "excess": float(res.fit["residual_vs_expected"]),
                    "sweep": {str(c): {n: dataclasses.replace(plan, model_error=ModelError(0.01, c)).predict_for(p)[n]
                                       .rel_std for n in TARGETS} for c in CORR_SWEEP} if args.calibrate else None})
        if args.data:
            args.data.write_text(json.dumps({"plan_model_error": plan.model_error.as_dict(), "robots": raw}, indent=1))
        print(f"robot {i}: " + ", ".join(f"{n} std {100 * r[0]:.3g}% (predicted {100 * r[1]:.3g}%, noise only "
                                         f"{100 * r[2]:.3g}%) error {100 * r[4]:+.2f}% {'in' if r[3] else 'OUT'}"
                                         for n, r in row.items()), flush=True)
    if rows:
        print("\n| target | achieved / predicted std (median, range) | within 0.67-1.5x | achieved / "
              "noise-only predicted (median) | RMS error / predicted | truth in 95% interval |")
        print("|---|---|---|---|---|---|")
        for n in TARGETS:
            a = np.array([r[n][0] for r in rows])
            p_ = np.array([r[n][1] for r in rows])
            p0 = np.array([r[n][2] for r in rows])
            err = np.array([r[n][4] for r in rows])
            ratio = a / p_
            inside = int(np.sum((ratio >= 0.67) & (ratio <= 1.5)))
            print(f"| {n} | {np.median(ratio):.3g} ({ratio.min():.3g}-{ratio.max():.3g}) | {inside}/{len(rows)} | "
                  f"{np.median(a / p0):.3g} | {np.sqrt(np.mean(err**2)) / np.median(p_):.3g} | "
                  f"{sum(r[n][3] for r in rows)}/{len(rows)} |")
    if args.calibrate and raw:
        _print_calibration(raw)
    if args.figures:
        args.figures.mkdir(parents=True, exist_ok=True)
        plan.plot(args.figures / "design_plant_plan.png")
        if rows:
            _figure(rows, args.figures / "design_plant_prediction.png")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s", file=sys.stderr)


def _figure(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for k, n in enumerate(TARGETS):
        a = np.array([r[n][0] for r in rows]) * 100
        p_ = np.array([r[n][1] for r in rows]) * 100
        p0 = np.array([r[n][2] for r in rows]) * 100
        ax[0].scatter(p_, a, s=14, color=f"C{k}", label=f"{n}")
        ax[0].scatter(p0, a, s=14, color=f"C{k}", marker="x", alpha=0.6)
        err = np.array([r[n][4] for r in rows]) * 100
        ax[1].scatter(np.full(len(err), k) + np.linspace(-0.2, 0.2, len(err)), err / a, s=14, color=f"C{k}")
    lo, hi = ax[0].get_xlim()[0], max(ax[0].get_xlim()[1], ax[0].get_ylim()[1])
    xs = np.array([min(lo, 1e-3), hi])
    ax[0].plot(xs, xs, "k-", lw=0.8)
    ax[0].fill_between(xs, 0.67 * xs, 1.5 * xs, color="k", alpha=0.08, label="0.67-1.5x")
    ax[0].set_xscale("log")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("predicted std [%] (dots: with the model-error term, x: noise only)")
    ax[0].set_ylabel("fit's std on the MuJoCo plant [%]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("achieved vs predicted relative std")
    for s in (-1.96, 1.96):
        ax[1].axhline(s, color="k", ls="--", lw=0.8)
    ax[1].set_xticks(range(len(TARGETS)))
    ax[1].set_xticklabels(TARGETS)
    ax[1].set_ylabel("error / fit's std")
    ax[1].set_title("error of each robot in units of its fit's std (dashed: 95%)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    main()
