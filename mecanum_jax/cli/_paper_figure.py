"""The panels of Figs 8-17 of [HR2017] for a Section 5 check (matplotlib, optional).

The figure is written through ``mecanum_jax.internal.atomic_write`` (``savefig`` into the open
temporary file, with the format named by the extension), so a failed or interrupted write
leaves the earlier file, if any, as it was.
"""

from __future__ import annotations

import pathlib

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402

import mecanum_jax as mj  # noqa: E402
from mecanum_jax.internal import atomic_write  # noqa: E402


def check_format(path: pathlib.Path, what: str = "--out") -> str:
    """The figure format named by ``path``'s extension; ``OptionError`` if matplotlib has none."""
    formats = FigureCanvasBase.get_supported_filetypes()
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in formats:
        raise mj.OptionError(what, str(path), "needs an extension that names a figure format: "
                          + ", ".join(sorted(formats)))
    return fmt


def _outline(ax, p, x, y, beta):
    """Platform rectangle 2(sx) x 2(sy) around S, turned by beta (Fig. 8), and its heading."""
    sx, sy = float(p.sx), float(p.sy)
    corners = np.array([[sx, -sx, -sx, sx, sx, 0.0, sx], [sy, sy, -sy, -sy, sy, 0.0, 0.0], np.zeros(7)])
    pts = np.asarray(mj.body_to_world(beta, corners))[:2].T + [x, y]  # (3.31)-(3.32)
    ax.plot(pts[:5, 0], pts[:5, 1], color="0.6", lw=0.8)
    ax.plot(pts[5:, 0], pts[5:, 1], color="0.3", lw=0.8)


def paper_figure(res, p, path) -> None:
    """Draw the panels of a [`mecanum_jax.section5_check`][mecanum_jax.section5_check] result and write them to
    ``path``.

    Raises:
        OptionError: ``path``'s extension names no format matplotlib writes.
    """
    path = pathlib.Path(path)
    fmt = check_format(path)
    t = np.asarray(res.t)
    pose, vel = np.asarray(res.set_pose), np.asarray(res.set_vel)
    w = res.wheel
    sim_pose = np.stack([np.asarray(w.x_S), np.asarray(w.y_S), np.asarray(w.beta)], -1)
    sim_vel = np.asarray(w.v_world)
    fig, axs = plt.subplots(5, 2, figsize=(8.25, 12), constrained_layout=True)
    try:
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
            (axs[4, 0], sim_pose - pose, ["e_x [m]", "e_y [m]", "e_beta [rad]"],
             "Fig. 16: position errors (wheel space)"),
            (axs[4, 1], sim_vel - vel, ["e_dx [m/s]", "e_dy [m/s]", "e_dbeta [rad/s]"],
             "Fig. 17: velocity errors (wheel space)"),
        ]
        for ax, data, labels, title in panels:
            for j, lab in enumerate(labels):
                ax.plot(t, data[:, j], lw=1.0, ls="-" if j < 2 else "--", label=lab)
            ax.set(title=title, xlabel="t [s]")
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
        with atomic_write(path, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=147)  # 1210 px wide; text legible at 700 px
    finally:
        plt.close(fig)
