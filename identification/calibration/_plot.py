"""Figure of a calibration: ground-truth path, dead reckoning with nominal and calibrated
parameters, and residuals over time (matplotlib, Agg backend)."""

from __future__ import annotations

import pathlib

import numpy as np


def plot(result, path) -> None:
    """Write the figure of a [`CalibrationResult`][identification.CalibrationResult] to ``path``.

    Uses the validation runs when [`validate`][identification.CalibrationResult.validate] was
    called, else the fitted logs' own.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = result.plot_data.get("validation")
    if not runs:
        from ._validate import dead_reckoning

        f = result._fit
        off = float(result.params["time_offset"].value)
        z_nom = np.zeros_like(f["z"])
        i = f["names"].index("time_offset")
        z_nom[i] = f["z"][i]
        runs = [(pr, {n: dead_reckoning(pr, z, f["nominal"], 10.0, 1.0, off)
                      for n, z in (("nominal", z_nom), ("calibrated", f["z"]))}) for pr in f["preps"]]
    pr, d = runs[0]
    fig, ax = plt.subplots(1, 2, figsize=(13, 5.5))
    ax[0].plot(pr.gx, pr.gy, color="k", lw=1.2, label="ground truth")
    for n, c in (("nominal", "C3"), ("calibrated", "C0")):
        run = d[n]["run"]
        ax[0].plot(run[:, 0], run[:, 1], color=c, lw=1, label=f"dead reckoning, {n}")
        ax[1].plot(d[n]["t0"], d[n]["error"], ".-", color=c, ms=3, lw=0.8,
                   label=f"{n}: mean {np.mean(d[n]['error']) if len(d[n]['error']) else np.nan:.3f} m")
    ax[0].set_aspect("equal", "datalim")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(loc="best", fontsize=8)
    ax[0].set_title(f"{pathlib.PurePath(pr.name).name}: whole run from the first pose")  # no folders
    ax[1].set_xlabel("window start [s]")
    ax[1].set_ylabel("end error of a 10 s dead-reckoning window [m]")
    ax[1].legend(loc="best", fontsize=8)
    ax[1].set_title("residuals over time")
    fig.tight_layout()

    from mecanum_jax.internal import atomic_write

    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, dpi=110, format=pathlib.Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
