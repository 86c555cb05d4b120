"""Robot-steps per second of the user-facing ``jax.vmap(simulate)``,
beside ``montecarlo.rollout`` (the structure-of-arrays batch path) in the same run.

Run: python benchmarks/simulate_vmap.py [--robots 10000] [--steps 500]
Torques: a per-robot function of time (two sinusoids with per-robot phases), RK4, dt = 1e-3.
Compile time is measured apart (``lower().compile()``); the best of 3 runs is reported.
"""

import argparse
import time


def bench(dtype_name: str, robots: int, steps: int):
    import jax

    if dtype_name == "float64":
        jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc

    dtype = jnp.float32 if dtype_name == "float32" else jnp.float64
    p = mj.ModelParams.paper().astype(dtype)

    def tau(t, state, ph):
        return 0.05 * jnp.sin(2.0 * t + ph) + 0.02 * jnp.sin(5.0 * t + 2.0 * ph)

    ph = jax.random.uniform(jax.random.key(0), (robots, 4), dtype, 0.0, 6.28)
    s0 = jax.tree.map(lambda x: jnp.broadcast_to(x, (robots, *x.shape)), mj.State.zeros(dtype))
    rows = []
    for model in ("paper", "rolling"):
        f = jax.jit(jax.vmap(lambda s, a, m=model: mj.simulate(p, s, tau, 1e-3, steps, model=m, save_every=steps,
                                                               tau_args=a).x_S[-1]))
        t0 = time.perf_counter()
        c = f.lower(s0, ph).compile()
        t_compile = time.perf_counter() - t0
        c(s0, ph).block_until_ready()
        best = min(_time(lambda c=c: c(s0, ph).block_until_ready()) for _ in range(3))

        def roll(m=model):
            return mc.rollout(p, s0, tau, 1e-3, steps, model=m, tau_args=ph).final.x_S.block_until_ready()

        roll()
        best_r = min(_time(roll) for _ in range(3))
        rows.append((dtype_name, model, robots, steps, t_compile, robots * steps / best / 1e6,
                     robots * steps / best_r / 1e6))
    return rows


def _time(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    import subprocess
    import sys

    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=10000)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--dtype", choices=("float32", "float64"), default=None)
    args = ap.parse_args()
    if args.dtype is None:  # each precision in its own process (x64 is process-wide)
        print("| dtype | model | robots | steps | compile (s) | vmap(simulate) M/s | rollout M/s |")
        print("|---|---|---|---|---|---|---|")
        for d in ("float32", "float64"):
            subprocess.run([sys.executable, __file__, "--dtype", d, "--robots", str(args.robots),
                            "--steps", str(args.steps)], check=True)
    else:
        import jax

        for r in bench(args.dtype, args.robots, args.steps):
            print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.2f} | {r[5]:.2f} | {r[6]:.2f} |")
        print(f"<!-- device: {jax.devices()[0].device_kind} -->")
