"""Shape buckets: does a log of another duration pay the compilation again?

Runs ``mecanum-jax identify`` (whole process, ``MECANUM_JAX_CACHE=DIR``) on simulated logs of
several durations at 200 Hz, for this checkout and for a base revision (``--base``, extracted
with ``git archive`` into a temporary folder; this checkout's packages are copied into another;
each is put first on ``PYTHONPATH``), side by side
(the versions alternate within every repeat), seconds of wall time:

* cold: log A (``--first``, 17 s) with an empty cache;
* second: log A again, in the cache that A's cold run left (best of ``--repeats``);
* other: each log of another duration (``--others``: half to twice A's), every repeat in the
  cache as A's cold run left it (restored from a snapshot into the same folder: JAX's
  compilation-cache keys depend on the folder's path), so it is always the first run of that
  duration after one identify of A (best of ``--repeats``); and for this checkout that log
  again (its own second run).

Also compares the results: the largest relative difference of every reported parameter value
and standard deviation between the two versions, per log. Prints the load average (the machine
is shared) and a Markdown table.

    .venv/bin/python benchmarks/buckets.py [--base 2bff6a8] [--repeats 5]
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

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAKE_LOG = """
import sys, jax
jax.config.update("jax_enable_x64", True)
from mecanum_jax.logs import Sensor, simulate_log
simulate_log(sys.argv[1], duration=float(sys.argv[2]), rate=200.0, substeps=5, hold="zoh",
             excitation="multisine", model="paper", seed=0, sensor=Sensor.realistic())
"""
CLI = "import sys; from mecanum_jax.cli import main; sys.exit(main())"


def source_trees(tmp: pathlib.Path, rev: str) -> dict[str, pathlib.Path]:
    """``{"base": REV's tree (git archive), "new": a copy of this checkout's packages}`` under
    ``tmp`` (a copy: editing the checkout during the run changes no trace key)."""
    base, new = tmp / "base", tmp / "new"
    base.mkdir()
    archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
    new.mkdir()
    for part in ("mecanum_jax", "identification"):
        shutil.copytree(ROOT / part, new / part, ignore=shutil.ignore_patterns("__pycache__"))
    return {"base": base, "new": new}


class Caches:
    """Each version's compilation-cache folder under ``tmp`` and a snapshot of it after the cold
    runs. JAX's cache keys depend on the cache's path, so every run of a version uses the same
    folder, restored from the snapshot (:meth:`restore`) before each later run."""

    def __init__(self, tmp: pathlib.Path, versions, tag: str = ""):
        self.folder = {v: tmp / f"cache_{tag}{v}" for v in versions}
        self.snap = {v: tmp / f"snap_{tag}{v}" for v in versions}

    def cold(self, versions: dict[str, pathlib.Path], repeats: int, run, times: dict) -> None:
        """``run(version, source, cache_folder)`` ``repeats`` times per version on an emptied
        cache (the seconds appended to ``times[(version, "cold")]``), then the snapshot."""
        for _ in range(repeats):
            for v, src in versions.items():
                shutil.rmtree(self.folder[v], ignore_errors=True)
                times.setdefault((v, "cold"), []).append(run(v, src, self.folder[v]))
        for v in versions:
            shutil.copytree(self.folder[v], self.snap[v])

    def restore(self, v: str) -> pathlib.Path:
        """Version ``v``'s cache folder as the last cold run left it; returns the folder."""
        shutil.rmtree(self.folder[v], ignore_errors=True)
        shutil.copytree(self.snap[v], self.folder[v])
        return self.folder[v]


def _run(src: pathlib.Path, cache: pathlib.Path, log: pathlib.Path, out: pathlib.Path) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_LOG_COMPILES")}
    env |= {"PYTHONPATH": str(src), "MECANUM_JAX_CACHE": str(cache), "JAX_PLATFORMS": "cpu"}
    argv = [sys.executable, "-c", CLI, "identify", str(log), "--no-progress", "--json", str(out)]
    out.unlink(missing_ok=True)  # a repeat writes it again (identify refuses an existing --json)
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=src)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{src}: identify {log.name} failed: {r.stderr[-2000:]}")
    return dt


def _numbers(path: pathlib.Path) -> dict[str, float]:
    res = json.loads(path.read_text())
    out = {}
    for group in ("params", "combinations"):
        for k, e in (res.get(group) or {}).items():
            for field in ("value", "std"):
                if isinstance(e.get(field), (int, float)):
                    out[f"{k}.{field}"] = float(e[field])
    return out


def _rel(a: dict[str, float], b: dict[str, float]) -> float:
    return max(abs(a[k] - b[k]) / max(abs(b[k]), 1e-300) for k in b)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="2bff6a8", help="git revision to compare with")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cold-repeats", type=int, default=2)
    ap.add_argument("--first", type=float, default=17.0, help="duration of log A [s]")
    ap.add_argument("--others", default="9,23,34", help="other durations [s]")
    args = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="buckets-"))
    try:
        versions = source_trees(tmp, args.base)
        durations = [args.first] + [float(d) for d in args.others.split(",") if d.strip()]
        logs = {}
        for d in durations:
            logs[d] = tmp / f"log_{d:g}s.mcap"
            subprocess.run([sys.executable, "-c", MAKE_LOG, str(logs[d]), str(d)], check=True,
                           cwd=ROOT, env=os.environ | {"PYTHONPATH": str(ROOT)})
        times: dict[tuple[str, str], list[float]] = {}
        loads = [os.getloadavg()[0]]
        caches = Caches(tmp, versions)  # every later run starts from the cache A's cold run left
        caches.cold(versions, args.cold_repeats,
                    lambda v, src, cache: _run(src, cache, logs[args.first], tmp / f"{v}_first.json"), times)
        folder, restore = caches.folder, caches.restore
        for _ in range(args.repeats):
            loads.append(os.getloadavg()[0])
            for v, src in versions.items():
                restore(v)
                times.setdefault((v, "second"), []).append(
                    _run(src, folder[v], logs[args.first], tmp / f"{v}_second.json"))
                for d in durations[1:]:
                    restore(v)
                    times.setdefault((v, f"{d:g}"), []).append(
                        _run(src, folder[v], logs[d], tmp / f"{v}_{d:g}.json"))
                    if v == "new":  # and that log again: its own second run
                        times.setdefault((v, f"{d:g} again"), []).append(
                            _run(src, folder[v], logs[d], tmp / f"{v}_{d:g}_again.json"))
        loads.append(os.getloadavg()[0])
        diffs = {f"{args.first:g}": _rel(_numbers(tmp / "new_first.json"), _numbers(tmp / "base_first.json"))}
        for d in durations[1:]:
            diffs[f"{d:g} (again, new)"] = _rel(_numbers(tmp / f"new_{d:g}_again.json"),
                                                _numbers(tmp / f"new_{d:g}.json"))
            diffs[f"{d:g}"] = _rel(_numbers(tmp / f"new_{d:g}.json"), _numbers(tmp / f"base_{d:g}.json"))
        print(f"load average (1 min) {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores")
        print(f"\n| run | {args.base} best (all) | new best (all) | new / base | new / its second run |")
        print("|---|---|---|---|---|")
        rows = ["cold", "second"] + [f"{d:g}" for d in durations[1:]]
        for row in rows:
            b, n = times[("base", row)], times[("new", row)]
            again = times[("new", "second" if row == "cold" else row if row == "second" else f"{row} again")]
            name = {"cold": f"cold, {args.first:g} s log, empty cache",
                    "second": f"second, {args.first:g} s log"}.get(row, f"{row} s log after the {args.first:g} s one")
            print(f"| {name} | {min(b):.2f} ({', '.join(f'{t:.2f}' for t in b)}) | {min(n):.2f} "
                  f"({', '.join(f'{t:.2f}' for t in n)}) | {min(n) / min(b):.2f} | {min(n) / min(again):.2f} |")
        for d in durations[1:]:
            a = times[("new", f"{d:g} again")]
            all_a = ", ".join(f"{t:.2f}" for t in a)
            print(f"| {d:g} s log, its own second run (new) | | {min(a):.2f} ({all_a}) | | |")
        print("\nlargest relative difference new vs base of every parameter value and std:")
        for k, v in diffs.items():
            print(f"  {k} s log: {v:.2e}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
