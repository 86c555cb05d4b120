"""Identification benchmark: fit a 20 s, 200 Hz log; cold and warm; against SciPy.

Run: ``.venv/bin/python benchmarks/fit_benchmark.py [--model paper|rolling] [--repeat 3]``

* cold: the first ``identification.fit`` in a fresh process (tracing and XLA compilation
  included) — the script runs it in a subprocess so every repeat is really cold;
* warm: later fits of other logs of the same shape in one process (compiled code reused);
* SciPy: ``scipy.optimize.least_squares`` (trust-region reflective, ``jac="2-point"`` finite
  differences, as a general tool such as mujoco.sysid does) on the same multiple-shooting
  problem: the same residual function (jitted JAX, called through NumPy), the same unknowns
  (log-coordinate parameters and window start states), the same start (the closed-form
  estimate), the final sharpness (no continuation). Reported: time, Jacobian evaluations,
  residual evaluations, final cost and the parameters against ours.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import identification as idf  # noqa: E402
from identification import _data, _fit, _lm, _model, _setup, _solver  # noqa: E402
from mecanum_jax.logs import Sensor  # noqa: E402

DURATION, RATE = 20.0, 200.0
# the noise of the earlier figures in RESULTS.md (5x Sensor.realistic()'s rate noise), kept so
# that the figures stay comparable
SENSOR = Sensor(ticks_per_rev=4096, velocity_std=0.05, effort_rel=0.02, stamp_jitter=2e-4)


def make_log(model: str, seed: int):
    return idf.synthetic_log(duration=DURATION, rate=RATE, model=model, sensor=SENSOR, seed=seed)


def cold_once(model: str) -> dict:
    """Runs in a subprocess: one fit from a cold start."""
    log = make_log(model, 0)
    t0 = time.perf_counter()
    r = idf.fit(log)
    return {"time": time.perf_counter() - t0, "iterations": r.fit["iterations"]}


def scipy_fit(log, model: str) -> dict:
    from scipy.optimize import least_squares

    d = _data.validate_log(log)
    sharp = 10.0
    opts = idf.FitOptions()
    st = _setup.setup_group([d], model, sharp, None, None, None, opts, [])
    win = _data.make_windows([d], 1.0)
    W = win.y.shape[0]
    fields, X0s = _solver.stack([win], [st], st.names, model, opts.g, W)
    n_sub = _fit.n_substeps(st.start, d.dt, sharp, model)
    spec = _model.Spec(model, st.names, st.fixed_names, d.hold, n_sub, win.L)
    solver = _solver.Solver.create(fields, X0s, spec, "lm", d.dt, W)
    pr = jax.tree.map(lambda a: a[0], solver.problem(sharp))
    P = len(spec.names)
    W, nx = solver.X0.shape[1], solver.X0.shape[2]
    Lp = np.linalg.cholesky(np.asarray(pr.prior_prec) + 0 * np.eye(P))

    @jax.jit
    def res(x):
        z, X0 = x[:P], x[P:].reshape(W, nx)
        r = _lm.residuals(z, X0, pr, spec).ravel()
        return jnp.concatenate([r, Lp.T @ (z - pr.z_prior)])

    x0 = np.concatenate([np.asarray(solver.z[0]), np.asarray(solver.X0[0]).ravel()])
    fun = lambda x: np.asarray(res(jnp.asarray(x)))  # noqa: E731
    fun(x0)  # compile outside the timing
    t0 = time.perf_counter()
    out = least_squares(fun, x0, jac="2-point", method="trf", x_scale="jac", xtol=1e-10,
                        ftol=1e-10, gtol=1e-10, max_nfev=200)
    dt = time.perf_counter() - t0
    z = out.x[:P]
    vals = {n: float(solver.fields["refs"][0][i] * np.exp(z[i]))
            for i, n in enumerate(spec.names)}
    return {"time": dt, "njev": int(out.njev), "nfev": int(out.nfev),
            "cost": float(out.cost), "values": vals, "status": int(out.status),
            "n_unknowns": int(x0.size)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", choices=("paper", "rolling"), default="paper")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    if args.cold_child:
        print(json.dumps(cold_once(args.model)))
        return
    cold = []
    for _ in range(args.repeat):
        out = subprocess.run([sys.executable, __file__, "--cold-child", "--model", args.model],
                             capture_output=True, text=True, check=True)
        cold.append(json.loads(out.stdout.strip().splitlines()[-1]))
    logs = [make_log(args.model, s) for s in range(args.repeat + 1)]
    idf.fit(logs[0])  # warm-up (compiles)
    warm = []
    for lg in logs[1:]:
        t0 = time.perf_counter()
        r = idf.fit(lg)
        warm.append({"time": time.perf_counter() - t0, "iterations": r.fit["iterations"]})
    # steady-state cost of one LM iteration (Jacobian of all windows + Schur step)
    ours = idf.fit(logs[1])
    sp = scipy_fit(logs[1], args.model)
    per_it = [w["time"] / w["iterations"] for w in warm]
    rel = {k: abs(sp["values"][k] / ours.fit["fitted_values"][k] - 1) for k in sp["values"]}
    res = {
        "model": args.model, "log": f"{DURATION:g} s at {RATE:g} Hz, {int(DURATION * RATE)} samples",
        "cold_s": [c["time"] for c in cold], "cold_iterations": [c["iterations"] for c in cold],
        "warm_s": [w["time"] for w in warm], "warm_iterations": [w["iterations"] for w in warm],
        "warm_s_per_iteration": per_it,
        "scipy": sp, "scipy_vs_ours_max_rel_param_diff": max(rel.values()),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}",
        "jax": jax.__version__,
    }
    med = statistics.median
    print(f"model {args.model}, {res['log']}")
    print(f"cold fit : median {med(res['cold_s']):.2f} s  ({res['cold_s']}), iterations {res['cold_iterations']}")
    print(f"warm fit : median {med(res['warm_s']):.3f} s  ({[round(x, 3) for x in res['warm_s']]}), "
          f"iterations {res['warm_iterations']}, {1e3 * med(per_it):.1f} ms/iteration")
    print(f"scipy least_squares 2-point: {sp['time']:.2f} s, {sp['njev']} Jacobians of "
          f"{sp['n_unknowns']} columns ({sp['nfev'] + sp['njev'] * sp['n_unknowns']} residual "
          f"evaluations), status {sp['status']}, max rel. parameter difference vs ours "
          f"{res['scipy_vs_ours_max_rel_param_diff']:.2e}")
    print(f"speed-up (scipy time / our warm median): {sp['time'] / med(res['warm_s']):.1f}x")
    print(res["machine"], "jax", res["jax"])
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
