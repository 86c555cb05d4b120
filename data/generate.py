"""Regenerate the sample logs in this directory (seeded, reproducible): ``python data/generate.py``.

* ``multisine_paper.mcap``: paper model, independent multi-sines per wheel, so the fourth
  wheel mode [1, 1, -1, -1] is excited (A, B, C and N f separately identifiable).
* ``multisine_paper_noisy.mcap``: the same run with realistic sensor effects
  (``Sensor.realistic()``: 4096-tick encoders, rate noise, 2% effort noise, stamp jitter,
  latency, dropped messages).
* ``section5_paper.mcap``: the Section 5 path of [HR2017] (straight line, constant beta).
* ``turn_rolling.mcap``: translate and turn at once, corrected rolling model.

All use the paper's parameters (``ModelParams.paper()``), 20 s at 200 Hz, zero-order hold of
the logged effort, RK4 with 5 substeps per sample, float64. Identification adds its own logs
with the same ``simulate_log``.
"""

from __future__ import annotations

import pathlib
import sys

import jax

jax.config.update("jax_enable_x64", True)  # a script, not the library

from mecanum_jax.logs import Sensor, simulate_log  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
COMMON = dict(duration=20.0, rate=200.0, substeps=5, hold="zoh")
LOGS = {
    "multisine_paper.mcap": dict(excitation="multisine", model="paper", seed=0),
    "multisine_paper_noisy.mcap": dict(excitation="multisine", model="paper", seed=0,
                                       sensor=Sensor.realistic()),
    "section5_paper.mcap": dict(excitation="paper", model="paper", seed=0),
    "turn_rolling.mcap": dict(excitation="turn", model="rolling", seed=0),
}


def main(out: pathlib.Path = HERE) -> list[pathlib.Path]:
    written = []
    for name, opts in LOGS.items():
        path, _ = simulate_log(out / name, **COMMON, **opts)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
        written.append(path)
    return written


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
