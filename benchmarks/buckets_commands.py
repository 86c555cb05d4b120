"""Shape buckets for ``calibrate``, ``simulate`` and ``montecarlo``.

The sibling of ``benchmarks/buckets.py`` (which measures ``identify``): for each command, the
whole ``mecanum-jax COMMAND`` process with ``MECANUM_JAX_CACHE=DIR``, this checkout against a
base revision (``--base``, extracted with ``git archive``; this checkout's packages copied, each
put first on ``PYTHONPATH``), side by side (the versions alternate within every repeat), seconds
of wall time:

* cold: input A (the first duration) with an empty cache (best of ``--cold-repeats``);
* second: A again, in the cache A's cold run left (best of ``--repeats``);
* other: each input of another duration (half to twice A's), every repeat in the cache as A's
  cold run left it (restored from a snapshot into the same folder: JAX's compilation-cache keys
  depend on the folder's path), so it is the first run of that duration after one run of A;
  and that input again (its own second run), for both versions.

Inputs: ``calibrate`` reads logs simulated beforehand (rolling model, 100 Hz, seed 1, as
``tests/test_calibrate_cli.py``); ``simulate`` writes a log of that duration (200 Hz, realistic
sensor); ``montecarlo`` runs a small study (``--robots 256 --chunk-size 256 --dt 2e-3``).
Results: the largest relative difference of every output number between the versions, per
input: the ``--json`` result of ``calibrate`` (each value and standard deviation relative to the
larger of the value's magnitude and its standard deviation: a value that is zero within its
uncertainty has no relative accuracy), the decoded log of ``simulate`` and ``robots.npz`` and
``paths.npz`` of ``montecarlo`` (relative to each array's largest magnitude).

    .venv/bin/python benchmarks/buckets_commands.py [--base 04c8521] [--repeats 3] \\
        [--commands calibrate,simulate,montecarlo]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
from buckets import Caches, source_trees  # the sibling script (benchmarks/ is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[1]
CLI = "import sys; from mecanum_jax.cli import main; sys.exit(main())"
MAKE_LOG = """
import sys, jax
jax.config.update("jax_enable_x64", True)
from mecanum_jax.logs import simulate_log
simulate_log(sys.argv[1], excitation="multisine", duration=float(sys.argv[2]), rate=100.0,
             model="rolling", seed=1)
"""
DURATIONS = {"calibrate": (20.0, (11.0, 28.0, 40.0)), "simulate": (17.0, (9.0, 23.0, 34.0)),
             "montecarlo": (6.0, (3.5, 8.0, 12.0))}


def _argv(cmd: str, d: float, tmp: pathlib.Path, out: pathlib.Path) -> list[str]:
    if cmd == "calibrate":
        return ["calibrate", str(tmp / f"cal_{d:g}.mcap"), "--json", str(out / "result.json")]
    if cmd == "simulate":
        return ["simulate", "--duration", f"{d:g}", "--noise", "realistic", "--out",
                str(out / "run.mcap"), "--overwrite"]
    return ["montecarlo", "--robots", "256", "--chunk-size", "256", "--duration", f"{d:g}",
            "--dt", "2e-3", "--no-plots", "--no-progress", "--out", str(out / "mc")]


def _run(src, cache, cmd, d, tmp, out: pathlib.Path) -> float:
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    argv = _argv(cmd, d, tmp, out)
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_LOG_COMPILES")}
    env |= {"PYTHONPATH": str(src), "MECANUM_JAX_CACHE": str(cache), "JAX_PLATFORMS": "cpu"}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", CLI, *argv], capture_output=True, text=True, env=env, cwd=src)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{src}: {' '.join(argv)} failed: {r.stderr[-2000:]}")
    return dt


def _numbers(cmd: str, out: pathlib.Path) -> dict[str, np.ndarray]:
    if cmd == "calibrate":  # each value and std with its scale: the larger of |value| and std
        res = json.loads((out / "result.json").read_text())
        scale = lambda e: max(abs(float(e["value"])), float(e.get("std") or 0.0))  # noqa: E731
        return {f"{k}.{f}": np.asarray([float(e[f]), scale(e)]) for k, e in res["params"].items()
                for f in ("value", "std") if isinstance(e.get(f), (int, float))}
    if cmd == "simulate":
        from mecanum_jax.logs import read_log

        log = read_log(out / "run.mcap")
        arrays = {"t": log.t, "phi": log.phi, "dphi": log.dphi, "effort": log.tau}
        if getattr(log, "pose", None) is not None:
            arrays |= {f"pose.{f}": getattr(log.pose, f) for f in ("x", "y", "yaw")}
        return {k: np.asarray(v, float) for k, v in arrays.items() if v is not None}
    d = {}
    for name in ("robots.npz", "paths.npz"):
        with np.load(out / "mc" / name) as z:
            d |= {f"{name}:{k}": np.asarray(z[k], float) for k in z.files}
    return d


def _rel(a: dict, b: dict) -> float:
    if a.keys() != b.keys():
        return float("inf")
    worst = 0.0
    for k in b:
        if a[k].shape != b[k].shape:
            return float("inf")
        if k.endswith((".value", ".std")):  # calibrate: [number, its scale]
            worst = max(worst, abs(float(a[k][0] - b[k][0])) / max(float(b[k][1]), 1e-300))
        elif a[k].size:
            scale = max(float(np.max(np.abs(b[k]))), 1e-300)
            worst = max(worst, float(np.max(np.abs(a[k] - b[k]))) / scale)
    return worst


def _second_runs(cmd: str, versions: dict, tmp: pathlib.Path, n: int, base: str) -> None:
    """Second runs only: every input once per version (its cache filled), then ``n`` repeats of
    every input, base and new alternating run by run; best and median of each."""
    first, others = DURATIONS[cmd]
    durations = (first, *others)
    cache = {v: tmp / f"cache2_{cmd}_{v}" for v in versions}
    out = {v: tmp / f"out2_{cmd}_{v}" for v in versions}
    for v, src in versions.items():
        for d in durations:
            _run(src, cache[v], cmd, d, tmp, out[v])
    times = {(v, d): [] for v in versions for d in durations}
    loads = [os.getloadavg()[0]]
    for _ in range(n):
        for d in durations:
            for v, src in versions.items():
                times[(v, d)].append(_run(src, cache[v], cmd, d, tmp, out[v]))
        loads.append(os.getloadavg()[0])
    print(f"\n### {cmd}, second runs only ({n} each, load average, 1 min: {min(loads):.1f}-"
          f"{max(loads):.1f} on {os.cpu_count()} cores)\n")
    print(f"| input | {base} best / median | new best / median | new / base, best | new / base, median |")
    print("|---|---|---|---|---|")
    for d in durations:
        b, m = times[("base", d)], times[("new", d)]
        print(f"| {d:g} s | {min(b):.2f} / {np.median(b):.2f} | {min(m):.2f} / {np.median(m):.2f} "
              f"| {min(m) / min(b):.2f} | {np.median(m) / np.median(b):.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="04c8521", help="git revision to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cold-repeats", type=int, default=1)
    ap.add_argument("--commands", default="calibrate,simulate,montecarlo")
    ap.add_argument("--second-runs", type=int, default=0, metavar="N",
                    help="instead of the tables: one run of every input per version to fill its "
                    "cache, then N repeats of every input's second run, the versions alternating "
                    "run by run (the ratio of second runs alone, with more samples)")
    args = ap.parse_args()
    commands = [c for c in args.commands.split(",") if c]
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="buckets-cmd-"))
    try:
        versions = source_trees(tmp, args.base)
        if "calibrate" in commands:
            first, others = DURATIONS["calibrate"]
            for d in (first, *others):
                subprocess.run([sys.executable, "-c", MAKE_LOG, str(tmp / f"cal_{d:g}.mcap"), str(d)],
                               check=True, cwd=ROOT, env=os.environ | {"PYTHONPATH": str(ROOT)})
        for cmd in commands:
            if args.second_runs:
                _second_runs(cmd, versions, tmp, args.second_runs, args.base)
                continue
            first, others = DURATIONS[cmd]
            times: dict[tuple[str, str], list[float]] = {}
            loads = [os.getloadavg()[0]]
            outs = {v: tmp / f"out_{cmd}_{v}" for v in versions}
            caches = Caches(tmp, versions, tag=f"{cmd}_")

            def first_run(v, src, cache, outs=outs, cmd=cmd, first=first):
                return _run(src, cache, cmd, first, tmp, outs[v] / "first")

            caches.cold(versions, args.cold_repeats, first_run, times)
            folder, restore = caches.folder, caches.restore
            for _ in range(args.repeats):
                loads.append(os.getloadavg()[0])
                for v, src in versions.items():
                    restore(v)
                    times.setdefault((v, "second"), []).append(
                        _run(src, folder[v], cmd, first, tmp, outs[v] / "second"))
                    for d in others:
                        restore(v)
                        times.setdefault((v, f"{d:g}"), []).append(
                            _run(src, folder[v], cmd, d, tmp, outs[v] / f"{d:g}"))
                        times.setdefault((v, f"{d:g} again"), []).append(
                            _run(src, folder[v], cmd, d, tmp, outs[v] / f"{d:g}_again"))
            loads.append(os.getloadavg()[0])
            fmt = lambda ts: f"{min(ts):.2f} ({', '.join(f'{t:.2f}' for t in ts)})"  # noqa: E731
            print(f"\n### {cmd} (load average, 1 min: {min(loads):.1f}-{max(loads):.1f} on "
                  f"{os.cpu_count()} cores)\n")
            print(f"| run | {args.base} best (all) | new best (all) | new / base | base / its second run "
                  "| new / its second run |")
            print("|---|---|---|---|---|---|")
            for row in ["cold", "second"] + [f"{d:g}" for d in others]:
                b, n = times[("base", row)], times[("new", row)]
                ref = "second" if row in ("cold", "second") else f"{row} again"
                rb, rn = times[("base", ref)], times[("new", ref)]
                name = {"cold": f"cold, {first:g} s, empty cache", "second": f"second, {first:g} s"}.get(
                    row, f"{row} s after the {first:g} s one")
                print(f"| {name} | {fmt(b)} | {fmt(n)} | {min(n) / min(b):.2f} | {min(b) / min(rb):.2f} "
                      f"| {min(n) / min(rn):.2f} |")
            for d in others:
                b, n = times[("base", f"{d:g} again")], times[("new", f"{d:g} again")]
                print(f"| {d:g} s, its own second run | {fmt(b)} | {fmt(n)} | {min(n) / min(b):.2f} | | |")
            print(f"\nlargest relative difference new vs base ({cmd}), per input:")
            for d, sub in [(first, "first")] + [(d, f"{d:g}") for d in others]:
                diff = _rel(_numbers(cmd, outs["new"] / sub), _numbers(cmd, outs["base"] / sub))
                again = _rel(_numbers(cmd, outs["new"] / f"{sub}_again"), _numbers(cmd, outs["new"] / sub)) \
                    if sub != "first" else _rel(_numbers(cmd, outs["new"] / "second"), _numbers(cmd, outs["new"] / sub))
                print(f"  {d:g} s: {diff:.2e} (new, its second run vs its first: {again:.2e})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
