"""What the structure search costs against one fit, side by side in one process.

For each plant and model, a fresh Python process (``python benchmarks/structure_cost.py one
PLANT MODEL``) makes the catalogue's log (``tests/_catalogue.py``: 20 s multisine at 200 Hz of
the project's simulator, realistic sensor noise, seed 0), then times, in this order:

1. cold: one default ``identification.fit`` of it (every program compiled), then
   ``identification.structure_search`` of that fit (the candidates' programs compiled);
2. warm: the same fit again and the same search again (the second call in the process);
3. warm, another log: a fit and a search of the same plant's seed-1 log (the same shapes; a
   candidate whose substep count differs from seed 0's compiles its program).

Wall and CPU seconds (``time.process_time``: all threads of this process) of each call, and the
search over the fit. ``run`` starts the processes (alternating the source trees given, so that
a tree's numbers and another's see the same load) and prints the table::

    python benchmarks/structure_cost.py run --plants viscous100,delay5 --models paper,rolling \\
        --trees .,/path/to/other/checkout --out /tmp/structure_cost.jsonl
    python benchmarks/structure_cost.py table /tmp/structure_cost.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent


def _timed(f):
    w, c = time.perf_counter(), time.process_time()
    out = f()
    return out, time.perf_counter() - w, time.process_time() - c


def one(plant: str, model: str, other: bool = True) -> dict:
    """Time fit and search, cold then warm, in this process (module docstring)."""
    sys.path.insert(0, str(HERE.parent / "tests"))
    import _catalogue as cat  # noqa: PLC0415

    import identification as idf  # noqa: PLC0415

    row: dict = {"plant": plant, "model": model, "tree": str(pathlib.Path(idf.__file__).parent.parent)}
    for label, seed in (("cold", 0), ("warm", 0), ("warm_other", 1))[:3 if other else 2]:
        lg, kw = cat.plant(plant, model, seed=seed)
        base, fw, fc = _timed(lambda lg=lg, kw=kw: idf.fit(lg, progress=False, **kw))
        known = {k: v for k, v in kw.items() if k in ("geometry", "mass", "fix")}
        s, sw, sc = _timed(lambda lg=lg, base=base, known=known: idf.structure_search(lg, base, **known))
        row[label] = {"fit_wall": fw, "fit_cpu": fc, "search_wall": sw, "search_cpu": sc,
                      "ratio_wall": sw / fw, "ratio_cpu": sc / fc, "chosen": s.chosen.flag if s.chosen else None,
                      "candidates": [(c.name, round(c.time_s, 2)) for c in s.candidates]}
    return row


def run(args) -> None:
    trees = [str(pathlib.Path(t).resolve()) for t in args.trees.split(",")]
    with open(args.out, "a") as fh:
        for _ in range(args.repeat):
            for plant in args.plants.split(","):
                for model in args.models.split(","):
                    for tree in trees:
                        env = dict(os.environ, PYTHONPATH=tree)
                        t = time.strftime("%H:%M:%S")
                        cmd = [sys.executable, str(HERE / "structure_cost.py"), "one", plant, model]
                        out = subprocess.run(cmd + (["--no-other"] if args.no_other else []),
                                             env=env, capture_output=True, text=True, check=True).stdout
                        row = json.loads(out.strip().splitlines()[-1])
                        row["started"], row["load"] = t, os.getloadavg()[0]
                        fh.write(json.dumps(row) + "\n")
                        fh.flush()
                        print(_line(row), flush=True)


def _line(r: dict) -> str:
    where = f"{pathlib.Path(r['tree']).name} ({r.get('started', '')}, load {r.get('load', 0):.1f})"
    cells = [f"{r['plant']} {r['model']} {where}"]
    for label in ("cold", "warm", "warm_other"):
        x = r.get(label)
        if x is None:
            continue
        cells.append(f"{label}: fit {x['fit_wall']:.1f}/{x['fit_cpu']:.1f} s search {x['search_wall']:.1f}/"
                     f"{x['search_cpu']:.1f} s = {x['ratio_wall']:.2f}x / {x['ratio_cpu']:.2f}x")
    return " | ".join(cells)


def table(args) -> None:
    rows = [json.loads(line) for p in args.files for line in open(p)]
    print("| plant | model | tree | start (load) | cold fit [s] | cold search [s] | cold ratio | warm fit [s] "
          "| warm search [s] | warm ratio | warm, seed 1: fit / search [s] | ratio | chosen |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        c, w = r["cold"], r["warm"]
        o = r.get("warm_other") or {"fit_wall": 0.0, "search_wall": 0.0, "ratio_wall": 0.0, "ratio_cpu": 0.0}
        print(f"| {r['plant']} | {r['model']} | {pathlib.Path(r['tree']).name} | {r.get('started', '')} "
              f"({r.get('load', 0):.1f}) | {c['fit_wall']:.1f} ({c['fit_cpu']:.1f} CPU) | {c['search_wall']:.1f} "
              f"({c['search_cpu']:.1f}) | **{c['ratio_wall']:.2f}x** ({c['ratio_cpu']:.2f}x) | {w['fit_wall']:.2f} "
              f"({w['fit_cpu']:.2f}) | {w['search_wall']:.2f} ({w['search_cpu']:.2f}) | **{w['ratio_wall']:.2f}x** "
              f"({w['ratio_cpu']:.2f}x) | {o['fit_wall']:.2f} / {o['search_wall']:.2f} | {o['ratio_wall']:.2f}x "
              f"({o['ratio_cpu']:.2f}x) | {c['chosen']} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("one")
    p.add_argument("plant")
    p.add_argument("model")
    p.add_argument("--no-other", action="store_true", help="skip the seed-1 log")
    p = sub.add_parser("run")
    p.add_argument("--no-other", action="store_true", help="skip the seed-1 log")
    p.add_argument("--plants", default="viscous100,delay5")
    p.add_argument("--models", default="paper,rolling")
    p.add_argument("--trees", default=".")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--out", default="/tmp/structure_cost.jsonl")
    p = sub.add_parser("table")
    p.add_argument("files", nargs="+")
    args = ap.parse_args()
    if args.cmd == "one":
        import jax  # noqa: PLC0415

        jax.config.update("jax_enable_x64", True)
        print(json.dumps(one(args.plant, args.model, not args.no_other)))
    elif args.cmd == "run":
        run(args)
    else:
        table(args)


if __name__ == "__main__":
    main()
