"""Time ``identification.calibrate`` on a 100 s synthetic log of the real robot's kind.

Default settings; best of 5. "warm": in a process that has already calibrated another log
(a different seed and length, so the compiled fit is reused through the padded shapes); "cold":
a fresh process each time (import, compile and fit), measured by running this script with
``--cold-one``. Prints the load average beside the numbers (the machine is shared).

    python benchmarks/calibrate_benchmark.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

REPEATS = 5


def _one(seed: int, duration: float) -> float:
    import jax

    jax.config.update("jax_enable_x64", True)
    from identification import calibrate, calibration_log

    log = calibration_log(seed, duration=duration)
    t0 = time.perf_counter()
    calibrate(log)
    return time.perf_counter() - t0


def main() -> None:
    if "--cold-one" in sys.argv:
        t0 = time.perf_counter()
        import jax

        jax.config.update("jax_enable_x64", True)
        from identification import calibrate, calibration_log

        log = calibration_log(100, duration=100.0)
        t1 = time.perf_counter()
        calibrate(log)
        print(time.perf_counter() - t1, t1 - t0)
        return
    _one(1, 90.0)  # another log first
    warm = [_one(2 + i, 100.0) for i in range(REPEATS)]
    cold = []
    for _ in range(REPEATS):
        out = subprocess.run([sys.executable, __file__, "--cold-one"], capture_output=True, text=True,
                             check=True, env=os.environ).stdout.split()
        cold.append(float(out[0]))
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"warm (after another log): best {min(warm):.2f} s, all {', '.join(f'{t:.2f}' for t in warm)}")
    print(f"cold (fresh process, calibrate call incl. compilation): best {min(cold):.2f} s, "
          f"all {', '.join(f'{t:.2f}' for t in cold)}")


if __name__ == "__main__":
    main()
