"""Where the test suite's time goes: per test file, and the slowest tests.

Reads the JSON-lines reports of ``pytest --compile-report=PATH`` (``tests/_compile_report.py``;
one file per xdist worker, ``PATH.gw0`` ...) and prints, per test file, the tests, their summed
setup + call + teardown seconds, and the XLA compilations and traces in them; then the slowest
tests. Example::

    .venv/bin/python -m pytest -q -m "not slow" -n 2 --compile-report=/tmp/report.jsonl
    .venv/bin/python benchmarks/suite_times.py /tmp/report.jsonl*

A file's seconds are summed over its tests, whichever worker ran them (not the wall time); with
one report per worker, each worker's sums come first (a worker far above the others is the
run's tail: see the xdist groups in ``tests/conftest.py``). ``--weights`` prints the per-file
seconds that ``tests/conftest.py`` orders the xdist groups by (``FILE_SECONDS``).
"""

from __future__ import annotations

import argparse
import collections
import json


def load(paths: list[str]) -> list[dict]:
    rows = []
    for path in paths:
        with open(path) as f:
            rows += [json.loads(line) for line in f if line.strip()]
    return rows


def seconds(row: dict) -> float:
    return row.get("setup_s", 0.0) + row.get("call_s", 0.0) + row.get("teardown_s", 0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", help="JSON-lines files written by --compile-report")
    parser.add_argument("--top", type=int, default=25, help="how many of the slowest tests to list")
    parser.add_argument("--weights", action="store_true",
                        help="print only tests/conftest.py's FILE_SECONDS (files of 2 s or more), from these reports")
    args = parser.parse_args()
    rows = load(args.reports)
    if args.weights:
        per_file = collections.Counter()
        for r in rows:
            per_file[r["nodeid"].split("::")[0].split("/")[-1]] += seconds(r)
        print("FILE_SECONDS = {")
        for name, s in sorted(per_file.items(), key=lambda kv: -kv[1]):
            if s >= 2.0:
                print(f'    "{name}": {round(s)},')
        print("}")
        return
    if len(args.reports) > 1:  # one file per xdist worker: is the work balanced?
        for path in args.reports:
            own = load([path])
            print(f"{path}: {len(own)} tests, {sum(map(seconds, own)):.1f} s, "
                  f"{sum(r.get('cpu_s', 0.0) for r in own):.1f} CPU s")
    files: dict[str, dict] = collections.defaultdict(lambda: collections.Counter())
    for r in rows:
        c = files[r["nodeid"].split("::")[0]]
        c["tests"] += 1
        c["s"] += seconds(r)
        c["setup_s"] += r.get("setup_s", 0.0)
        c["cpu_s"] += r.get("cpu_s", 0.0)
        c["compiles"] += r.get("compiles", 0)
        c["compile_s"] += r.get("compile_s", 0.0)
        c["traces"] += r.get("traces", 0)
        c["trace_s"] += r.get("trace_s", 0.0)
        c["cache_hits"] += r.get("cache_hits", 0)
    total = sum(c["s"] for c in files.values())
    print(f"{len(rows)} tests, {total:.1f} s summed over workers\n")
    print(f"{'file':44s} {'tests':>5s} {'s':>7s} {'setup':>6s} {'cpu s':>7s} {'compiles':>8s} {'comp s':>7s} "
          f"{'traces':>6s} {'trace s':>7s} {'hits':>5s}")
    for name, c in sorted(files.items(), key=lambda kv: -kv[1]["s"]):
        print(f"{name:44s} {c['tests']:5d} {c['s']:7.1f} {c['setup_s']:6.1f} {c['cpu_s']:7.1f} {c['compiles']:8d} "
              f"{c['compile_s']:7.1f} {c['traces']:6d} {c['trace_s']:7.1f} {c['cache_hits']:5d}")
    print(f"\nslowest {args.top} tests (setup + call + teardown s, CPU s, compilations):")
    for r in sorted(rows, key=lambda r: -seconds(r))[: args.top]:
        print(f"{seconds(r):7.2f} {r.get('cpu_s', 0.0):7.2f} {r.get('compiles', 0):4d}  {r['nodeid']}")


if __name__ == "__main__":
    main()
