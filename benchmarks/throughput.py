"""Throughput of the batched forward simulation, against numpy, solve_ivp and a C yardstick.

Robot-steps per second of ``mecanum_jax.montecarlo.rollout`` (RK4, dt = 1e-3, the paper's model
and the rolling model, the paper's robot), batch sizes 1 .. 1M, float32 and float64, compile time
apart. Torques are a per-robot function of time, ``tau_i(t) = a sum_j sin(w_j t + phi_jib)`` with
three frequencies and per-robot phases, evaluated by every implementation as
``a sum_j (sin(w_j t) cos(phi) + cos(w_j t) sin(phi))`` (sin and cos of ``w_j t`` once per stage,
shared by all robots), so no torque array is stored. All implementations run the same model,
integrator and torque; the C and JAX final states are compared to check it.

Baselines, measured in the same run:

* numpy, vectorised over robots (structure of arrays, the same RK4);
* ``scipy.integrate.solve_ivp`` per robot, with the tolerance that matches the error of RK4 at
  dt = 1e-3 (found by a sweep), compared per simulated robot-second;
* C (``benchmarks/c_yardstick.c``), built here with ``gcc -O3 -march=native -ffast-math
  -fopenmp``, structure of arrays, robots in the inner loop, on all cores.

Closed loop (``--no-closed`` skips it): the computed-torque controller
``montecarlo.ComputedTorque`` (3.28) on the Section 5 line and on a figure eight with turning,
the controller's model the plant's, gains 5 and 50 1/s, torques clipped at 1 N m, every robot
starting a few millimetres off the reference; JAX against the same controller in C
(``-DCLOSED=1``, the reference tabulated per half step as ``rollout`` does), final states
compared.

Then the sensitivities of a 10 s, 1 kHz rollout (one robot, float64): forward-mode gradient with
respect to (A, B, C, f) and reverse-mode gradient with respect to a whole torque sequence, with
and without rematerialisation (time and XLA's temp-buffer size).

Run: ``python benchmarks/throughput.py [--quick] [--json out.json]``. On a CPU the script splits
the host into one XLA device per core (``--xla_force_host_platform_device_count``); on a GPU JAX
picks the GPU(s) and the same code runs (the C and numpy baselines still run on the host).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

FREQ = (0.3, 0.7, 1.3)
AMP = 0.05
DT = 1e-3
HERE = os.path.dirname(os.path.abspath(__file__))


VECTOR_WIDTH = 512  # --vector-width


def _avx512() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return any(line.startswith("flags") and " avx512f" in line for line in f)
    except OSError:
        return False


def _setup_devices():
    """One XLA CPU device per core, and 512-bit vectors on an AVX-512 CPU (as ``mecanum-jax
    montecarlo`` does; ``--vector-width 256`` measures XLA's default), unless XLA_FLAGS says."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        flags = f"{flags} --xla_force_host_platform_device_count={os.cpu_count()}"
    if "xla_cpu_prefer_vector_width" not in flags and _avx512():
        flags = f"{flags} --xla_cpu_prefer_vector_width={VECTOR_WIDTH}"
    os.environ["XLA_FLAGS"] = flags.strip()


def phases(b: int, seed: int = 0):
    import numpy as np

    return np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, (3, 4, b))


# --------------------------------------------------------------------------- JAX
def jax_case(b, n_steps, dtype, model, shard, repeats):
    """(compile seconds, best run seconds, final state) of one rollout configuration."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc

    ph = phases(b)
    args = (jnp.asarray(np.cos(ph), dtype), jnp.asarray(np.sin(ph), dtype))
    p = mj.ModelParams.paper().astype(dtype)
    s0 = mj.State.zeros(dtype)
    fr = jnp.asarray(FREQ, dtype)

    def run():
        r = mc.rollout(p, s0, _soa_torque, DT, n_steps, n_robots=b, model=model, tau_args=(fr, *args),
                       batched_tau=True, execution=mc.Execution(shard=shard))
        return jax.block_until_ready(r)

    return _timed(run, repeats)


def _timed(run, repeats):
    """(compile seconds, best of ``repeats`` seconds after a first call, final state)."""
    t0 = time.perf_counter()
    r = run()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = run()
        times.append(time.perf_counter() - t0)
    best = min(times)
    return max(first - best, 0.0), best, r.final


def _soa_torque(t, y, args):
    """Torques (4, B) at time t; args = (freqs (3,), cos(phi) (3, 4, B), sin(phi) (3, 4, B))."""
    import jax.numpy as jnp

    fr, cph, sph = args
    w = 2.0 * math.pi * fr * t
    s, c = AMP * jnp.sin(w), AMP * jnp.cos(w)
    # an explicit sum over j: XLA:CPU vectorises adds of (4, B) arrays better than a reduction
    return sum(s[j] * cph[j] + c[j] * sph[j] for j in range(len(FREQ)))


def jax_cost(b, dtype, model, ref_name=None, n_steps=10):
    """XLA's cost analysis per robot-step of one device's program (flops, transcendentals,
    bytes accessed): the open loop, or the closed loop on ``ref_name``."""
    import dataclasses

    import jax
    import jax.numpy as jnp
    import numpy as np

    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc

    ex = mc.Execution(shard=False)
    if ref_name is None:
        ph = phases(b)
        args = (jnp.asarray(FREQ, dtype), jnp.asarray(np.cos(ph), dtype), jnp.asarray(np.sin(ph), dtype))
        s0 = jax.tree.map(lambda x: jnp.broadcast_to(x, (b, *x.shape)), mj.State.zeros(dtype))

        def fn(s0):
            return mc.rollout(mj.ModelParams.paper().astype(dtype), s0, _soa_torque, DT, n_steps, model=model,
                              tau_args=args, batched_tau=True, execution=ex).final
    else:
        p, ctrl, s0 = closed_setup(b, dtype, ref_name)
        ctrl = dataclasses.replace(ctrl, model=model)

        def fn(s0):
            return mc.rollout(p, s0, ctrl, DT, n_steps, model=model, execution=ex).final

    ca = jax.jit(fn).lower(s0).compile().cost_analysis()
    ca = ca[0] if isinstance(ca, list) else ca
    # XLA counts a while loop's body once: per robot, that is one step
    return {k: float(ca.get(k, math.nan)) / b for k in ("flops", "transcendentals", "bytes accessed")}


# --------------------------------------------------------------------------- closed loop
REFS = ("line", "eight")


def closed_setup(b, dtype, ref_name, seed=0):
    """(plant params, controller, initial states (robot index leading)) of the closed-loop rows."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc

    p = mj.ModelParams.paper().astype(dtype)
    ref = mc.Line() if ref_name == "line" else mc.FigureEight(size=1.0, turn=0.5)
    ref = jax.tree.map(lambda x: jnp.asarray(x, dtype), ref)
    s0 = mc.reference_state(p, ref, 0.0, dtype)
    off = np.random.default_rng(seed).uniform(-0.01, 0.01, (2, b))  # a few millimetres off
    s0 = mj.State(jnp.broadcast_to(s0.phi, (b, 4)), jnp.broadcast_to(s0.dphi, (b, 4)),
                  s0.x_S + jnp.asarray(off[0], dtype), s0.y_S + jnp.asarray(off[1], dtype),
                  jnp.broadcast_to(s0.beta, (b,)))
    return p, mc.ComputedTorque(p, ref, jnp.asarray(5.0, dtype), jnp.asarray(50.0, dtype),
                                jnp.asarray(1.0, dtype), "paper"), s0


def jax_closed_case(b, n_steps, dtype, model, ref_name, shard, repeats):
    """(compile seconds, best run seconds, final state) of one closed-loop rollout."""
    import dataclasses

    import jax

    from mecanum_jax import montecarlo as mc

    p, ctrl, s0 = closed_setup(b, dtype, ref_name)
    ctrl = dataclasses.replace(ctrl, model=model)

    def run():
        r = mc.rollout(p, s0, ctrl, DT, n_steps, model=model, execution=mc.Execution(shard=shard))
        return jax.block_until_ready(r)

    return _timed(run, repeats)


def c_closed_files(b, n_steps, ref_name, tmp):
    """The reference table (float64, computed by the controller's own ``time_table``) and the
    initial states, as files for ``c_yardstick -DCLOSED=1``."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    _, ctrl, s0 = closed_setup(b, np.float64, ref_name)
    t_half = (0.5 * jnp.arange(2 * n_steps + 3, dtype=jnp.float64)) * DT
    table = jnp.concatenate(jax.vmap(ctrl.time_table)(t_half), axis=1)  # (rows, 12)
    paths = (os.path.join(tmp, f"tab_{ref_name}_{n_steps}.bin"), os.path.join(tmp, f"st_{ref_name}_{b}.bin"))
    np.asarray(table, np.float64).tofile(paths[0])
    st = np.concatenate([np.asarray(s0.phi).T, np.asarray(s0.dphi).T, np.asarray(s0.x_S)[None],
                         np.asarray(s0.y_S)[None], np.asarray(s0.beta)[None]])
    st.astype(np.float64).tofile(paths[1])
    return paths


def c_closed_case(exe, b, n_steps, files, threads, repeats):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PROC_BIND="false")
    best, final = math.inf, None
    for _ in range(repeats):
        out = subprocess.run([exe, files[0], str(b), str(n_steps), repr(DT), files[1]], check=True,
                             capture_output=True, text=True, env=env).stdout.split()
        best = min(best, float(out[0]))
        final = [float(v) for v in out[1:9]]
    return best, final


def _agree(final, c_final):
    import numpy as np

    jf = np.asarray([final.x_S[0], final.y_S[0], final.beta[0], final.dphi[0, 0], final.x_S[-1],
                     final.y_S[-1], final.beta[-1], final.dphi[-1, 0]], float)
    return float(np.max(np.abs(jf - np.asarray(c_final)) / (np.abs(jf) + 1e-6)))


# --------------------------------------------------------------------------- numpy
def numpy_case(b, n_steps, dtype, model):
    """Seconds of n_steps of the same RK4, vectorised over robots in numpy."""
    import numpy as np

    dt_ = np.dtype(dtype)
    ph = phases(b)
    cph, sph = np.cos(ph).astype(dt_), np.sin(ph).astype(dt_)
    A, B_, C, f, k, s, g = 1.125e-3, 0.0734 * 0.0025 / (16 * 0.253**2), 5e-4, 0.002, 0.05, 0.253, 9.81
    m_pc = 8 * A / k**2
    nf = dt_.type(m_pc * g / 4 * f)
    l1, l3, l4 = 2 * A + C, 4 * B_ + C, C
    m_e, i_e = 4 * l1 / k**2, 4 * s**2 * l3 / k**2
    c = [dt_.type(v) for v in (1 / (4 * l1), 1 / (4 * l3), 1 / (4 * l4), k / 4, k / (4 * s), k, s,
                               m_pc, m_e, i_e)]
    i1, i3, i4, k4, k4s, kk, ss, mpc, me, ie = c
    y = np.zeros((11, b), dt_)

    def rates(y, t):
        w = 2 * np.pi * np.asarray(FREQ) * t
        S, Co = (AMP * np.sin(w)).astype(dt_), (AMP * np.cos(w)).astype(dt_)
        tau = np.einsum("j,jwb->wb", S, cph) + np.einsum("j,jwb->wb", Co, sph)
        d = y[4:8]
        q = tau - nf * (2 / (1 + np.exp(-10 * d)) - 1)
        u1, u2 = q[0] + q[1] + q[2] + q[3], -q[0] + q[1] + q[2] - q[3]
        u3, u4 = -q[0] + q[1] - q[2] + q[3], q[0] + q[1] - q[2] - q[3]
        vx, vy = k4 * (d[0] + d[1] + d[2] + d[3]), k4 * (-d[0] + d[1] + d[2] - d[3])
        om = k4s * (-d[0] + d[1] - d[2] + d[3])
        out = np.empty_like(y)
        if model == "paper":
            a1, a2, a3, a4 = u1 * i1, u2 * i1, u3 * i3, u4 * i4
            out[4], out[5] = a1 - a2 - a3 + a4, a1 + a2 + a3 + a4
            out[6], out[7] = a1 + a2 - a3 - a4, a1 - a2 + a3 - a4
        else:
            ax, ay = (u1 / kk + mpc * om * vy) / me, (u2 / kk - mpc * om * vx) / me
            aw = ss * u3 / kk / ie
            out[4], out[5] = (ax - ay - aw * ss) / kk, (ax + ay + aw * ss) / kk
            out[6], out[7] = (ax + ay - aw * ss) / kk, (ax - ay + aw * ss) / kk
        sb, cb = np.sin(y[10]), np.cos(y[10])
        out[0:4] = d
        out[8], out[9], out[10] = vx * cb - vy * sb, vx * sb + vy * cb, om
        return out

    h = dt_.type(DT)
    t0 = time.perf_counter()
    for n in range(n_steps):
        t = n * DT
        k1 = rates(y, t)
        k2 = rates(y + h / 2 * k1, t + DT / 2)
        k3 = rates(y + h / 2 * k2, t + DT / 2)
        k4_ = rates(y + h * k3, t + DT)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4_)
    return time.perf_counter() - t0, y


# --------------------------------------------------------------------------- C
def build_c(tmp):
    """Compile the C yardsticks; returns {(dtype, model[, "closed"]): path} or {} without gcc."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return {}
    out = {}
    for real, dname in (("float", "float32"), ("double", "float64")):
        for rolling, model in ((0, "paper"), (1, "rolling")):
            for closed in (0, 1):
                exe = os.path.join(tmp, f"cy_{real}_{model}_{closed}")
                cmd = [gcc, "-O3", "-march=native", "-ffast-math", "-fopenmp", f"-DREAL={real}",
                       f"-DROLLING={rolling}", f"-DCLOSED={closed}", os.path.join(HERE, "c_yardstick.c"),
                       "-o", exe, "-lm"]
                subprocess.run(cmd, check=True, capture_output=True, text=True)
                out[(dname, model) if not closed else (dname, model, "closed")] = exe
    return out


def c_case(exe, b, n_steps, tmp, threads, repeats):
    import numpy as np

    path = os.path.join(tmp, f"ph_{b}.bin")
    if not os.path.exists(path):
        ph = phases(b)
        np.concatenate([np.cos(ph).ravel(), np.sin(ph).ravel()]).astype(np.float64).tofile(path)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PROC_BIND="false")
    best, final = math.inf, None
    for _ in range(repeats):
        out = subprocess.run([exe, path, str(b), str(n_steps), repr(DT)], check=True,
                             capture_output=True, text=True, env=env).stdout.split()
        best = min(best, float(out[0]))
        final = [float(v) for v in out[1:9]]
    return best, final


# --------------------------------------------------------------------------- solve_ivp
def ivp_case(model, duration, n_robots=2):
    """Per-robot solve_ivp at the tolerance matching RK4 dt=1e-3; returns a dict."""
    import jax.numpy as jnp
    import numpy as np
    from scipy.integrate import solve_ivp

    import mecanum_jax as mj

    p = mj.ModelParams.paper()
    ph = phases(n_robots, seed=1)
    cph, sph = np.cos(ph), np.sin(ph)
    w = 2 * np.pi * np.asarray(FREQ)
    n = int(round(duration / DT))

    def tau_np(t, r):
        return AMP * (np.sin(w * t) @ cph[:, :, r] + np.cos(w * t) @ sph[:, :, r])

    def rk4(dt):
        ms = [mj.Multisine(jnp.full((4, 3), AMP), jnp.asarray(FREQ), jnp.asarray(ph[:, :, r].T),
                           jnp.zeros(4)) for r in range(n_robots)]
        out = []
        for m in ms:
            tr = mj.simulate(p, mj.State.zeros(jnp.float64), m, dt, int(round(duration / dt)),
                             model=model, save_every=int(round(duration / dt)))
            out.append([float(tr.x_S[-1]), float(tr.y_S[-1])])
        return np.asarray(out)

    ref = rk4(DT / 20)  # RK4 converged (error ~1e-16 relative)
    err_rk4 = float(np.max(np.hypot(*(rk4(DT) - ref).T)))

    # a numpy right-hand side (the jitted JAX one costs ~30 us a call in dispatch alone)
    fn = _np_field(model, p)

    best = None
    for method in ("RK45", "DOP853"):
        for rtol in (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
            t0 = time.perf_counter()
            errs, nfev = [], 0
            for r in range(n_robots):
                sol = solve_ivp(lambda t, y, r=r: fn(y, tau_np(t, r)), (0.0, duration), np.zeros(11),
                                method=method, rtol=rtol, atol=rtol * 1e-3)
                errs.append(math.hypot(sol.y[8, -1] - ref[r, 0], sol.y[9, -1] - ref[r, 1]))
                nfev += sol.nfev
            el = (time.perf_counter() - t0) / n_robots
            err = max(errs)
            if err <= err_rk4:
                cand = {"method": method, "rtol": rtol, "err": err, "s_per_robot": el,
                        "nfev": nfev / n_robots}
                if best is None or el < best["s_per_robot"]:
                    best = cand
                break
    return {"err_rk4": err_rk4, "duration": duration, "best": best, "n_steps": n}


def _np_field(model, p):
    import numpy as np

    A, B_, C, f = float(p.A), float(p.B), float(p.C), float(p.f)
    k, s, g = float(p.R + p.r), float(p.sx + p.sy), float(p.g)
    m_pc = 8 * A / k**2
    nf = m_pc * g / 4 * f
    l1, l3, l4 = 2 * A + C, 4 * B_ + C, C
    m_e, i_e = 4 * l1 / k**2, 4 * s**2 * l3 / k**2

    def fn(y, tau):
        d = y[4:8]
        q = tau - nf * np.tanh(5.0 * d)
        u1, u2 = q[0] + q[1] + q[2] + q[3], -q[0] + q[1] + q[2] - q[3]
        u3, u4 = -q[0] + q[1] - q[2] + q[3], q[0] + q[1] - q[2] - q[3]
        vx, vy = k / 4 * (d[0] + d[1] + d[2] + d[3]), k / 4 * (-d[0] + d[1] + d[2] - d[3])
        om = k / (4 * s) * (-d[0] + d[1] - d[2] + d[3])
        if model == "paper":
            a1, a2, a3, a4 = u1 / (4 * l1), u2 / (4 * l1), u3 / (4 * l3), u4 / (4 * l4)
            dd = (a1 - a2 - a3 + a4, a1 + a2 + a3 + a4, a1 + a2 - a3 - a4, a1 - a2 + a3 - a4)
        else:
            ax, ay = (u1 / k + m_pc * om * vy) / m_e, (u2 / k - m_pc * om * vx) / m_e
            aw = s * u3 / k / i_e
            dd = ((ax - ay - aw * s) / k, (ax + ay + aw * s) / k, (ax + ay - aw * s) / k,
                  (ax - ay + aw * s) / k)
        sb, cb = math.sin(y[10]), math.cos(y[10])
        return np.array([*d, *dd, vx * cb - vy * sb, vx * sb + vy * cb, om])

    return fn


# --------------------------------------------------------------------------- sensitivities
def sensitivities(duration, repeats):
    """Gradient costs of a `duration` s, 1 kHz rollout of one robot (float64, paper model)."""
    import jax
    import jax.numpy as jnp

    import mecanum_jax as mj

    n = int(round(duration / DT))
    p0 = mj.ModelParams.paper()
    m = mj.multisine(jax.random.key(0), amplitude=0.1, dtype=jnp.float64)
    s0 = mj.State.zeros(jnp.float64)

    def loss_p(theta):
        p = p0.replace(A=theta[0], B=theta[1], C=theta[2], f=theta[3])
        tr = mj.simulate(p, s0, m, DT, n)
        return jnp.mean(tr.x_S**2 + tr.y_S**2 + tr.beta**2)

    theta = jnp.asarray([p0.A, p0.B, p0.C, p0.f], jnp.float64)
    taus = jax.vmap(m)(DT * jnp.arange(n, dtype=jnp.float64))  # (n, 4) held torques

    def loss_tau(tau_seq, remat):
        tr = mj.simulate(p0, s0, tau_seq, DT, n, remat=remat, save_every=n)
        return (tr.x_S[-1] - 0.3) ** 2 + (tr.y_S[-1] + 0.1) ** 2 + tr.beta[-1] ** 2

    def timed(f, *a):
        c = jax.jit(f).lower(*a).compile()
        jax.block_until_ready(c(*a))
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(c(*a))
            best = min(best, time.perf_counter() - t0)
        mem = c.memory_analysis()
        return best, getattr(mem, "temp_size_in_bytes", math.nan) if mem is not None else math.nan

    out = {"duration": duration}
    out["rollout_s"], _ = timed(loss_p, theta)
    out["jacfwd_s"], _ = timed(jax.jacfwd(loss_p), theta)
    out["rollout_tau_s"], out["rollout_tau_mem"] = timed(lambda t: loss_tau(t, False), taus)
    for remat in (False, True):
        t, mem = timed(jax.grad(lambda t, r=remat: loss_tau(t, r)), taus)
        out[f"grad_tau_remat{int(remat)}_s"], out[f"grad_tau_remat{int(remat)}_mem"] = t, mem
    g0 = jax.jit(jax.grad(lambda t: loss_tau(t, False)))(taus)
    g1 = jax.jit(jax.grad(lambda t: loss_tau(t, True)))(taus)
    out["remat_max_rel_diff"] = float(jnp.max(jnp.abs(g0 - g1)) / jnp.max(jnp.abs(g0)))
    return out


# --------------------------------------------------------------------------- main
def closed_rows(args, res, sizes, steps_for, devs, c_exes, tmp, threads, repeats):
    """The closed-loop rows (B >= 10,000) beside the open-loop rows of the same run."""
    import numpy as np

    print("\nclosed loop, computed torque (3.28); ratios against the open-loop rows of this run", flush=True)
    open_best = {}
    for r in res["rows"]:
        key = (r["impl"].split()[0], r["dtype"], r["model"], r["B"])
        open_best[key] = max(open_best.get(key, 0.0), r["msteps"])
    for dtype_name in ("float32", "float64"):
        dtype = np.float32 if dtype_name == "float32" else np.float64
        for model in ("paper", "rolling"):
            for b in [b for b in sizes if b >= 10_000]:
                n = steps_for(b)
                for ref in REFS:
                    shard = len(devs) > 1
                    comp, run, final = jax_closed_case(b, n, dtype, model, ref, shard, repeats)
                    jm = b * n / run / 1e6
                    row = dict(impl=f"jax closed {ref}", dtype=dtype_name, model=model, B=b, steps=n,
                               compile_s=comp, run_s=run, msteps=jm, devices=len(devs))
                    line = f"{row['impl']:<28}{dtype_name:<9}{model:<9}{b:>9}{n:>7}{comp:>11.2f}{jm:>17.2f}"
                    jo = open_best.get(("jax", dtype_name, model, b))
                    if jo:
                        row["vs_jax_open"] = jm / jo
                        line += f"   {jm / jo:.0%} of JAX open"
                    print(line, flush=True)
                    res["rows"].append(row)
                    exe = c_exes.get((dtype_name, model, "closed"))
                    if exe is None:
                        continue
                    files = c_closed_files(b, n, ref, tmp)
                    for th in sorted({threads, 1}, reverse=True):
                        c_s, c_final = c_closed_case(exe, b, n, files, th, repeats)
                        cm = b * n / c_s / 1e6
                        crow = dict(impl=f"C closed {ref} {th} thr", dtype=dtype_name, model=model, B=b,
                                    steps=n, run_s=c_s, msteps=cm, rel_diff_vs_jax=_agree(final, c_final))
                        co = open_best.get(("C", dtype_name, model, b))  # the best C open-loop row
                        line = (f"{crow['impl']:<28}{dtype_name:<9}{model:<9}{b:>9}{n:>7}{'':>11}{cm:>17.2f}"
                                f"   JAX/C {jm / cm:.0%}")
                        if co:
                            crow["vs_c_open"] = cm / co
                            line += f", {cm / co:.0%} of best C open"
                        print(line + f" (final state vs JAX: rel diff {crow['rel_diff_vs_jax']:.1e})", flush=True)
                        res["rows"].append(crow)



def machine_info():
    info = {"python": sys.version.split()[0], "platform": platform.platform(), "nproc": os.cpu_count()}
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        info["cpu"] = next((ln.split(":", 1)[1].strip() for ln in lscpu.splitlines()
                            if ln.startswith("Model name")), "?")
        info["avx512"] = "avx512f" in lscpu
    except OSError:
        pass
    return info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes and few steps (< 3 min)")
    ap.add_argument("--sizes", default=None, help="comma-separated batch sizes")
    ap.add_argument("--steps-budget", type=float, default=2e7, help="robot-steps per JAX timing")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-c", action="store_true")
    ap.add_argument("--no-numpy", action="store_true")
    ap.add_argument("--no-ivp", action="store_true")
    ap.add_argument("--no-grad", action="store_true")
    ap.add_argument("--no-open", action="store_true", help="skip the open-loop rows")
    ap.add_argument("--no-closed", action="store_true", help="skip the closed-loop rows")
    ap.add_argument("--json", default=None, help="write all results to this file")
    ap.add_argument("--vector-width", type=int, choices=(256, 512), default=512,
                    help="XLA:CPU's preferred vector width on an AVX-512 CPU (XLA's default: 256)")
    args = ap.parse_args(argv)
    global VECTOR_WIDTH
    VECTOR_WIDTH = args.vector_width
    _setup_devices()
    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)  # a script: float64 runs need it; float32 stays float32
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else (
        [1, 100, 10_000, 100_000] if args.quick else [1, 100, 10_000, 100_000, 1_000_000])
    budget = 2e6 if args.quick else args.steps_budget
    repeats = 2 if args.quick else args.repeats
    devs = jax.devices()
    res = {"machine": machine_info(), "jax": jax.__version__, "devices": [str(d) for d in devs],
           "xla_flags": os.environ.get("XLA_FLAGS", ""),
           "platform": devs[0].platform, "argv": sys.argv, "rows": []}
    print(f"jax {jax.__version__}, {len(devs)} x {devs[0].platform} ({devs[0].device_kind}); "
          f"{res['machine']}; XLA_FLAGS={res['xla_flags']}", flush=True)
    tmp = tempfile.mkdtemp(prefix="mj_bench_")
    c_exes = {} if args.no_c else build_c(tmp)
    threads = os.cpu_count()

    def steps_for(b):
        return int(min(2000, max(50, budget // b)))

    print(f"\n{'impl':<28}{'dtype':<9}{'model':<9}{'B':>9}{'steps':>7}{'compile s':>11}"
          f"{'M robot-steps/s':>17}", flush=True)
    for dtype_name in ("float32", "float64"):
        for model in ("paper", "rolling"):
            dtype = np.float32 if dtype_name == "float32" else np.float64
            for b in [] if args.no_open else sizes:
                n = steps_for(b)
                modes = [(False, "jax 1 device")]
                if len(devs) > 1 and b >= 1000:
                    modes.append((True, f"jax {len(devs)} devices"))
                jax_final = None
                for shard, label in modes:
                    comp, run, final = jax_case(b, n, dtype, model, shard, repeats)
                    jax_final = final
                    row = dict(impl=label, dtype=dtype_name, model=model, B=b, steps=n,
                               compile_s=comp, run_s=run, msteps=b * n / run / 1e6)
                    res["rows"].append(row)
                    print(f"{label:<28}{dtype_name:<9}{model:<9}{b:>9}{n:>7}{comp:>11.2f}"
                          f"{row['msteps']:>17.2f}", flush=True)
                for th in sorted({threads, 1}, reverse=True):
                    if (dtype_name, model) not in c_exes or b < 10_000:
                        break
                    c_s, c_final = c_case(c_exes[(dtype_name, model)], b, n, tmp, th, repeats)
                    jf = np.asarray([jax_final.x_S[0], jax_final.y_S[0], jax_final.beta[0],
                                     jax_final.dphi[0, 0], jax_final.x_S[-1], jax_final.y_S[-1],
                                     jax_final.beta[-1], jax_final.dphi[-1, 0]], float)
                    agree = float(np.max(np.abs(jf - np.asarray(c_final)) / (np.abs(jf) + 1e-6)))
                    row = dict(impl=f"C {th} thread{'s' if th > 1 else ''}", dtype=dtype_name,
                               model=model, B=b, steps=n, run_s=c_s, msteps=b * n / c_s / 1e6, rel_diff_vs_jax=agree)
                    res["rows"].append(row)
                    print(f"{row['impl']:<28}{dtype_name:<9}{model:<9}{b:>9}{n:>7}{'':>11}"
                          f"{row['msteps']:>17.2f}   (final state vs JAX: rel diff {agree:.1e})",
                          flush=True)
                if not args.no_numpy and b in (10_000, 100_000):
                    nn = max(5, n // 10)
                    np_s, _ = numpy_case(b, nn, dtype, model)
                    row = dict(impl="numpy", dtype=dtype_name, model=model, B=b, steps=nn,
                               run_s=np_s, msteps=b * nn / np_s / 1e6)
                    res["rows"].append(row)
                    print(f"{'numpy':<28}{dtype_name:<9}{model:<9}{b:>9}{nn:>7}{'':>11}"
                          f"{row['msteps']:>17.2f}", flush=True)
    if not args.no_closed:
        closed_rows(args, res, sizes, steps_for, devs, c_exes, tmp, threads, repeats)
    if not args.no_ivp:
        res["ivp"] = {}
        for model in ("paper", "rolling"):
            iv = ivp_case(model, 2.0 if args.quick else 10.0)
            res["ivp"][model] = iv
            b = iv["best"]
            if b is None:
                print(f"solve_ivp {model}: no tolerance reached RK4's error {iv['err_rk4']:.1e}")
            else:
                rs = iv["duration"] / b["s_per_robot"]
                print(f"solve_ivp {model}: {b['method']} rtol={b['rtol']:g} error {b['err']:.1e} "
                      f"(RK4 dt=1e-3: {iv['err_rk4']:.1e}), {b['s_per_robot']:.3f} s per robot "
                      f"for {iv['duration']} s = {rs:.1f} robot-s/s", flush=True)
    if not args.no_grad:
        sg = sensitivities(1.0 if args.quick else 10.0, repeats)
        res["sensitivities"] = sg
        print(f"\nsensitivities, {sg['duration']} s at 1 kHz, one robot, float64:")
        print(f"  rollout {sg['rollout_s'] * 1e3:.1f} ms; jacfwd wrt (A,B,C,f) "
              f"{sg['jacfwd_s'] * 1e3:.1f} ms = {sg['jacfwd_s'] / sg['rollout_s']:.2f}x")
        r0 = sg["rollout_tau_s"]
        for remat in (0, 1):
            t, mem = sg[f"grad_tau_remat{remat}_s"], sg[f"grad_tau_remat{remat}_mem"]
            print(f"  grad wrt torque sequence, remat={bool(remat)}: {t * 1e3:.1f} ms = {t / r0:.2f}x "
                  f"the rollout ({r0 * 1e3:.1f} ms); XLA temp buffers {mem / 2**20:.2f} MiB")
        print(f"  remat vs not: max rel diff {sg['remat_max_rel_diff']:.1e}")
    shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1, default=str)
    return res


if __name__ == "__main__":
    main()
