"""The panels of Figs 8-17 of [HR2017] for a Section 5 check (matplotlib, optional)."""

from __future__ import annotations

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _outline(ax, p, x, y, beta):
    """Platform rectangle 2(sx) x 2(sy) around S, rotated by beta (Fig. 8)."""
    sx, sy = float(p.sx), float(p.sy)
    corners = np.array([[sx, sy], [-sx, sy], [-sx, -sy], [sx, -sy], [sx, sy]])
    c, s = np.cos(beta), np.sin(beta)
    pts = corners @ np.array([[c, s], [-s, c]]) + [x, y]
    ax.plot(pts[:, 0], pts[:, 1], color="0.6", lw=0.8)
    ax.plot([x, x + sx * c], [y, y + sx * s], color="0.3", lw=0.8)


def paper_figure(res, p, path) -> None:
    t = np.asarray(res.t)
    pose, vel = np.asarray(res.set_pose), np.asarray(res.set_vel)
    w = res.wheel
    sim_pose = np.stack([np.asarray(w.x_S), np.asarray(w.y_S), np.asarray(w.beta)], -1)
    sim_vel = np.asarray(w.v_world)
    fig, axs = plt.subplots(5, 2, figsize=(11, 16), constrained_layout=True)
    ax = axs[0, 0]
    ax.plot(pose[:, 0], pose[:, 1], "k-", lw=1.2)
    for i in np.linspace(0, len(t) - 1, 8).astype(int):
        _outline(ax, p, pose[i, 0], pose[i, 1], pose[i, 2])
    ax.set(title="Fig. 8: trajectory of S with platform outlines", xlabel="x_S [m]", ylabel="y_S [m]",
           aspect="equal")
    labels3 = (("x_S [m]", "y_S [m]", "beta [rad]"), ("dx_S [m/s]", "dy_S [m/s]", "dbeta [rad/s]"))
    panels = [
        (axs[0, 1], pose, labels3[0], "Fig. 9: set x_S, y_S, beta"),
        (axs[1, 0], vel, labels3[1], "Fig. 10: set velocities"),
        (axs[1, 1], np.asarray(res.dphi), [f"dphi_{i} [rad/s]" for i in range(1, 5)], "Fig. 11: wheel rates"),
        (axs[2, 0], np.asarray(res.ddphi), [f"ddphi_{i} [rad/s^2]" for i in range(1, 5)],
         "Fig. 12: wheel accelerations"),
        (axs[2, 1], np.asarray(res.tau), [f"tau_{i} [N m]" for i in range(1, 5)], "Fig. 13: torques (3.28)"),
        (axs[3, 0], sim_pose, labels3[0], "Fig. 14: forward dynamics x_S, y_S, beta"),
        (axs[3, 1], sim_vel, labels3[1], "Fig. 15: forward dynamics velocities"),
        (axs[4, 0], sim_pose - pose, ["e_x [m]", "e_y [m]", "e_beta [rad]"], "Fig. 16: position errors (wheel space)"),
        (axs[4, 1], sim_vel - vel, ["e_dx [m/s]", "e_dy [m/s]", "e_dbeta [rad/s]"],
         "Fig. 17: velocity errors (wheel space)"),
    ]
    for ax, data, labels, title in panels:
        for j, lab in enumerate(labels):
            ax.plot(t, data[:, j], lw=1.0, ls="-" if j < 2 else "--", label=lab)
        ax.set(title=title, xlabel="t [s]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
