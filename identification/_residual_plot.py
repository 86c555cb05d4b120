"""The residual tests' panel of the fit figure (``FitResult.plot``)."""

from __future__ import annotations

from typing import Any

import numpy as np


def plot_residual_tests(fig: Any, tests: Any) -> None:
    """Draw each residual test in a matplotlib (sub)figure: per wheel, the values over the lags
    [ms] with the null and its 95% band (one lag, shaded) and the test's limit (dashed).

    Args:
        fig: a matplotlib ``Figure`` or ``SubFigure``.
        tests: the ``ResidualTests`` of the fit (``FitResult.fit["residual_tests"]``).
    """
    items = list(tests.tests.values())
    if not items:
        fig.suptitle(tests.summary(), fontsize=10)
        return
    axes = np.atleast_1d(fig.subplots(1, len(items)))
    for ax, t in zip(axes, items, strict=True):
        lag = 1e3 * np.asarray(t.lags_s)
        v, null, band = (np.asarray(a) for a in (t.values, t.null, t.band))
        lim = band / 1.96 * t.threshold
        if len(lag) == 1:  # drift: one value per wheel
            x = np.arange(1, v.shape[1] + 1)
            ax.bar(x, v[0] - null[0], color=[f"C{i}" for i in range(v.shape[1])])
            ax.plot(x, lim[0], "k--", lw=0.8)
            ax.plot(x, -lim[0], "k--", lw=0.8)
            ax.set_xlabel("wheel")
        else:
            ax.fill_between(lag, null[:, 0] - band[:, 0], null[:, 0] + band[:, 0], color="0.85")
            for w in range(v.shape[1]):
                ax.plot(lag, v[:, w], lw=0.9, label=f"wheel {w + 1}")
            ax.plot(lag, null[:, 0] + lim[:, 0], "k--", lw=0.8)
            ax.plot(lag, null[:, 0] - lim[:, 0], "k--", lw=0.8)
            ax.set_xlabel("lag [ms]")
        ax.set_title(f"{t.name}\n{t.statistic:.2g}/{t.threshold:.2g} "
                     f"{'pass' if t.passed else 'FAIL'}", fontsize=9, color="k" if t.passed else "C3")
    axes[0].set_ylabel("correlation of the\nresidual increments")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle("residual tests " + ("passed" if tests.passed else "FAILED") + " (shaded: 95% band "
                 "at one lag; dashed: the test's limit over all lags and wheels)", fontsize=10)
