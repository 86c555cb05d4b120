"""Honest identification: the catalogue of mismatched plants, each fitted with the default fit.

Each plant (``tests/_catalogue.py``: delays, viscous terms, a per-wheel bias, a dragging or weak
wheel, exact Coulomb friction, the other model, a wheel radius, kt or mass given wrong) is a
realistic 20 s multisine log, fitted on the paper and the rolling model; each case is classified
as covered / flagged (with the cure the structure search names) / assumption listed / flagged,
no cure / CONFIDENT WRONG, and refitted with its cure. One JSON line per case goes to ``--out``
as it finishes; ``table`` prints the Markdown table of a results file.

    python benchmarks/catalogue.py run --models paper --out /tmp/cat.jsonl [--seeds 0,1] [--plants delay2,bias]
    python benchmarks/catalogue.py table /tmp/cat.jsonl [more.jsonl ...]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

import jax  # noqa: E402
from _catalogue import MODELS, PLANTS, run_case  # noqa: E402 (tests/_catalogue.py)


def table(rows: list[dict]) -> str:
    """The Markdown table of the catalogue's rows."""
    lines = ["| plant | model | outcome | resid/noise | failing tests | outside (default fit) | cure named "
             "| with the cure | outside with the cure |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cov = "" if r["covered_with_cure"] is None else ("all covered" if r["covered_with_cure"] else "NOT covered")
        failing = ", ".join(r["failing"]) or ("-" if r["tests_passed"] is not None else "n/a")
        lines.append(f"| {r['plant']} | {r['model']} | {r['outcome']} | {r['ratio']:.2f}"
                     f"{' misfit' if r['misfit'] else ''} | {failing} | {r['outside'] or '-'} | "
                     f"{r['cure'] or '-'} | {cov or '-'} | {r['outside_with_cure'] or '-'} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    run = sub.add_parser("run")
    run.add_argument("--models", default=",".join(MODELS))
    run.add_argument("--plants", default=",".join(PLANTS))
    run.add_argument("--seeds", default="0")
    run.add_argument("--duration", type=float, default=20.0)
    run.add_argument("--out", required=True)
    tab = sub.add_parser("table")
    tab.add_argument("files", nargs="+")
    a = ap.parse_args()
    if a.what == "table":
        rows = [json.loads(line) for f in a.files for line in open(f) if line.strip()]
        order = {p: i for i, p in enumerate(PLANTS)}
        rows.sort(key=lambda r: (order.get(r["plant"], 99), r["model"], r["seed"]))
        print(table(rows))
        return
    jax.config.update("jax_enable_x64", True)
    for seed in [int(s) for s in a.seeds.split(",")]:
        for kind in a.plants.split(","):
            for model in a.models.split(","):
                try:
                    row = run_case(kind, model, a.duration, seed)
                except Exception as e:  # noqa: BLE001 (a case that errors is a finding: record it)
                    row = dict(plant=kind, model=model, seed=seed, outcome=f"ERROR {type(e).__name__}: {e}",
                               ratio=float("nan"), misfit=False, tests_passed=None, failing=[], outside="",
                               cure=None, covered_with_cure=None, outside_with_cure="")
                print(table([row]).splitlines()[-1], flush=True)
                with open(a.out, "a") as f:
                    f.write(json.dumps(row, default=str) + "\n")


if __name__ == "__main__":
    main()
