"""The printed model against the corrected rolling model on a translate-and-turn run.

The same torques (a forward push plus a turn) drive both models from the same state. When the
robot translates and turns at once, the printed model misses the terms ``m_pc w v`` that turn
the platform's momentum with it, and its path drifts from the rolling model's.

Run: python examples/compare_models.py [OUT.png]
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj

jax.config.update("jax_enable_x64", True)

P = mj.ModelParams.paper()


def tau(t, state):
    forward = 0.021 * jnp.ones(4)  # along e1: drive forward
    turn = 0.006 * jnp.array([-1.0, 1.0, -1.0, 1.0]) * jnp.sin(0.8 * t)  # along e3: turn
    return forward + turn


def run():
    s0 = mj.State.from_body(P, jnp.array([0.2, 0.0, 0.0]))
    return {m: mj.simulate(P, s0, tau, 1e-3, 8000, model=m, save_every=10) for m in ("paper", "rolling")}


if __name__ == "__main__":
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = sys.argv[1] if len(sys.argv) > 1 else "translate_and_turn.png"
    trs = run()
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.25, 3.6), constrained_layout=True)
    for m, tr in trs.items():
        a.plot(tr.x_S, tr.y_S, label=f"model={m!r}")
        b.plot(tr.t, tr.dphi[:, 0], label=f"dphi_1, {m}")
        b.plot(tr.t, tr.dphi[:, 1], "--", label=f"dphi_2, {m}")
    a.set(xlabel="x_S [m]", ylabel="y_S [m]", title="same torques, translate and turn", aspect="equal")
    b.set(xlabel="t [s]", ylabel="wheel rate [rad/s]", title="wheel rates")
    a.legend(), b.legend(fontsize=8)
    fig.savefig(out, dpi=133)  # 1100 px wide; text legible at 700 px
    d = np.hypot(trs["paper"].x_S - trs["rolling"].x_S, trs["paper"].y_S - trs["rolling"].y_S)
    print(f"wrote {out}; paths differ by up to {float(d.max()):.3f} m after {float(trs['paper'].t[-1]):.0f} s")
