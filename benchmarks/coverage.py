"""Coverage of the 95% intervals with the model right: how often the truth is inside.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/coverage.py [--durations 3 5 20]
[--models paper rolling] [--seeds 20] [--out coverage.jsonl] [--summary]``

For every duration, model and seed: ``identification.synthetic_log(duration=, model=,
sensor=Sensor.realistic(), seed=)`` then ``identification.fit`` (the model right, its defaults),
and for each target (A, B, C, f, 2A+C, 4B+C, N f) whether the truth lies inside the printed
95% interval, its relative std and its error in stds. One JSON line per fit goes to ``--out``
(appended as it goes: a sweep stopped half way keeps what it did); ``--summary FILE`` prints
the table of an earlier run's lines without fitting.

``--radius 1.03 --geometry-std R=0.03``: the log simulated with a hub radius 3% larger than
the geometry the fit is given (``--radius-of k``: R and r, the rolling radius k = R + r; the
assumption's case of ``docs/identify.md``), fitted with that uncertainty on R
(``fit(..., assumption_std=)``); the truth is the log's own parameters.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import identification as idf  # noqa: E402
import mecanum_jax as mj  # noqa: E402
from mecanum_jax.logs import Sensor  # noqa: E402

TARGETS = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")


def one(duration: float, model: str, seed: int, radius: float = 1.0, std: dict | None = None,
        keys: tuple[str, ...] = ("R",)) -> dict:
    """One fit: per target the truth, the estimate, the interval and whether it covers."""
    log = idf.synthetic_log(duration=duration, model=model, sensor=Sensor.realistic(), seed=seed)
    kw = {}
    if radius != 1.0:  # the log's robot has wheels `radius` times the geometry the fit is given
        given = dict(log.geometry)
        p = mj.ModelParams.paper()
        true = dataclasses.replace(p, **{k: getattr(p, k) * radius for k in keys})
        log = idf.synthetic_log(true, duration=duration, model=model, sensor=Sensor.realistic(), seed=seed)
        kw["geometry"] = given
    if std:
        kw["assumption_std"] = std
    t0 = time.perf_counter()
    r = idf.fit(log, model=model, **kw)
    el = time.perf_counter() - t0
    out = {"duration": duration, "model": model, "seed": seed, "time_s": el,
           "method": r.fit["covariance_method"], "windows": r.fit["windows"], "targets": {}}
    for n in TARGETS:
        e = r.params.get(n) or r.combinations.get(n)
        if e is None or e.truth is None:
            continue
        ci = e.ci95
        cov = ci is not None and ci[0] <= e.truth <= ci[1]
        out["targets"][n] = {"truth": e.truth, "value": e.value, "ci95": ci, "covers": bool(cov),
                             "rel_std": e.rel_std, "rel_error": e.value / e.truth - 1}
    return out


def summary(rows: list[dict]) -> str:
    """Coverage table: per duration and model, seeds covered / seeds, per target; median rel std."""
    lines = ["| log | model | seeds | " + " | ".join(TARGETS) + " | all | median rel std (A, B, C, f) | method |",
             "|---|---|---|" + "---|" * (len(TARGETS) + 3)]
    keys = sorted({(r["duration"], r["model"]) for r in rows})
    for d, m in keys:
        rs = [r for r in rows if r["duration"] == d and r["model"] == m]
        cells = []
        for n in TARGETS:
            c = [r["targets"][n]["covers"] for r in rs if n in r["targets"]]
            cells.append(f"{sum(c)}/{len(c)}" if c else "-")
        allc = sum(all(t["covers"] for t in r["targets"].values()) for r in rs)
        med = ", ".join(f"{100 * statistics.median(r['targets'][n]['rel_std'] for r in rs):.2f}%"
                        for n in ("A", "B", "C", "f"))
        meth = sorted({r["method"] for r in rs})
        lines.append(f"| {d:g} s | {m} | {len(rs)} | " + " | ".join(cells) + f" | {allc}/{len(rs)} | {med} | "
                     + ", ".join(meth) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[3.0, 5.0, 20.0])
    ap.add_argument("--models", nargs="+", default=["paper", "rolling"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="append one JSON line per fit here")
    ap.add_argument("--summary", default=None, help="print the table of this file's lines and stop")
    ap.add_argument("--radius", type=float, default=1.0, help="true wheel radius / the one given")
    ap.add_argument("--radius-of", default="R", choices=("R", "k"),
                    help="what --radius scales: the hub radius R, or the rolling radius k = R + r (R and r)")
    ap.add_argument("--geometry-std", default=None, help="e.g. R=0.03 (relative std of R)")
    a = ap.parse_args()
    if a.summary:
        with open(a.summary) as fh:
            print(summary([json.loads(ln) for ln in fh if ln.strip()]))
        return
    std = None
    if a.geometry_std:
        std = {k: float(v) for k, v in (kv.split("=") for kv in a.geometry_std.split(","))}
    rows = []
    for d in a.durations:
        for m in a.models:
            for s in range(a.first_seed, a.first_seed + a.seeds):
                row = one(d, m, s, a.radius, std, ("R",) if a.radius_of == "R" else ("R", "r"))
                rows.append(row)
                bad = [n for n, t in row["targets"].items() if not t["covers"]]
                print(f"{d:g} s {m} seed {s}: {row['time_s']:.1f} s, {row['method']}, outside: "
                      f"{', '.join(bad) or '-'}", file=sys.stderr, flush=True)
                if a.out:
                    with open(a.out, "a") as fh:
                        fh.write(json.dumps(row) + "\n")
    print(summary(rows))


if __name__ == "__main__":
    main()
