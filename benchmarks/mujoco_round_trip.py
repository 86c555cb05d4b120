"""The MuJoCo round trip: export a robot, simulate it in MuJoCo, identify it from the log.

For the paper's robot and one 25% off it (A, C, f x 1.25, B / 1.25): the MuJoCo plant
(``identification.export.mujoco_log``, 20 s torque multisine of 0.05 N m per wheel, 200 Hz,
``Sensor.realistic()``), then ``identification.fit`` with the rolling model, with the mass
unknown and known. Prints the errors against the exported values as a Markdown table (the one
in docs/export.md) and, given a path, writes the paper robot's fit figure there.

    .venv/bin/python benchmarks/mujoco_round_trip.py [docs/figures/mujoco_round_trip.png]

Needs the ``sim`` extra (``mujoco``).
"""

from __future__ import annotations

import dataclasses
import pathlib
import sys
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)

import identification  # noqa: E402
import mecanum_jax as mj  # noqa: E402
from identification.export import mujoco_log, robot_from  # noqa: E402
from mecanum_jax.logs import Sensor, read_log  # noqa: E402


def robots():
    p = mj.ModelParams.paper()
    s = 1.25
    yield "the paper's", p
    yield "25% off (A, C, f x 1.25, B / 1.25)", dataclasses.replace(p, A=p.A * s, B=p.B / s, C=p.C * s, f=p.f * s)


def main(figure: str | None = None) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, p) in enumerate(robots()):
            robot = robot_from(nominal=p)
            t0 = time.perf_counter()
            path, _ = mujoco_log(pathlib.Path(tmp) / f"run{i}.mcap", robot, sensor=Sensor.realistic(), seed=0)
            t_sim = time.perf_counter() - t0
            log = read_log(path)
            res = identification.fit([log], model="rolling")
            known = identification.fit([log], model="rolling", mass=robot.mass.value)
            err = {n: 100 * (res.combinations[n].value / robot.combinations[n].value - 1)
                   for n in ("2A+C", "4B+C", "Nf")}
            err |= {n: 100 * (float(getattr(known.model_params, n)) / float(getattr(p, n)) - 1) for n in "BC"}
            verdict = next((v for v in res.verdict if "fits" in v or "MISFIT" in v), "")
            rows.append((name, err, verdict, t_sim))
            if figure and i == 0:
                res.plot(figure)
    print("| robot | 2A+C | 4B+C | N f | B (mass known) | C (mass known) | verdict |")
    print("|---|---|---|---|---|---|---|")
    for name, e, verdict, _ in rows:
        cells = " | ".join(f"{e[n]:+.2f}%" for n in ("2A+C", "4B+C", "Nf", "B", "C"))
        print(f"| {name} | {cells} | {verdict.split(':')[0]} ({verdict.split('residuals ')[-1].split(' (')[0]}) |")
    print(f"\nMuJoCo {rows[0][3]:.1f} s per 20 s run (mujoco_log, this machine)", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
