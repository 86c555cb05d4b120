"""Closed loop over open loop, side by side in one process (target: closed at least 45% of open's throughput).

For each dtype and model: ``throughput.jax_case`` (open loop) and ``throughput.jax_closed_case``
(computed torque on the figure eight), 100k robots x 200 steps, best of 3 after a warm-up call,
on all host devices. XLA_FLAGS as ``throughput.py`` sets them (512-bit vectors on an AVX-512
CPU unless XLA_FLAGS names a width). Run it several times, alternating flags, on a noisy machine:
``python benchmarks/closed_vs_open.py [--robots N] [--steps N]``.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import throughput as tp  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args(argv)
    tp._setup_devices()
    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)  # a script: float64 runs need it
    b, n = args.robots, args.steps
    cells = []
    for dt in (np.float32, np.float64):
        for model in ("paper", "rolling"):
            _, o, _ = tp.jax_case(b, n, dt, model, None, 3)
            _, c, _ = tp.jax_closed_case(b, n, dt, model, "eight", None, 3)
            cells.append(f"{np.dtype(dt).name} {model}: open {b * n / o / 1e6:.1f} closed "
                         f"{b * n / c / 1e6:.1f} M/s ({o / c:.0%})")
    print(f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')}")
    print("\n".join(cells))


if __name__ == "__main__":
    main()
