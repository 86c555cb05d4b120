"""Start-up time of the commands that need no JAX, side by side with ``python -c "import jax"``.

The target: ``mecanum-jax --help``, every ``mecanum-jax COMMAND --help`` and
``mecanum-jax log-info LOG`` take at most a quarter of the time of ``python -c "import jax"`` on
the same machine. Each round runs every command once, in turn, as a fresh process (so the
machine's load falls on all of them alike); the table gives the best of ``--repeat`` rounds and
the ratio to the yardstick. Run from the repository root::

    .venv/bin/python benchmarks/startup.py            # best of 5
    .venv/bin/python benchmarks/startup.py --repeat 9
    git archive c8caf03 | tar -x -C /tmp/base          # an earlier tree, side by side:
    .venv/bin/python benchmarks/startup.py --baseline /tmp/base

The exit status is 1 when a command takes more than a quarter of the yardstick.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import pathlib
import platform
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
LOG = ROOT / "data" / "multisine_paper_noisy.mcap"
COMMANDS = ("paper", "simulate", "log-info", "identify", "montecarlo", "calibrate")
TARGET = 0.25  # at most a quarter of `python -c "import jax"`
# Python as a user runs it: bytecode cached (pip compiled JAX's at install; this package's
# .pyc are written by the first round, which the best of the rounds leaves out), no JAX cache
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"} | {"MECANUM_JAX_CACHE": "off"}


def cpu_model() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


SCRIPT = pathlib.Path(sys.executable).with_name("mecanum-jax")
# the command itself: the console script pip installed beside this Python, else what it runs
# (`python -m` adds runpy's ~6-9 ms)
CLI = [str(SCRIPT)] if SCRIPT.is_file() else [sys.executable, "-m", "mecanum_jax.cli"]
# with --baseline (PYTHONPATH puts the other tree first), what that tree's console script ran:
# its entry point was `main`, and the installed script names this tree's, which it may lack
BASE_CLI = [sys.executable, "-c", "import sys; from mecanum_jax.cli import main; sys.exit(main())"]
YARDSTICK = 'python -c "import jax"'


def cases() -> list[tuple[str, list[str]]]:
    """(name, arguments): the yardstick's whole command line, the others' after the command."""
    out = [(YARDSTICK, [sys.executable, "-c", "import jax"]), ("mecanum-jax --help", ["--help"])]
    out += [(f"mecanum-jax {c} --help", [c, "--help"]) for c in COMMANDS]
    out.append((f"mecanum-jax log-info {LOG.relative_to(ROOT)}", ["log-info", str(LOG)]))
    return out


def once(name: str, args: list[str], source: pathlib.Path | None = None) -> float:
    """Seconds case ``name`` takes as a fresh process; ``source``: import mecanum_jax from there."""
    env = ENV if source is None else {**ENV, "PYTHONPATH": str(source)}
    argv = args if name == YARDSTICK else (CLI if source is None else BASE_CLI) + args
    t0 = time.perf_counter()
    r = subprocess.run(argv, cwd=source or ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    dt = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}): {r.stderr.decode()[-500:]}")
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="rounds; the best is kept (default: 5)")
    ap.add_argument("--baseline", type=pathlib.Path, metavar="DIR",
                    help="also time the commands with mecanum_jax imported from this source tree "
                         "(e.g. an extracted earlier commit), in the same rounds")
    args = ap.parse_args()
    todo = cases()
    sources = {"now": None} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    best = {(k, name): float("inf") for k in sources for name, _ in todo}
    for _ in range(args.repeat):
        for name, argv in todo:
            for k, src in sources.items():
                if k == "baseline" and name == YARDSTICK:
                    continue  # the yardstick does not import this package
                best[k, name] = min(best[k, name], once(name, argv, src))
    versions = ", ".join(f"{p} {importlib.metadata.version(p)}" for p in ("jax", "jaxlib", "numpy"))
    yard = best["now", YARDSTICK]
    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores); Python {platform.python_version()}; {versions}")
    print(f"best of {args.repeat}, each a fresh process, run side by side in rounds\n")
    head = f"| {'command':<52} | {'now [s]':>8} | {'/ import jax':>12} |"
    rule = f"|{'-' * 54}|{'-' * 9}:|{'-' * 13}:|"
    if args.baseline:
        head += f" {'baseline [s]':>12} | {'/ import jax':>12} |"
        rule += f"{'-' * 13}:|{'-' * 13}:|"
    print(head)
    print(rule)
    worst = 0.0
    for name, _ in todo:
        ratio = best["now", name] / yard
        if name != YARDSTICK:
            worst = max(worst, ratio)
        row = f"| {name:<52} | {best['now', name]:8.3f} | {ratio:12.3f} |"
        if args.baseline:
            b = best["now", name] if name == YARDSTICK else best["baseline", name]
            row += f" {b:12.3f} | {b / yard:12.3f} |"
        print(row)
    print(f"\nslowest command now: {worst:.3f} x import jax (target <= {TARGET})")
    return 0 if worst <= TARGET else 1


if __name__ == "__main__":
    raise SystemExit(main())
