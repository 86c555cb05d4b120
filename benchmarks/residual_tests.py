"""Residual tests on right and mismatched plants: the detection table and the false-alarm rate.

Each plant is a multisine log made with the project's simulator and the realistic sensor
(``identification.synthetic_log(..., sensor=Sensor.realistic())``), fitted with the default
``identification.fit``; printed: each test's statistic / threshold and whether all passed.

    python benchmarks/residual_tests.py table                 # the four detections, 20 s
    python benchmarks/residual_tests.py null 3,5,20 0,1,2,3   # right-model logs: false alarms
"""

from __future__ import annotations

import os
import sys

import jax

import identification as idf

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))
from _catalogue import plant as catalogue_plant  # noqa: E402 (tests/_catalogue.py)


def plant(case: str, model: str = "paper", duration: float = 20.0, seed: int = 0):
    """A log of one plant of the catalogue (``tests/_catalogue.py``): 'right', 'delay2' (2 ms),
    'viscous10', 'bias', 'coulomb' (exact sgn), ..."""
    return catalogue_plant(case, model, duration, seed)[0]


def row(case, model, duration, seed):
    r = idf.fit(plant(case, model, duration, seed), model=model,
                **({"smoothing": "paper"} if case == "coulomb" else {}))
    rt = r.fit["residual_tests"]
    cells = " ".join(f"{n}={t.statistic:6.2f}/{t.threshold:.2f}" for n, t in rt.tests.items())
    print(f"{model:8s} {case:10s} {duration:4g}s seed {seed}: ratio {r.fit['residual_vs_expected']:5.2f} "
          f"{cells} -> {'pass' if rt.passed else 'FAIL'}", flush=True)
    return rt.passed


if __name__ == "__main__":
    jax.config.update("jax_enable_x64", True)
    what = sys.argv[1] if len(sys.argv) > 1 else "table"
    if what == "table":
        for model, case in [("paper", "right"), ("paper", "delay2"), ("paper", "viscous10"),
                            ("paper", "bias"), ("paper", "coulomb"), ("rolling", "right"),
                            ("rolling", "delay2"), ("rolling", "viscous10"), ("rolling", "bias"),
                            ("rolling", "coulomb")]:
            row(case, model, 20.0, 0)
    else:
        durs = [float(d) for d in sys.argv[2].split(",")]
        seeds = [int(s) for s in sys.argv[3].split(",")]
        models = sys.argv[4].split(",") if len(sys.argv) > 4 else ["paper", "rolling"]
        fails = total = 0
        for model in models:
            for d in durs:
                for s in seeds:
                    total += 1
                    fails += not row("right", model, d, s)
        print(f"false alarms: {fails} of {total}")
