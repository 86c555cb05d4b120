"""What ``identify --validate`` adds to ``identify`` (target: at most 20%), cold and warm.

Run: ``.venv/bin/python benchmarks/validate_benchmark.py [--duration 20] [--repeat 2] [--against DIR]``

Logs: a training and a held-out MCAP log of the same robot (``simulate_log``, paper model,
200 Hz, ``Sensor.realistic()``, ``--duration`` seconds each), and a second training log of the
same shape for the in-process warm fits.

* CLI cold: ``mecanum-jax identify TRAIN`` and ``mecanum-jax identify TRAIN --validate HELD``
  in fresh processes, each with a new empty cache folder (``MECANUM_JAX_CACHE``), so every
  program is traced and compiled; the two commands alternate, ``--repeat`` times each.
* CLI warm: the same commands again, ``--warm`` times, each in a fresh process reusing its own
  cache folder from the cold run (traces and compiled programs from disk).
* Library cold: in a fresh process (no cache), the first ``fit`` (compiling it) and the first
  ``FitResult.validate`` (compiling it), CPU and wall of each call.
* Library warm: in the same process, then ``fit`` of the second training log (or the first)
  and ``FitResult.validate`` of the held-out log, twice per process (``--repeat`` processes).

Wall times of whole processes (start-up, imports, reading the logs, the fit, printing) for the
CLI; of the calls for the library (in a child process). CPU times: user + system of the process,
all threads. Ratios are (with validation) / (without), medians, measured side by side in one
run. ``--against DIR``: also the same measurements of another source tree (its ``mecanum_jax``
and ``identification`` first on ``PYTHONPATH``; e.g. a ``git worktree`` of main), every repeat
running both versions in turn, so that the two tables share the machine's load.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def make_logs(folder: Path, duration: float) -> dict[str, Path]:
    import dataclasses

    import jax

    jax.config.update("jax_enable_x64", True)
    import mecanum_jax as mj
    from mecanum_jax.logs import Sensor, simulate_log

    p = mj.ModelParams.paper()
    q = dataclasses.replace(p, A=p.A * 1.2, B=p.B * 0.85, C=p.C * 1.1, f=p.f * 0.8)  # 10-30% off
    out = {}
    for name, seed in (("train", 0), ("held", 1), ("train2", 2)):
        out[name] = folder / f"{name}.mcap"
        simulate_log(out[name], excitation="multisine", duration=duration, rate=200.0,
                     model="paper", params=q, sensor=Sensor.realistic(), seed=seed)
    return out


def _env(source: str | None, **extra: str) -> dict[str, str]:
    env = {**os.environ, **extra}
    if source:
        env["PYTHONPATH"] = os.pathsep.join([source, *filter(None, [env.get("PYTHONPATH")])])
    return env


def run_cli(args: list[str], cache: Path, source: str | None = None) -> tuple[float, float]:
    """Wall and CPU (user + system, all threads) seconds of one ``identify`` process."""
    env = _env(source, MECANUM_JAX_CACHE=str(cache))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mecanum_jax.cli", "identify", *args, "--no-progress"],
                   env=env, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def library_warm(logs: dict[str, Path], repeat: int, source: str | None = None):
    """``(fits, validations, [first fit, first validation])``: (wall, CPU) seconds of each, in
    a fresh child process (no cache)."""
    import json

    out = subprocess.run([sys.executable, __file__, "--library-worker", json.dumps(
        {k: str(v) for k, v in logs.items()}), str(repeat)], env=_env(source), check=True,
        capture_output=True, text=True).stdout
    return [[tuple(x) for x in part] for part in json.loads(out.strip().splitlines()[-1])]


def _library_worker(logs: dict[str, Path], repeat: int) -> tuple[list, list, list]:
    import jax

    jax.config.update("jax_enable_x64", True)
    import identification as idf
    from mecanum_jax.logs import read_log

    train, held, train2 = (read_log(logs[k]) for k in ("train", "held", "train2"))
    t0, c0 = time.perf_counter(), time.process_time()
    r = idf.fit(train)  # compiles the fit...
    t1, c1 = time.perf_counter(), time.process_time()
    r.validate(held)  # ...and the validation
    cold = [(t1 - t0, c1 - c0), (time.perf_counter() - t1, time.process_time() - c1)]
    fits, vals = [], []
    for i in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        r = idf.fit(train2 if i % 2 == 0 else train)
        t1, c1 = time.perf_counter(), time.process_time()
        r.validate(held)
        fits.append((t1 - t0, c1 - c0))
        vals.append((time.perf_counter() - t1, time.process_time() - c1))
    return fits, vals, cold


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0, help="log length [s]")
    ap.add_argument("--repeat", type=int, default=2, help="cold runs of each command")
    ap.add_argument("--warm", type=int, default=2, help="warm runs after each cold run")
    ap.add_argument("--against", default=None, metavar="DIR",
                    help="another source tree measured in the same run (e.g. main's worktree)")
    ap.add_argument("--library-only", action="store_true", help="only the library rows")
    ap.add_argument("--library-worker", nargs=2, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.library_worker:
        import json

        logs = {k: Path(v) for k, v in json.loads(args.library_worker[0]).items()}
        print(json.dumps(_library_worker(logs, int(args.library_worker[1]))))
        return
    versions = {"this tree": None, **({f"--against {args.against}": args.against} if args.against else {})}
    loads = []
    with tempfile.TemporaryDirectory(prefix="validate_bench_") as tmp:
        tmp = Path(tmp)
        logs = make_logs(tmp, args.duration)
        plain = [str(logs["train"])]
        valid = [str(logs["train"]), "--validate", str(logs["held"])]
        res = {v: {"cold": {"plain": [], "validate": []}, "warm": {"plain": [], "validate": []},
                   "fits": [], "vals": [], "cold_lib": []} for v in versions}
        for i in range(args.repeat):
            order = ("plain", "validate") if i % 2 == 0 else ("validate", "plain")
            vs = list(versions.items())
            for name, source in vs if i % 2 == 0 else vs[::-1]:
                fits, vals, cold = library_warm(logs, 2, source)
                res[name]["fits"] += fits
                res[name]["vals"] += vals
                res[name]["cold_lib"].append(cold)
                loads.append(os.getloadavg()[0])
                for kind in order if not args.library_only else ():
                    cache = tmp / f"cache_{len(loads)}_{kind}_{i}"
                    a = plain if kind == "plain" else valid
                    res[name]["cold"][kind].append(run_cli(a, cache, source))
                    for _ in range(args.warm):
                        res[name]["warm"][kind].append(run_cli(a, cache, source))
                    loads.append(os.getloadavg()[0])
    med = statistics.median
    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores); 1-minute load average {min(loads):.1f}-"
          f"{max(loads):.1f} during the runs; logs {args.duration:g} s at 200 Hz (training and "
          f"held-out); {args.repeat} cold and {args.repeat * args.warm} warm runs of each command")

    def row(name, a, b, unit_digits=2):
        for j, clock in enumerate(("wall", "CPU")):
            x, y = [v[j] for v in a], [v[j] for v in b]
            print(f"| {name} | {clock} | {med(x):.{unit_digits}f} s | {med(y):.{unit_digits}f} s | "
                  f"{med(y) / med(x):.3f} | {', '.join(f'{v:.{unit_digits}f}' for v in x)} / "
                  f"{', '.join(f'{v:.{unit_digits}f}' for v in y)} |")

    for name, r in res.items():
        print(f"\n{name}:\n")
        print("| | clock | identify | identify --validate | ratio (medians) | all runs (identify / --validate) |")
        print("|---|---|---|---|---|---|")
        if not args.library_only:
            row("CLI cold (fresh process, empty cache)", r["cold"]["plain"], r["cold"]["validate"])
            row("CLI warm (fresh process, cache filled)", r["warm"]["plain"], r["warm"]["validate"])
        first = [(f[0] + v[0], f[1] + v[1]) for f, v in r["cold_lib"]]
        row("library cold (fresh process): first fit / first fit + first validate",
            [f for f, _ in r["cold_lib"]], first)
        both = [(f[0] + v[0], f[1] + v[1]) for f, v in zip(r["fits"], r["vals"], strict=True)]
        row("library warm (one process): fit / fit + validate", r["fits"], both, 3)


if __name__ == "__main__":
    main()
