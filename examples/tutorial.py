"""The tutorial (docs/tutorial.md): one robot, from nothing to a fitted model that is used.

A robot whose A, B, C and f nobody has told you (the paper's robot with each parameter 15-30%
off, seeded) stands in the project's independent test plant, MuJoCo with passive rollers
(``identification.export``). The script records its first log and looks at it (``mecanum-jax
log-info``), designs the run that identifies it best (``design_excitation``), drives that run
in MuJoCo, identifies A, B, C and f (``identification.fit``), reads the residual tests and the
structure table, validates the fit on the first log (held out), exports the robot as MJCF and
URDF and drives the export beside the robot, and runs a Monte Carlo study of the identified
robot (``mecanum-jax montecarlo --from-fit``). At the end it reveals the hidden parameters.

Each step writes what it prints to ``RECORD/NN-step.txt`` and its figures to ``RECORD/NN-*.png``
(docs/tutorial.md includes them: ``make docs-tutorial`` writes docs/recorded/tutorial/); the
logs and model files go to ``WORK``, where the script runs. ``--quick`` runs the same steps on
shorter logs with fewer optimiser steps (the test suite's fast twin)::

    python examples/tutorial.py [--record DIR] [--work DIR] [--quick]
"""

import argparse
import io
import os
import pathlib
import shlex
import shutil
import subprocess
import sys
import time

# --8<-- [start:imports]
import xml.etree.ElementTree as ET

import jax
import numpy as np

import identification as idf
import mecanum_jax as mj
from identification.export import WheelPD, load_mjcf, mujoco_log, robot_from, simulate_mujoco
from mecanum_jax.logs import Sensor, read_log

jax.config.update("jax_enable_x64", True)  # float64, as the fit computes
# --8<-- [end:imports]

ROOT = pathlib.Path(__file__).resolve().parents[1]
SEED = 2017
SETTINGS = {  # the lengths and the optimisers' effort of the full run, and of --quick
    "full": {"first": 10.0, "plan": 15.0, "steps": 40, "starts": 2, "baseline": 5, "robots": 50,
             "study": 10.0, "extensions": None},
    "quick": {"first": 3.0, "plan": 5.0, "steps": 3, "starts": 1, "baseline": 0, "robots": 4,
              "study": 1.0, "extensions": ("viscous",)},
}


class Recorder:
    """Each step's printed output to ``RECORD/NN-name.txt`` (echoed), its figures beside it."""

    def __init__(self, record: pathlib.Path):
        self.record = record
        self.n = 0

    def begin(self, name: str) -> None:
        self.n, self.name, self.t0 = self.n + 1, name, time.perf_counter()
        self.saved, sys.stdout = sys.stdout, io.StringIO()

    def end(self) -> None:
        text = sys.stdout.getvalue()
        sys.stdout = self.saved
        (self.record / f"{self.n:02d}-{self.name}.txt").write_text(text)
        print(text, end="")
        print(f"[step {self.n:02d} {self.name}: {time.perf_counter() - self.t0:.1f} s]", file=sys.stderr)

    def figure(self, name: str) -> pathlib.Path:
        """The path of this step's figure ``NN-name.png``."""
        return self.record / f"{self.n:02d}-{name}.png"

    def keep(self, png: str, crop_bottom: float = 1.0) -> None:
        """Copy a figure the step wrote into the record as this step's, small (with
        ``crop_bottom`` < 1: only that bottom fraction of it, a panel of a stacked figure)."""
        from PIL import Image

        with Image.open(png) as im:
            im = im.convert("RGB")
        if crop_bottom < 1.0:
            im = im.crop((0, round(im.height * (1 - crop_bottom)), im.width, im.height))
        small(im, self.figure(pathlib.Path(png).stem))

    def save(self, fig, name: str) -> None:
        """Save a figure of the tutorial's own as this step's, small."""
        from PIL import Image

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
        pyplot().close(fig)
        small(Image.open(buf).convert("RGB"), self.figure(name))


def small(im, path: pathlib.Path, width: int = 1000) -> None:
    """Write an image at most ``width`` px wide in a 256-colour palette."""
    from PIL import Image

    if im.width > width:
        im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
    im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def cli(*args: str) -> str:
    """Run ``mecanum-jax ARGS`` as a user would (in the working folder); print the command line
    and what it prints."""
    print("$ mecanum-jax " + shlex.join(args))
    done = subprocess.run([sys.executable, "-m", "mecanum_jax.cli", *args], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"mecanum-jax {shlex.join(args)} failed ({done.returncode}): {done.stderr.strip()}")
    print(done.stdout, end="")
    return done.stdout


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def panels(n: int = 2, height: float = 3.0):
    plt = pyplot()
    plt.rcParams.update({"font.size": 9})
    return plt.subplots(1, n, figsize=(9, height), layout="constrained")


ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--record", type=pathlib.Path, default=ROOT / "docs" / "recorded" / "tutorial",
                help="where each step's output and figures go (default: docs/recorded/tutorial)")
ap.add_argument("--work", type=pathlib.Path, default=ROOT / "out" / "tutorial",
                help="where the logs and model files go, and the script runs (default: out/tutorial)")
ap.add_argument("--quick", action="store_true", help="shorter logs, fewer optimiser steps (a check, not a record)")
args = ap.parse_args()
cfg = SETTINGS["quick" if args.quick else "full"]
for folder in (args.record, args.work):
    folder.mkdir(parents=True, exist_ok=True)
for old in args.record.glob("[0-9][0-9]-*"):
    old.unlink()
for name in ("robot.xml", "robot.urdf"):  # the export's files of an earlier run (export refuses to replace them)
    (args.work / name).unlink(missing_ok=True)
rec = Recorder(args.record.resolve())
os.chdir(args.work)  # the files below are named as a user in that folder names them

# 1. A robot you do not know, and its first log
rec.begin("robot")
# --8<-- [start:robot]
nominal = mj.ModelParams.paper()  # what you know: the paper's robot (Section 4)
# the robot itself: each of A, B, C, f 15-30% off the nominal, up or down
rng = np.random.default_rng(SEED)
scale = np.exp(rng.choice([-1.0, 1.0], 4) * rng.uniform(0.15, 0.30, 4))
hidden = nominal.replace(A=nominal.A * scale[0], B=nominal.B * scale[1],
                         C=nominal.C * scale[2], f=nominal.f * scale[3])
# as a MuJoCo robot: platform, wheels, 12 passive rollers on each
robot = robot_from(nominal=hidden)

# Its first log: a torque multisine with realistic sensors (noise, quantised
# encoders, jitter, dropped messages). Like a real robot's log it holds no A, B,
# C or f; it says how the effort was held between samples (zoh: as a motor
# controller holds its command).
sensor = Sensor.realistic()
plant_log = {"sensor": sensor, "truth": False,
             "metadata": {"simulation": {"hold": "zoh"}}}
mujoco_log("first.mcap", robot, duration=cfg["first"], amplitude=0.1, seed=1,
           **plant_log)
first = read_log("first.mcap")
print(f"first.mcap: {first.t[-1]:.3g} s at {1 / first.dt:.0f} Hz; "
      f"geometry {first.geometry}")
# --8<-- [end:robot]
fig, (ax0, ax1) = panels()
for w in range(4):
    ax0.plot(first.t, first.dphi[:, w], lw=0.8, label=f"wheel {w + 1}")
ax0.set(xlabel="t [s]", ylabel="wheel rate [rad/s]", title="first.mcap: the wheel rates")
ax0.legend(fontsize=7, ncol=2)
ax1.plot(first.pose.x - first.pose.x[0], first.pose.y - first.pose.y[0], "k-", lw=1)
ax1.plot(0, 0, "go", ms=4, label="start")
ax1.set(xlabel="x [m]", ylabel="y [m]", title="its ground-truth path")
ax1.set_aspect("equal", adjustable="datalim")
ax1.legend(fontsize=7)
rec.save(fig, "first-log")
rec.end()

# 2. What is in the log
rec.begin("log-info")
cli("log-info", "first.mcap")
rec.end()

# 3. Design the run that identifies the robot best
rec.begin("design")
# --8<-- [start:design]
plan = idf.design_excitation(
    nominal,  # designed for the robot you know, within its limits and the room's
    idf.DesignOptions(duration=cfg["plan"], steps=cfg["steps"],
                      starts=cfg["starts"], baseline=cfg["baseline"]),
    idf.Limits(torque=0.5, room=(3.0, 2.0)),
    model="rolling", noise=sensor)
print(plan.summary())
plan.plot("plan.png")  # the path in the room, the signals against their limits
# --8<-- [end:design]
rec.keep("plan.png")
rec.end()

# 4. Drive it in the test plant
rec.begin("drive")
# --8<-- [start:drive]
# the robot drives the plan in MuJoCo as a robot does: its own wheel PD controller tracks the
# plan's wheel motion, on top of the plan's feed-forward torques (computed for the nominal robot)
_, driven = mujoco_log("run.mcap", robot, plan=plan, controller=WheelPD(kp=2.0, kd=0.1),
                       seed=2, **plant_log)
x, y = (plan.pose[:, i] - plan.pose[0, i] for i in (0, 1))  # the plan's path
off = np.hypot(driven.x_S - x, driven.y_S - y)
print(f"run.mcap: {plan.duration:g} s at 200 Hz; the robot ends {off[-1]:.2f} m "
      f"from the plan's path ({off.max():.2f} m at most)")
# --8<-- [end:drive]
fig, (ax0, ax1) = panels()
ax0.plot(plan.pose[:, 0] - plan.pose[0, 0], plan.pose[:, 1] - plan.pose[0, 1], "C0-", lw=1, label="plan")
ax0.plot(driven.x_S, driven.y_S, "C3-", lw=1, label="driven (MuJoCo)")
ax0.set(xlabel="x [m]", ylabel="y [m]", title="the path")
ax0.set_aspect("equal", adjustable="datalim")
ax0.legend(fontsize=7)
ax1.plot(plan.t, plan.dphi[:, 0], "C0-", lw=1, label="plan")
ax1.plot(driven.t, driven.dphi[:, 0], "C3-", lw=0.8, label="driven")
ax1.set(xlabel="t [s]", ylabel="rate [rad/s]", title="wheel 1")
ax1.legend(fontsize=7)
rec.save(fig, "drive")
rec.end()

# 5. Identify A, B, C, f
rec.begin("identify")
# --8<-- [start:identify]
log = read_log("run.mcap")
result = idf.fit(log, model="rolling")
print(result.summary())
# what `identify --json fit.json` writes
pathlib.Path("fit.json").write_text(result.to_json())
# measured and simulated wheel rates, the residuals, the residual tests
result.plot("fit.png")
# --8<-- [end:identify]
rec.keep("fit.png")
rec.end()

# 6. The residual tests, and the structure table
rec.begin("residuals")
# --8<-- [start:residuals]
tests = result.fit["residual_tests"]
for name, t in tests.tests.items():
    verdict = "pass" if t.passed else "FAIL"
    print(f"{name:15s} {t.statistic:6.2f} / {t.threshold:.2f}  {verdict}")
for finding in tests.findings():
    print("-", finding)
# what `identify` runs where the model misfits
search = idf.structure_search(log, result, extensions=cfg["extensions"])
print(search.summary())
# --8<-- [end:residuals]
rec.end()

# 7. Validate on the held-out log
rec.begin("validate")
# --8<-- [start:validate]
# the first log: not fitted, and another kind of motion
validation = result.validate(first)
print(validation.summary())
result.plot("validate.png")  # the fit's figure, now with the validation below
# --8<-- [end:validate]
rec.keep("validate.png", crop_bottom=6 / 18)  # the record keeps the validation panel
rec.end()

# 8. Export, and drive the export beside the robot
rec.begin("export")
cli("export", "fit.json", "--mjcf", "robot.xml", "--urdf", "robot.urdf", "--ros2-control", "--torque", "0.5")
# --8<-- [start:export]
model = load_mjcf("robot.xml")  # a mujoco.MjModel
print(f"robot.xml: {model.nbody} bodies, {model.njnt} joints, {model.nu} motors")
urdf = ET.parse("robot.urdf").getroot()
print(f"robot.urdf: {len(urdf.findall('link'))} links, "
      f"{len(urdf.findall('joint'))} joints, "
      f"<ros2_control>: {urdf.find('ros2_control') is not None}")
# the robot, its identified model and the nominal robot in MuJoCo, under the
# torques the robot had: how well does each model predict its body velocities?
twin = simulate_mujoco(robot_from(fit="fit.json"), driven.tau, duration=plan.duration)
paper = simulate_mujoco(robot_from(nominal=nominal), driven.tau, duration=plan.duration)
print("the same torques, open loop: RMS error of   vx [m/s]   vy [m/s]  wz [rad/s]")
for name, tr in (("the identified robot", twin), ("the nominal robot", paper)):
    rms = np.sqrt(np.mean((tr.v_body - driven.v_body) ** 2, axis=0))
    print(f"  {name:38s}" + "".join(f"{e:11.4f}" for e in rms))
# --8<-- [end:export]
fig, axes = panels(3)
for i, (ax, label) in enumerate(zip(axes, ("vx [m/s]", "vy [m/s]", "wz [rad/s]"), strict=True)):
    ax.plot(driven.t, driven.v_body[:, i], "k-", lw=1.5, label="the robot")
    ax.plot(twin.t, twin.v_body[:, i], "C2--", lw=1, label="identified")
    ax.plot(paper.t, paper.v_body[:, i], "C1:", lw=1, label="nominal")
    ax.set(xlabel="t [s]", ylabel=label)
axes[0].legend(fontsize=7)
fig.suptitle("body velocities under the same torques, open loop", fontsize=9)
rec.save(fig, "export")
rec.end()

# 9. A Monte Carlo study of the identified robot
rec.begin("montecarlo")
shutil.rmtree("study", ignore_errors=True)  # a study folder of another run would be resumed (or refused)
cli("montecarlo", "--from-fit", "fit.json", "--plant-model", "rolling", "--controller-model", "rolling",
    "--robots", str(cfg["robots"]), "--duration", str(cfg["study"]), "--path", "eight", "--turn", "0.5",
    "--tau-max", "0.5", "--n-paths", "20", "--no-progress", "--out", "study")
rec.keep("study/histograms.png")
rec.keep("study/paths.png")
rec.end()

# 10. What the robot was
rec.begin("reveal")
# --8<-- [start:reveal]
print("   the robot   nominal (off by)    fitted (off by)   "
      "its 95% interval          holds it")
for name in ("A", "B", "C", "f"):
    truth, nom = float(getattr(hidden, name)), float(getattr(nominal, name))
    est = result.params[name]
    lo, hi = est.ci95
    print(f"{name}  {truth:.4e}  {nom:.4e} ({100 * (nom / truth - 1):+5.1f}%)  "
          f"{est.value:.4e} ({100 * (est.value / truth - 1):+5.1f}%)  "
          f"[{lo:.4e}, {hi:.4e}]  {'yes' if lo <= truth <= hi else 'no'}")
# --8<-- [end:reveal]
rec.end()
