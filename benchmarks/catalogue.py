"""Honest identification: the catalogue of mismatched plants, each fitted with the default fit.

Each plant (``tests/_catalogue.py``: delays, viscous terms, a per-wheel bias, a dragging or weak
wheel, exact Coulomb friction, the other model, a wheel radius, kt or mass given wrong) is a
realistic 20 s multisine log, fitted on the paper and the rolling model; each case is classified
as covered / flagged (with the cure the structure search names) / assumption listed / flagged,
no cure / CONFIDENT WRONG, and refitted with its cure. One JSON line per case goes to ``--out``
as it finishes; ``table`` prints the Markdown table of a results file.

    python benchmarks/catalogue.py run --models paper --out /tmp/cat.jsonl [--seeds 0,1] [--plants delay2,bias]
    python benchmarks/catalogue.py table /tmp/cat.jsonl [more.jsonl ...]
    python benchmarks/catalogue.py coverage /tmp/cat.jsonl [more.jsonl ...]
    python benchmarks/catalogue.py cures --seeds 1,2,3 --out /tmp/cures.jsonl [--cases coulomb:paper,bias:paper]

``cures`` fits the plants whose cure once left a target outside (and the weak wheel) with that
cure directly (no structure search: one fit per seed), for the coverage over seeds.

``coverage`` counts, per plant and model over the seeds run, the outcomes, the cures, how often
the cure covers every target (on the case's Bonferroni simultaneous intervals and on plain 95%
intervals), and the largest error of a target over its interval's half-width with the cure.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

import jax  # noqa: E402
from _catalogue import MODELS, PLANTS, excess, outside, plant, run_case  # noqa: E402 (tests/_catalogue.py)

import identification as idf  # noqa: E402


def table(rows: list[dict]) -> str:
    """The Markdown table of the catalogue's rows (the case's verdict on its simultaneous
    intervals; the columns "outside 95%" list the targets outside their plain 95% intervals)."""
    lines = ["| plant | model | seed | outcome | resid/noise | failing tests | outside 95% (default fit) | cure named "
             "| with the cure (simultaneous) | outside 95% with the cure |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r.get("covered_with_cure_family", r["covered_with_cure"])
        miss = r.get("outside_with_cure_family") or r["outside_with_cure"] or "?"
        cov = "" if c is None else ("all covered" if c else "NOT covered: " + miss)
        failing = ", ".join(r["failing"]) or ("-" if r["tests_passed"] is not None else "n/a")
        lines.append(f"| {r['plant']} | {r['model']} | {r.get('seed', 0)} | {r['outcome']} | {r['ratio']:.2f}"
                     f"{' misfit' if r['misfit'] else ''} | {failing} | {r['outside'] or '-'} | "
                     f"{r['cure'] or '-'} | {cov or '-'} | {r['outside_with_cure'] or '-'} |")
    return "\n".join(lines)


def coverage(rows: list[dict]) -> str:
    """The Markdown table of the catalogue's coverage over seeds, per plant and model."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["plant"], r["model"]), []).append(r)
    lines = ["| plant | model | seeds | outcomes | cures named | cure covers all (simultaneous) "
             "| cure covers all (95% each) | largest error / half-width with the cure |",
             "|---|---|---|---|---|---|---|---|"]
    for (kind, model), rs in groups.items():
        outs: dict[str, int] = {}
        for r in rs:
            outs[r["outcome"]] = outs.get(r["outcome"], 0) + 1
        cured = [r for r in rs if r.get("covered_with_cure") is not None]
        cures = sorted({r["cure"] for r in cured})
        fam = sum(bool(r.get("covered_with_cure_family")) for r in cured)
        each = sum(bool(r["covered_with_cure"]) for r in cured)
        worst = [max((r.get("excess_with_cure") or {}).values(), default=float("nan")) for r in cured]
        lines.append(f"| {kind} | {model} | {len(rs)} | " + ", ".join(f"{k} {v}" for k, v in outs.items())
                     + f" | {', '.join(cures) or '-'} | " + (f"{fam}/{len(cured)}" if cured else "-")
                     + " | " + (f"{each}/{len(cured)}" if cured else "-") + " | "
                     + (", ".join(f"{w:.2f}" for w in worst) if cured else "-") + " |")
    return "\n".join(lines)


# plant, model -> the cure's keywords of identification.fit (what the structure search names)
CURES = {
    ("weak20", "paper"): {"per_wheel_gain": True}, ("weak20", "rolling"): {"per_wheel_gain": True},
    ("viscous500", "paper"): {"viscous": "scalar"}, ("bias", "paper"): {"bias": True},
    ("coulomb", "paper"): {"smoothing": 40.0, "assumption_std": {"smoothing": 1.0}},
    ("coulomb", "rolling"): {"smoothing": 40.0, "assumption_std": {"smoothing": 1.0}},
}


def cure_row(kind: str, model: str, seed: int, duration: float = 20.0) -> dict:
    """One fit of plant ``kind`` with its cure (`CURES`): each target's error over its
    interval's half-width, and whether every target is inside (95% each; simultaneous)."""
    lg, kw = plant(kind, model, duration, seed)
    kw.update(CURES[kind, model])
    r = idf.fit(lg, progress=False, **kw)
    return dict(plant=kind, model=model, seed=seed, cure=CURES[kind, model], excess=excess(r),
                covered=outside(r) == [], covered_family=outside(r, True) == [],
                ratio=float(r.fit["residual_vs_expected"]), tests_passed=bool(r.fit["residual_tests"]["passed"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    run = sub.add_parser("run")
    run.add_argument("--models", default=",".join(MODELS))
    run.add_argument("--plants", default=",".join(PLANTS))
    run.add_argument("--seeds", default="0")
    run.add_argument("--duration", type=float, default=20.0)
    run.add_argument("--out", required=True)
    for name in ("table", "coverage"):
        sub.add_parser(name).add_argument("files", nargs="+")
    cu = sub.add_parser("cures")
    cu.add_argument("--cases", default=",".join(f"{p}:{m}" for p, m in CURES))
    cu.add_argument("--seeds", default="1,2,3")
    cu.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.what == "cures":
        jax.config.update("jax_enable_x64", True)
        for seed in [int(s) for s in a.seeds.split(",")]:
            for case in a.cases.split(","):
                row = cure_row(*case.split(":"), seed)
                print(json.dumps(row), flush=True)
                with open(a.out, "a") as f:
                    f.write(json.dumps(row) + "\n")
        return
    if a.what in ("table", "coverage"):
        rows = [json.loads(line) for f in a.files for line in open(f) if line.strip()]
        order = {p: i for i, p in enumerate(PLANTS)}
        rows.sort(key=lambda r: (order.get(r["plant"], 99), r["model"], r["seed"]))
        print(table(rows) if a.what == "table" else coverage(rows))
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
