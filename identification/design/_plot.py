"""Figure of an excitation plan (matplotlib, Agg backend): the path and the footprint in the
room, the body velocities and the torques against their limits, and the predicted 95%
intervals beside the baseline's."""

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
    a.set_aspect("equal")
    a.set_xlim(-0.05 * Lr, 1.05 * Lr)
    a.set_ylim(-0.05 * Wr, 1.05 * Wr)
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
    for k, (pred, lab, c) in enumerate(((plan.predicted, "plan", "C0"),
                                        (plan.baseline, "baseline (median)", "C7"))):
        if not pred:
            continue
        lo = np.array([pred[n].interval[0] / pred[n].value - 1 for n in names]) * 100
        hi = np.array([pred[n].interval[1] / pred[n].value - 1 for n in names]) * 100
        a.bar(x + (k - 0.5) * 0.35, hi - lo, 0.35, bottom=lo, color=c, label=lab)
    a.axhline(0, color="k", lw=0.8)
    a.set_xticks(x)
    a.set_xticklabels(names)
    a.set_ylabel("predicted 95% interval [% of nominal]")
    a.set_title("predicted intervals of the targets")
    a.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, dpi=100, format=pathlib.Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
