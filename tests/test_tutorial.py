"""The tutorial (docs/tutorial.md) runs, and records what the page shows.

``examples/tutorial.py`` runs in a process of its own (it changes into its working folder, and
starts ``mecanum-jax`` commands as a user would): fully in the slow test, with ``--quick`` (the
same steps on shorter logs, fewer optimiser steps) in its fast twin. Both write their records
into a temporary folder, never into docs/. Also checked without running anything: every record
and code section the page includes exists, and every step the script records is on the page.
"""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "tutorial.py"
PAGE = ROOT / "docs" / "tutorial.md"
RECORDED = ROOT / "docs" / "recorded" / "tutorial"
STEPS = ("01-robot", "02-log-info", "03-design", "04-drive", "05-identify", "06-residuals", "07-validate",
         "08-export", "09-montecarlo", "10-reveal")
FIGURES = ("01-first-log", "03-plan", "04-drive", "05-fit", "07-validate", "08-export", "09-histograms",
           "09-paths")


def run_tutorial(tmp_path: pathlib.Path, *flags: str) -> tuple[pathlib.Path, pathlib.Path]:
    record, work = tmp_path / "record", tmp_path / "work"
    env = os.environ | {"PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    r = subprocess.run([sys.executable, str(SCRIPT), "--record", str(record), "--work", str(work), *flags],
                       capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 0, f"--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}"
    return record, work


def _row(text: str, label: str) -> list[float]:
    """The numbers of the validation table's first row of ``label`` (the 1 s horizon)."""
    line = next(ln for ln in text.splitlines() if label in ln)
    return [float(x) for x in re.findall(r"(?<![\w.])[-+]?\d+\.?\d*(?:e[-+]?\d+)?(?!\w)", line.split(label)[1])]


def check_records(record: pathlib.Path, work: pathlib.Path, robots: int) -> dict[str, str]:
    """Every step's record exists and says what the step is for; the figures are small PNGs."""
    text = {s: (record / f"{s}.txt").read_text() for s in STEPS}
    assert sorted(p.stem for p in record.glob("*.txt")) == sorted(STEPS)
    assert re.search(r"first\.mcap: [0-9.]+ s at 200 Hz", text["01-robot"])
    assert text["02-log-info"].startswith("$ mecanum-jax log-info first.mcap\n")
    assert "identify:  yes (torque effort)" in text["02-log-info"]
    assert "targets: A, B, C, f" in text["03-design"] and "predicted 95% intervals" in text["03-design"]
    assert re.search(r"run\.mcap: [0-9.]+ s at 200 Hz", text["04-drive"])
    # the identify step's verdict: what it identifies, and whether the model fits
    assert re.search(r"^verdict: identified: A \(", text["05-identify"], re.M)
    assert re.search(r"^verdict: (model fits|MISFIT|RESIDUAL STRUCTURE)", text["05-identify"], re.M)
    assert re.search(r"^autocorrelation +[0-9.]+ / [0-9.]+ +(pass|FAIL)$", text["06-residuals"], re.M)
    assert "structure search" in text["06-residuals"] and "--viscous scalar" in text["06-residuals"]
    assert "validation on 1 held-out log(s): first.mcap" in text["07-validate"]
    nominal_rms, _, identified_rms, *_ = _row(text["07-validate"], "wheel rates [rad/s]")
    assert identified_rms < 0.7 * nominal_rms  # the fit predicts the held-out run better
    assert text["08-export"].startswith("$ mecanum-jax export fit.json --mjcf robot.xml --urdf robot.urdf")
    assert "4 motors" in text["08-export"] and "<ros2_control>: True" in text["08-export"]
    identified, nominal = (_row(text["08-export"], f"the {who} robot") for who in ("identified", "nominal"))
    assert sum(identified) < sum(nominal)  # the identified model predicts the robot's velocities better
    assert f"status: ok: {robots}" in text["09-montecarlo"]
    rows = re.findall(r"^([ABCf]) +[0-9.e-]+ +[0-9.e-]+ \( *[-+][0-9.]+%\) +[0-9.e-]+ \( *[-+][0-9.]+%\) +\[",
                      text["10-reveal"], re.M)
    assert rows == ["A", "B", "C", "f"]
    for name in FIGURES:
        png = record / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert png.stat().st_size < 250_000, (name, png.stat().st_size)  # small: committed
    assert sorted(p.stem for p in record.glob("*.png")) == sorted(FIGURES)
    # the exported files load: the MJCF in MuJoCo, the URDF as XML with its ros2_control block
    pytest.importorskip("mujoco")
    import xml.etree.ElementTree as ET

    from identification.export import load_mjcf

    assert load_mjcf(work / "robot.xml").nu == 4
    assert ET.parse(work / "robot.urdf").getroot().find("ros2_control") is not None
    return text


def test_tutorial_quick(tmp_path):
    """The fast twin: every step of the tutorial, on 3 s and 5 s logs, 3 design steps, 4 robots."""
    pytest.importorskip("mujoco")
    record, work = run_tutorial(tmp_path, "--quick")
    check_records(record, work, robots=4)


@pytest.mark.slow  # the tutorial as the docs record it: a few minutes
def test_tutorial_full(tmp_path):
    pytest.importorskip("mujoco")
    record, work = run_tutorial(tmp_path)
    text = check_records(record, work, robots=50)
    assert "10 s at 200 Hz" in text["01-robot"] and "15 s at 200 Hz" in text["04-drive"]
    # the committed records are this script's: the same steps and figures
    assert sorted(p.name for p in record.iterdir()) == sorted(p.name for p in RECORDED.iterdir())


def test_page_includes_every_record_and_section():
    """The page includes each recorded step and figure, and each code section it names exists."""
    page = PAGE.read_text()
    script = SCRIPT.read_text()
    for step in STEPS:
        assert f'--8<-- "docs/recorded/tutorial/{step}.txt"' in page, step
        assert (RECORDED / f"{step}.txt").is_file(), step  # committed: the strict build needs them
    for name in FIGURES:
        assert f"(recorded/tutorial/{name}.png)" in page, name
        assert (RECORDED / f"{name}.png").is_file(), name
    sections = re.findall(r'--8<-- "examples/tutorial\.py:(\w[\w-]*)"', page)
    assert len(sections) >= 7
    for name in sections:
        assert f"# --8<-- [start:{name}]" in script and f"# --8<-- [end:{name}]" in script, name


def test_front_page_shows_the_recorded_demo():
    """docs/index.md shows what ``make demo`` prints (recorded by the Makefile's rule from the
    demo's own command) and the figure it writes, and leads to the tutorial."""
    index = (ROOT / "docs" / "index.md").read_text()
    assert '--8<-- "docs/recorded/demo.txt"' in index and "(figures/fit.png)" in index
    assert "(tutorial.md)" in index and "(own-robot.md)" in index
    assert "(experiment-design.md)" in index and "(validate.md)" in index
    demo = (ROOT / "docs" / "recorded" / "demo.txt").read_text()
    assert re.search(r"^verdict: model fits", demo, re.M) and demo.rstrip().endswith("wrote out/fit.png")
    make = (ROOT / "Makefile").read_text()
    command = re.search(r"^demo:.*\n(?:\t.*\n)*?\t\$\(BIN\)/(mecanum-jax identify [^\n]*)", make, re.M).group(1)
    assert f"$(BIN)/{command} > $@.tmp" in make  # the recording runs the demo's command
