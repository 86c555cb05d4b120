"""Figure of an excitation plan (matplotlib, Agg backend): the path and the footprint in the
room, the body velocities and the torques against their limits, and the predicted 95%
intervals beside the baselines' (the paths of the baselines in the room panel, dashed)."""

from __future__ import annotations

import pathlib

import numpy as np

from mecanum_jax.internal import atomic_write

from ._limits import corners


def plot_plan(plan, path) -> None:
    """Write the figure of an [`ExcitationPlan`][identification.ExcitationPlan] to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(13, 9))
    a = ax[0, 0]
    Lr, Wr = plan.limits.room
    a.add_patch(matplotlib.patches.Rectangle((0, 0), Lr, Wr, fill=False, color="k", lw=1.5))
    a.plot(plan.pose[:, 0], plan.pose[:, 1], color="C0", lw=1, label="path of S")
    step = max(1, len(plan.t) // 40)
    xy = np.asarray(corners(plan.pose[::step], plan.footprint))
    for c in xy:
        a.fill(c[[0, 1, 3, 2], 0], c[[0, 1, 3, 2], 1], color="C1", alpha=0.08)
    a.plot(*plan.pose[0, :2], "ko", label="start / end")
    bases = plan.baselines or {}
    lo, hi = np.array([0.0, 0.0]), np.array([Lr, Wr])
    for k, (name, b) in enumerate(bases.items()):
        out = "" if b.room_excursion <= 0 else f", {b.room_excursion:.2g} m outside"
        a.plot(b.pose[:, 0], b.pose[:, 1], color=f"C{k + 2}", lw=0.8, ls="--", label=f"{name}{out}")
        lo = np.minimum(lo, b.pose[:, :2].min(0))
        hi = np.maximum(hi, b.pose[:, :2].max(0))
    lo = np.maximum(lo, [-Lr, -Wr])  # a baseline far outside: the room stays readable
    hi = np.minimum(hi, [2 * Lr, 2 * Wr])
    a.set_aspect("equal")
    a.set_xlim(lo[0] - 0.05 * Lr, hi[0] + 0.05 * Lr)
    a.set_ylim(lo[1] - 0.05 * Wr, hi[1] + 0.05 * Wr)
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title(f"path and footprint {plan.footprint[0]:g} x {plan.footprint[1]:g} m in the room")
    a.legend(loc="best", fontsize=8)
    a = ax[0, 1]
    sp = np.hypot(plan.v_body[:, 0], plan.v_body[:, 1])
    a.plot(plan.t, plan.v_body[:, 0], lw=0.8, label="v_x [m/s]")
    a.plot(plan.t, plan.v_body[:, 1], lw=0.8, label="v_y [m/s]")
    a.plot(plan.t, sp, lw=0.8, color="k", label="speed [m/s]")
    a.plot(plan.t, plan.v_body[:, 2], lw=0.8, label="w_z [rad/s]")
    a.axhline(plan.limits.speed, color="k", ls="--", lw=0.8)
    for s in (-1, 1):
        a.axhline(s * plan.limits.yaw_rate, color="C3", ls=":", lw=0.8)
    a.set_xlabel("t [s]")
    a.set_title("body velocities (dashed: speed limit, dotted: yaw-rate limit)")
    a.legend(loc="best", fontsize=8)
    a = ax[1, 0]
    for i in range(4):
        a.plot(plan.t, plan.tau[:, i], lw=0.8, label=f"wheel {i + 1}")
    lim = plan.usage["torque"]["allowed"]
    for s in (-1, 1):
        a.axhline(s * lim, color="k", ls="--", lw=0.8)
        a.axhline(s * plan.limits.torque, color="C3", ls=":", lw=0.8)
    a.set_xlabel("t [s]")
    a.set_ylabel("tau [N m]")
    a.set_title("nominal torques (dashed: plan limit, dotted: motor limit)")
    a.legend(loc="best", fontsize=8)
    a = ax[1, 1]
    names = list(plan.predicted)
    x = np.arange(len(names))
    sets = [(plan.predicted, "plan", "C0")]
    if bases:
        sets += [(b.predicted, name, f"C{k + 2}") for k, (name, b) in enumerate(bases.items())]
    elif plan.baseline:
        sets.append((plan.baseline, "baseline (median)", "C7"))
    width = 0.8 / len(sets)
    # a baseline that leaves a target to the prior would flatten the others: off the scale
    cap = 4.0 * max(100 * (p.interval[1] / p.value - 1) for p in plan.predicted.values())
    for k, (pred, lab, c) in enumerate(sets):
        lo = np.array([pred[n].interval[0] / pred[n].value - 1 for n in names]) * 100
        hi = np.array([pred[n].interval[1] / pred[n].value - 1 for n in names]) * 100
        xs = x + (k - (len(sets) - 1) / 2) * width
        off = hi > cap
        lo, hi = np.maximum(lo, -cap), np.minimum(hi, cap)
        a.bar(xs, hi - lo, width, bottom=lo, color=c, label=lab)
        for xi in xs[off]:
            a.text(xi, cap, "off\nscale", ha="center", va="bottom", fontsize=7)
    a.axhline(0, color="k", lw=0.8)
    a.set_xticks(x)
    a.set_xticklabels(names)
    a.set_ylabel("predicted 95% interval [% of nominal]")
    a.set_title("predicted intervals of the targets" + (" (with the model-error term)" if
                 plan.model_error is not None and plan.model_error.rel > 0 else ""))
    a.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, dpi=100, format=pathlib.Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
