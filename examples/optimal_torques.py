"""Differentiable pipeline: optimise a torque sequence through `simulate` with optax so the
robot reaches a target pose (x_S, y_S, beta) at t = T, with a small effort penalty.

Run: python examples/optimal_torques.py [--steps N]   (200 Adam steps by default)
"""

import argparse

import jax
import jax.numpy as jnp
import optax

import mecanum_jax as mj

jax.config.update("jax_enable_x64", True)

P = mj.ModelParams.paper()
DT, N_CTRL, CTRL_DT = 1e-3, 40, 0.05  # 40 torque samples held 50 ms each: 2 s
TARGET = jnp.array([0.3, 0.2, 0.5])  # x_S [m], y_S [m], beta [rad]


def final_pose(u):
    tr = mj.simulate(P, mj.State.zeros(), u, DT, sample_dt=CTRL_DT, model="rolling",
                     hold="linear", save_every=100, remat=True)
    return jnp.stack([tr.x_S[-1], tr.y_S[-1], tr.beta[-1]]), tr.v_world[-1]


def loss(u):
    pose, vel = final_pose(u)
    return jnp.sum((pose - TARGET) ** 2) + 0.1 * jnp.sum(vel**2) + 1e-3 * jnp.mean(u**2)


def optimise(steps=200, lr=1e-2):
    u = jnp.zeros((N_CTRL + 1, 4))
    opt = optax.adam(lr)
    state = opt.init(u)

    @jax.jit
    def update(u, state):
        value, g = jax.value_and_grad(loss)(u)
        upd, state = opt.update(g, state, u)
        return optax.apply_updates(u, upd), state, value

    for i in range(steps):
        u, state, value = update(u, state)
        if i % 50 == 0:
            print(f"step {i:4d}  loss {float(value):.3e}")
    return u


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200, metavar="N", help="Adam steps (default 200)")
    u = optimise(steps=ap.parse_args().steps)
    pose, _ = final_pose(u)
    print("final pose", pose, "target", TARGET, "error", float(jnp.linalg.norm(pose - TARGET)))
