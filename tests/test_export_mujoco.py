"""identification.export: the robot description, the MJCF export and the MuJoCo test plant.

Fast: the description's split (totals exactly the fit's), the refusals, the MJCF's header and
sums (loaded by ``mujoco`` where it is installed), the plant's kinematics against J (2.11) on a
short run. Slow: the round trip (a MuJoCo run of the paper's robot and of one 25% off it,
written with realistic sensor noise, identified by the rolling model).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax import DataError, OptionError

export = pytest.importorskip("identification.export")


def _mujoco():
    return pytest.importorskip("mujoco", reason="mujoco is not installed (the 'sim' extra)")


def _fit_dict(model="rolling", A_identified=True, p=None):
    p = mj.ModelParams.paper() if p is None else p
    A, B, C, f = (float(getattr(p, n)) for n in "ABCf")
    Nf = 8 * A / (float(p.R) + float(p.r)) ** 2 * float(p.g) / 4 * f

    def est(v, ok=True):
        return {"value": v, "std": 0.01 * v, "ci95": [0.98 * v, 1.02 * v], "identified": ok}

    return {"kind": "fit", "model": model, "geometry": {g: float(getattr(p, g)) for g in ("R", "r", "sx", "sy")},
            "params": {"A": est(A, A_identified), "B": est(B, A_identified), "C": est(C, A_identified),
                       "f": est(f, A_identified)},
            "combinations": {"2A+C": est(2 * A + C), "4B+C": est(4 * B + C), "Nf": est(Nf)}}


def test_split_keeps_the_fits_totals(tmp_path):
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(_fit_dict()))
    robot = export.robot_from(fit=path, torque=0.4)
    p = robot.params()
    ref = mj.ModelParams.paper()
    for n in "ABC":
        assert float(getattr(p, n)) == pytest.approx(float(getattr(ref, n)), rel=1e-12)
    assert float(p.f) == pytest.approx(0.002, rel=1e-12)
    assert robot.mass.source == "fit" and robot.wheel_mass.source == "assumption"
    assert robot.platform_mass > 0 and robot.platform_yaw_inertia > 0
    assert robot.provenance["fit"]["file"] == "fit.json" and len(robot.provenance["fit"]["sha256"]) == 64
    assert robot.mass.ci95[0] < robot.mass.value < robot.mass.ci95[1]


def test_paper_fit_needs_the_mass():
    with pytest.raises(DataError, match="--mass"):
        export.robot_from(fit=_fit_dict("paper", A_identified=False))
    robot = export.robot_from(fit=_fit_dict("paper", A_identified=False), mass=3.6)
    assert robot.wheel_inertia.value == pytest.approx(5e-4, rel=1e-9)
    assert robot.mass.source == "nominal"


def test_refusals():
    d = _fit_dict()
    d["combinations"]["Nf"]["identified"] = False
    with pytest.raises(DataError, match="did not identify Nf"):
        export.robot_from(fit=d)
    cal = {"kind": "calibration", "geometry": {"R": 0.1, "r": 0.015, "sx": 0.095, "sy": 0.158},
           "geometry_identified": {"R": True, "r": True, "sx": True, "sy": True}, "params": {}}
    with pytest.raises(DataError, match="another robot"):
        export.robot_from(fit=_fit_dict(), calibration=cal)
    with pytest.raises(OptionError, match="not a fit result"):
        export.robot_from(fit=cal)
    with pytest.raises(DataError, match="check --mass"):
        export.robot_from(fit=_fit_dict("paper", A_identified=False), mass=20.0)
    with pytest.raises(OptionError):
        export.robot_from(nominal=mj.ModelParams.paper(), rollers=3)


def test_calibration_geometry_is_used():
    cal = {"kind": "calibration", "geometry": {"R": 0.036, "r": 0.015, "sx": 0.097, "sy": 0.158},
           "geometry_identified": {"R": True, "r": True, "sx": True, "sy": True},
           "params": {"k": {"value": 0.051, "ci95": [0.0505, 0.0515]}, "s": {"value": 0.255}}}
    robot = export.robot_from(fit=_fit_dict(), calibration=cal)
    assert robot.R.source == "calibration" and robot.k == pytest.approx(0.051)
    assert robot.R.ci95 == pytest.approx((0.0355, 0.0365))
    assert "calibration" in robot.provenance


def test_mjcf_text_header_and_frictionloss():
    robot = export.robot_from(fit=_fit_dict(), torque=0.5)
    text = export.mjcf_text(robot)
    assert text.startswith('<mujoco model="mecanum">\n<!--')
    assert "fit: <fit result> (sha256" in text and "(assumption" in text
    nf = robot.friction_torque.value
    assert text.count(f'frictionloss="{nf:.9g}"') == 4
    assert text.count('ctrlrange="-0.5 0.5"') == 4
    lay = export.roller_layout(robot)
    assert lay["envelope_variation"] < 0.01 * robot.k


def test_mjcf_loads_and_sums(tmp_path):
    mujoco = _mujoco()
    robot = export.robot_from(fit=_fit_dict(), torque=0.5)
    out = export.export_mjcf(robot, tmp_path / "robot.xml")
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.body_subtreemass[m.body("base_link").id] == pytest.approx(robot.mass.value, rel=1e-9)
    assert m.nu == 4 and m.nbody == 2 + 4 * (1 + robot.rollers)
    # yaw inertia about S and each wheel's spin inertia, from the bodies' inertias
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    izz, ik = 0.0, []
    for b in range(1, m.nbody):
        rot = d.ximat[b].reshape(3, 3)
        inertia = rot @ np.diag(m.body_inertia[b]) @ rot.T
        rel = d.xipos[b] - d.xpos[m.body("base_link").id]
        izz += inertia[2, 2] + m.body_mass[b] * (rel[0] ** 2 + rel[1] ** 2)
    for w in ("fl", "rr"):
        centre = d.xpos[m.body(f"wheel_{w}").id]
        tot = 0.0
        for b in range(1, m.nbody):
            if m.body(b).name == f"wheel_{w}" or m.body(b).name.startswith(f"roller_{w}_"):
                rot = d.ximat[b].reshape(3, 3)
                inertia = rot @ np.diag(m.body_inertia[b]) @ rot.T
                rel = d.xipos[b] - centre
                tot += inertia[1, 1] + m.body_mass[b] * (rel[0] ** 2 + rel[2] ** 2)
        ik.append(tot)
    assert izz == pytest.approx(robot.yaw_inertia.value, rel=1e-9)
    assert ik == pytest.approx([robot.wheel_inertia.value] * 2, rel=1e-9)
    assert m.dof_frictionloss[m.joint("wheel_fl_joint").dofadr[0]] == pytest.approx(robot.friction_torque.value)


def test_plant_kinematics_match_J():
    """Pure forward, sideways and turning torques: the base moves as J (2.11) says.

    Forward and turning within 0.5%; sideways the wheels run 1.2% ahead of J v: a roller tilts
    out of the floor's plane by up to pi/12 as it passes, which turns its axis's projection
    off 45 degrees (the fit uses no pose; a calibration reads it as its lateral scale).
    """
    _mujoco()
    p = mj.ModelParams.paper()
    k, s = 0.05, 0.253
    for tau, col, scale, tol in (([1, 1, 1, 1], 0, 1 / k, 0.005), ([-1, 1, 1, -1], 1, 1 / k, 0.02),
                                 ([-1, 1, -1, 1], 2, s / k, 0.01)):
        tau = np.asarray(tau, float)
        traj = export.simulate_mujoco(p, np.tile(0.04 * tau, (201, 1)), duration=1.0)
        mode = traj.dphi[100:] @ tau / 4  # the wheel-rate mode the torques drive [rad/s]
        v = traj.v_body[100:]
        assert np.mean(v[:, col]) > 0  # forward, left, counter-clockwise, as (2.5)-(2.8) say
        assert np.mean(mode) / (scale * np.mean(v[:, col])) == pytest.approx(1.0, abs=tol)
        others = [c for c in range(3) if c != col]
        assert np.abs(v[:, others]).max() < 0.02 * np.abs(v[:, col]).max()  # no drift into the others


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1.0, 1.25])
def test_round_trip(tmp_path, scale):
    """A MuJoCo run written with realistic noise: the rolling fit recovers what was exported."""
    _mujoco()
    import identification
    from mecanum_jax.logs import Sensor, read_log

    p = mj.ModelParams.paper()
    if scale != 1.0:
        import dataclasses

        p = dataclasses.replace(p, A=p.A * scale, B=p.B / scale, C=p.C * scale, f=p.f * scale)
    robot = export.robot_from(nominal=p)
    path, _ = export.mujoco_log(tmp_path / "mujoco.mcap", robot, sensor=Sensor.realistic(), seed=0)
    res = identification.fit([read_log(path)], model="rolling")
    truth = robot.combinations
    assert res.combinations["2A+C"].value == pytest.approx(truth["2A+C"].value, rel=0.03)
    assert res.combinations["4B+C"].value == pytest.approx(truth["4B+C"].value, rel=0.03)
    assert res.combinations["Nf"].value == pytest.approx(truth["Nf"].value, rel=0.06)
    known = identification.fit([read_log(path)], model="rolling", mass=robot.mass.value)
    for n in "ABC":
        assert float(getattr(known.model_params, n)) == pytest.approx(float(getattr(p, n)), rel=0.05)
    # the verdict says whether the model fits, and no target is confidently wrong: one whose
    # truth lies outside its interval is flagged (misfit or structure left in the residuals)
    flagged = res.misfit or not res.fit["residual_tests"]["passed"]
    assert any(("model fits" in v) or ("MISFIT" in v) or ("RESIDUAL STRUCTURE" in v) for v in res.verdict)
    assert any("model fits" in v for v in res.verdict) != flagged, res.verdict
    outside = [n for n in ("2A+C", "4B+C", "Nf")
               if not res.combinations[n].ci95[0] <= truth[n].value <= res.combinations[n].ci95[1]]
    assert flagged or not outside, (outside, res.verdict)


def test_cli_export(tmp_path, capsys):
    from mecanum_jax.cli import main

    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps(_fit_dict("paper", A_identified=False)))
    out = tmp_path / "robot.xml"
    assert main(["export", str(fit), "--mjcf", str(out)]) == 2  # a paper fit: the mass is needed
    assert "--mass" in capsys.readouterr().err and not out.exists()
    out.write_text("earlier")
    assert main(["export", str(fit), "--mjcf", str(out), "--mass", "3.6", "--torque", "0.5", "--overwrite"]) == 0
    text = out.read_text()
    assert "fit: fit.json (sha256" in text and 'ctrlrange="-0.5 0.5"' in text
    assert "mass = 3.6 kg (nominal; given)" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name not in ("fit.json", "robot.xml")]  # no temporaries


def test_refused_export_keeps_the_earlier_file(tmp_path):
    out = tmp_path / "robot.xml"
    out.write_text("earlier")
    with pytest.raises(DataError):
        export.export_mjcf(export.robot_from(fit=_fit_dict("paper", A_identified=False), mass=1e-3), out)
    assert out.read_text() == "earlier"


def test_export_without_mujoco_writes_unchecked(tmp_path, monkeypatch):
    from identification.export import _mjcf

    def missing():
        raise OptionError("mujoco", "not installed", "is needed: pip install 'mecanum-jax[sim]'")

    monkeypatch.setattr(_mjcf, "import_mujoco", missing)
    out = export.export_mjcf(export.robot_from(nominal=mj.ModelParams.paper()), tmp_path / "robot.xml")
    assert "moved out\n  by 0 mm" in out.read_text()
    with pytest.raises(OptionError, match="mecanum-jax\\[sim\\]"):
        export.simulate_mujoco(mj.ModelParams.paper(), np.zeros((3, 4)), duration=0.01)


def test_top_level_names():
    import identification

    assert identification.robot_from is export.robot_from
    assert identification.RobotDescription is export.RobotDescription
    robot = identification.robot_from(nominal=mj.ModelParams.paper())
    assert robot.wheel_positions()[1] == (0.095, -0.158)
    assert export.joint_names("r1_")[3] == "r1_wheel_rr_joint"


def test_mujoco_log_is_a_log(tmp_path):
    """The fast twin of the round trip: a short MuJoCo run read back with its metadata."""
    _mujoco()
    from mecanum_jax.logs import Sensor, read_log

    path, traj = export.mujoco_log(tmp_path / "m.mcap", mj.ModelParams.paper(), duration=1.0,
                                   sensor=Sensor.realistic(), seed=1)
    log = read_log(path)
    assert log.dphi.shape[1] == 4 and abs(len(log.dphi) - 201) <= 1
    assert log.geometry["R"] == pytest.approx(0.035) and log.truth["A"] == pytest.approx(1.125e-3)
    assert np.sqrt(np.mean((np.interp(traj.t, log.t, log.dphi[:, 0]) - traj.dphi[:, 0]) ** 2)) < 0.2
    assert np.abs(traj.tau).max() > 0.01 and log.pose is not None


def test_per_wheel_friction():
    d = _fit_dict()
    nf = d["combinations"].pop("Nf")["value"]
    for i, scale in enumerate((0.9, 1.0, 1.1, 1.2), 1):
        d["combinations"][f"Nf{i}"] = {"value": nf * scale, "ci95": None, "identified": True}
    robot = export.robot_from(fit=d)
    assert robot.wheel_friction() == pytest.approx(tuple(nf * s for s in (0.9, 1.0, 1.1, 1.2)))
    assert robot.friction_torque.value == pytest.approx(nf * 1.05)
    text = export.mjcf_text(robot)
    assert f'frictionloss="{nf * 1.2:.9g}"' in text and "friction_torque of wheel 4" in text
    assert np.asarray(robot.params().f).shape == (4,)


def test_each_lazy_name_is_its_module_object():
    """``identification.export``'s names load lazily: each is the object its module defines; the
    ``TYPE_CHECKING`` imports name the same modules, ``__all__`` the same names; no mujoco at import."""
    import ast
    import importlib
    import pathlib
    import subprocess
    import sys

    for name, module in export._LAZY.items():
        assert getattr(export, name) is getattr(importlib.import_module(f"identification.export.{module}"), name)
    assert sorted(export.__all__) == sorted(export._LAZY) and set(export.__all__) <= set(dir(export))
    tree = ast.parse(pathlib.Path(export.__file__).read_text())
    static = {a.asname: node.module for block in tree.body if isinstance(block, ast.If)
              for node in block.body for a in node.names}
    assert static == export._LAZY
    code = ("import sys, identification.export as e; e.robot_from, e.mjcf_text, e.mujoco_log; "
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
