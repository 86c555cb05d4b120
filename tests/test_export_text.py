"""identification.export's text formats: URDF (+ ros2_control), mecanum_drive_controller YAML, SDF.

The URDF is parsed back by yourdfpy (a maintained URDF parser: the ``test`` extra) and its
inertias checked physical; the controller YAML is checked against the controller's own parameter
definitions (``tests/data/ros2_controllers/``, Apache 2.0); the SDF is parsed as XML and its
``MecanumDrive`` block checked; the CLI writes any combination atomically.
"""

from __future__ import annotations

import io
import json
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax import OptionError

export = pytest.importorskip("identification.export")
yaml = pytest.importorskip("yaml")

DEFINITIONS = pathlib.Path(__file__).parent / "data" / "ros2_controllers" / "mecanum_drive_controller.yaml"
_DIGITS = 1e-8  # the files write 9 significant digits
_TYPES = {"double": lambda v: isinstance(v, float), "string": lambda v: isinstance(v, str),
          "bool": lambda v: isinstance(v, bool),
          "double_array": lambda v: isinstance(v, list) and all(isinstance(x, float) for x in v)}


def _fit_dict(b=None):
    p = mj.ModelParams.paper()
    A, B, C, f = (float(getattr(p, n)) for n in "ABCf")
    Nf = 8 * A / 0.05**2 * float(p.g) / 4 * f

    def est(v):
        return {"value": v, "std": 0.01 * v, "ci95": [0.98 * v, 1.02 * v], "identified": True}

    params = {"A": est(A), "B": est(B), "C": est(C), "f": est(f)}
    if b is not None:
        params["b"] = est(b)
    return {"kind": "fit", "model": "rolling", "geometry": {g: float(getattr(p, g)) for g in ("R", "r", "sx", "sy")},
            "params": params, "combinations": {"2A+C": est(2 * A + C), "4B+C": est(4 * B + C), "Nf": est(Nf)}}


def _calibration():
    return {"kind": "calibration", "geometry": {"R": 0.036, "r": 0.015, "sx": 0.097, "sy": 0.158},
            "geometry_identified": {"R": True, "r": True, "sx": True, "sy": True},
            "params": {"k": {"value": 0.051, "std": 2.5e-4, "ci95": [0.0505, 0.0515]},
                       "s": {"value": 0.255, "std": 1e-3, "ci95": [0.253, 0.257]}},
            "calibration": {"logs": ["cal.mcap"], "metrics": {"sigma_position_m": 0.004, "sigma_heading_rad": 0.01,
                                                               "window_s": 2.0, "vx_rms": 0.3, "vy_rms": 0.2}}}


def _robot(**kw):
    return export.robot_from(fit=_fit_dict(b=kw.pop("b", None)), **kw)


def _definitions():
    """The controller's parameters, flattened: ``"kinematics.wheels_radius" -> its definition``."""
    tree = yaml.safe_load(DEFINITIONS.read_text())["mecanum_drive_controller"]
    out = {}

    def walk(node, path):
        for key, value in node.items():
            if isinstance(value, dict) and "type" in value:
                out[".".join((*path, key))] = value
            elif isinstance(value, dict):
                walk(value, (*path, key))

    walk(tree, ())
    return out


def _flatten(node, path=()):
    out = {}
    for key, value in node.items():
        if isinstance(value, dict):
            out |= _flatten(value, (*path, key))
        else:
            out[".".join((*path, key))] = value
    return out


def _check_against_definitions(params):
    """Every name defined, every value of its type and inside its validation; every required one given."""
    defs = _definitions()
    for name, value in params.items():
        assert name in defs, f"{name} is not a mecanum_drive_controller parameter"
        d = defs[name]
        assert _TYPES[d["type"]](value), f"{name}: {value!r} is not a {d['type']}"
        for rule, arg in (d.get("validation") or {}).items():
            rule = rule.split("::")[-1]
            if rule == "not_empty<>":
                assert value != ""
            elif rule == "gt<>":
                assert value > arg[0]
            elif rule == "gt_eq_or_nan<>":
                assert math.isnan(value) or value >= arg[0]
            elif rule == "lt_eq_or_nan<>":
                assert math.isnan(value) or value <= arg[0]
            else:
                raise AssertionError(f"{name}: validation {rule} not checked")
    required = {n for n, d in defs.items() if "not_empty<>" in (d.get("validation") or {})
                or "gt<>" in (d.get("validation") or {})}
    assert required <= set(params), f"missing: {sorted(required - set(params))}"
    return defs


def test_definitions_are_the_controllers():
    defs = _definitions()
    assert defs["kinematics.sum_of_robot_center_projection_on_X_Y_axis"]["type"] == "double"
    assert defs["kinematics.wheels_radius"]["validation"] == {"gt<>": [0.0]}
    assert math.isnan(defs["linear.x.max_velocity"]["default_value"])
    assert (DEFINITIONS.parent / "LICENSE").read_text().lstrip().startswith("Apache License")


def test_controller_yaml_validates():
    robot = _robot(torque=0.5, b=2e-4, calibration=_calibration())
    text = export.controller_yaml_text(robot, controller="base_controller", prefix="r1_",
                                       state_joints=["a", "b", "c", "d"])
    assert text.startswith("# written by mecanum-jax") and "# fit: <fit result> (sha256" in text
    doc = yaml.safe_load(text)
    assert list(doc) == ["base_controller"] and list(doc["base_controller"]) == ["ros__parameters"]
    params = _flatten(doc["base_controller"]["ros__parameters"])
    defs = _check_against_definitions(params)
    assert params["kinematics.wheels_radius"] == pytest.approx(robot.k) == pytest.approx(0.051)
    assert params["kinematics.sum_of_robot_center_projection_on_X_Y_axis"] == pytest.approx(0.255)
    assert params["front_left_wheel_command_joint_name"] == "r1_wheel_fl_joint"
    assert params["rear_left_wheel_command_joint_name"] == "r1_wheel_rl_joint"
    assert params["rear_right_wheel_state_joint_name"] == "d"
    pose, twist = params["pose_covariance_diagonal"], params["twist_covariance_diagonal"]
    assert pose[0] == pytest.approx(0.004**2) and pose[5] == pytest.approx(0.01**2) and len(pose) == 6
    assert twist[0] == pytest.approx((0.004 / 2) ** 2 + (0.3 * 2.5e-4 / 0.051) ** 2)
    lim = export.motion_limits(robot)
    assert params["linear.x.max_acceleration"] == pytest.approx(lim["linear_acceleration"])
    assert params["angular.z.max_velocity"] == pytest.approx(lim["angular_velocity"])
    assert params["linear.y.min_velocity"] < 0 and params["linear.x.max_deceleration"] < 0
    assert {n for n in params if n.startswith("linear.x.")} <= {n for n in defs if n.startswith("linear.x.")}


def test_controller_yaml_minimal_and_odometry_convention():
    """Without a calibration or limits: only the required and the known; the controller's own
    odometry (odometry.cpp) with these numbers is J_od (2.13) of the robot."""
    robot = export.robot_from(nominal=mj.ModelParams.paper())
    params = _flatten(yaml.safe_load(export.controller_yaml_text(robot))["mecanum_drive_controller"]
                      ["ros__parameters"])
    _check_against_definitions(params)
    assert not [n for n in params if "covariance" in n or n.startswith(("linear", "angular"))]
    rw, lxy = params["kinematics.wheels_radius"], params["kinematics.sum_of_robot_center_projection_on_X_Y_axis"]
    fl, fr, rl, rr = 1.0, 2.0, -0.5, 3.0  # wheel rates [rad/s], order 1 FL, 2 FR, 3 RL, 4 RR
    ros = (0.25 * rw * (fl + rl + rr + fr), 0.25 * rw * (-fl + rl - rr + fr),
           0.25 * rw / lxy * (-fl - rl + rr + fr))  # odometry.cpp's update()
    p = robot.params()
    k, s = float(p.R + p.r), float(p.sx + p.sy)
    J = np.array([[1, -1, -s], [1, 1, s], [1, 1, -s], [1, -1, s]]) / k  # dphi = J v (2.11)
    assert np.linalg.lstsq(J, [fl, fr, rl, rr], rcond=None)[0] == pytest.approx(ros)


def test_controller_yaml_refusals():
    robot = _robot()
    with pytest.raises(OptionError, match="controller"):
        export.controller_yaml_text(robot, controller="my controller")
    with pytest.raises(OptionError, match="four joint names"):
        export.controller_yaml_text(robot, state_joints=["a", "b", "c"])


def test_yaml_doubles_are_doubles():
    """ROS 2 refuses an integer for a double parameter: every number has a decimal point."""
    from identification.export._ros2 import yaml_double

    for x in (2.0, 1e-5, 0.05, 1e9, -3e-12):
        t = yaml_double(x)
        v = yaml.safe_load(t)
        assert isinstance(v, float) and v == pytest.approx(x) and "." in t


def _inertia_ok(m):
    m = np.asarray(m, dtype=float)
    ev = np.linalg.eigvalsh(m)
    assert np.all(ev > 0), ev
    a, b, c = sorted(ev)
    assert a + b >= c * (1 - 1e-12), ev  # triangle inequality of the principal moments


def test_urdf_parses_and_is_physical():
    yourdfpy = pytest.importorskip("yourdfpy", reason="yourdfpy (a URDF parser) is not installed (the test extra)")
    robot = _robot(torque=0.5, b=2e-4)
    text = export.urdf_text(robot, ros2_control=True, plugin="my_robot/Hardware", command="effort")
    assert "<!--" in text.split("<robot", 1)[0] and "rollers lumped into each wheel link" in text
    urdf = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False)
    assert urdf.validate()
    links = {link.name: link for link in urdf.robot.links}
    assert set(links) == {"base_link", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}
    assert sum(link.inertial.mass for link in links.values()) == pytest.approx(robot.mass.value, rel=_DIGITS)
    for link in links.values():
        assert link.inertial.mass > 0
        _inertia_ok(link.inertial.inertia)
    yaw = links["base_link"].inertial.inertia[2, 2]
    joints = {j.name: j for j in urdf.robot.joints}
    assert list(joints) == list(export.joint_names())
    for joint, (x, y), nf in zip(joints.values(), robot.wheel_positions(), robot.wheel_friction(), strict=True):
        assert joint.type == "continuous" and joint.parent == "base_link"
        assert list(joint.axis) == [0, 1, 0]
        assert joint.origin[:3, 3] == pytest.approx([x, y, 0.0])
        assert float(joint.dynamics.friction) == pytest.approx(nf)  # yourdfpy keeps these as text
        assert float(joint.dynamics.damping) == pytest.approx(2e-4)
        assert float(joint.limit.effort) == pytest.approx(0.5)
        assert float(joint.limit.velocity) == pytest.approx((0.5 - nf) / 2e-4)
        w = links[joint.child]
        yaw += w.inertial.inertia[2, 2] + w.inertial.mass * (x**2 + y**2)
        assert w.inertial.inertia[1, 1] == pytest.approx(robot.wheel_inertia.value)  # C, rollers lumped in
    assert yaw == pytest.approx(robot.yaw_inertia.value, rel=_DIGITS)  # I_pc (3.10) about S
    # the ros2_control block (yourdfpy ignores it): a system, the plugin, one joint per wheel
    block = ET.fromstring(text).find("ros2_control")
    assert block.get("type") == "system" and block.find("hardware/plugin").text == "my_robot/Hardware"
    for joint, name in zip(block.findall("joint"), export.joint_names(), strict=True):
        assert joint.get("name") == name
        cmd = joint.findall("command_interface")
        assert [c.get("name") for c in cmd] == ["effort"]
        assert {p.get("name"): float(p.text) for p in cmd[0].findall("param")} == {"min": -0.5, "max": 0.5}
        assert [s.get("name") for s in joint.findall("state_interface")] == ["position", "velocity"]


def test_urdf_without_limits_or_block():
    yourdfpy = pytest.importorskip("yourdfpy", reason="yourdfpy (a URDF parser) is not installed (the test extra)")
    text = export.urdf_text(export.robot_from(nominal=mj.ModelParams.paper()), prefix="r1_")
    assert "<ros2_control" not in text and "<limit" not in text
    urdf = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False)
    assert [j.name for j in urdf.robot.joints][0] == "r1_wheel_fl_joint" and urdf.robot.joints[0].limit is None
    block = export.ros2_control_block(_robot(), command="velocity")
    assert '<command_interface name="velocity"/>' in block and "<param" not in block  # no b: no top speed
    robot = _robot(torque=0.5, b=2e-4)
    top = (0.5 - max(robot.wheel_friction())) / 2e-4  # [rad/s], the top rate under the torque limit
    joint = ET.fromstring(export.ros2_control_block(robot)).find("joint/command_interface")
    assert {p.get("name"): float(p.text) for p in joint.findall("param")} == pytest.approx({"min": -top, "max": top})
    with pytest.raises(OptionError):
        export.ros2_control_block(_robot(), command="position")
    with pytest.raises(OptionError):
        export.urdf_text(_robot(), ros2_control=True, plugin="<x>")


def test_sdf_is_well_formed_with_the_mecanum_drive():
    robot = _robot(torque=0.5, b=2e-4, calibration=_calibration())
    text = export.sdf_text(robot)
    assert "written by mecanum-jax" in text and "calibration: <calibration result> (sha256" in text
    root = ET.fromstring(text)
    assert root.tag == "sdf" and root.get("version")
    model = root.find("model")
    plugin = model.find("plugin")
    assert plugin.get("filename") == "gz-sim-mecanum-drive-system"
    assert plugin.get("name") == "gz::sim::systems::MecanumDrive"
    tags = ("front_left_joint", "front_right_joint", "back_left_joint", "back_right_joint")
    assert [plugin.find(t).text for t in tags] == list(export.joint_names())
    assert float(plugin.find("wheel_separation").text) == pytest.approx(2 * robot.sy.value)
    assert float(plugin.find("wheelbase").text) == pytest.approx(2 * robot.sx.value)
    assert float(plugin.find("wheel_radius").text) == pytest.approx(robot.k)
    # MecanumDrive's (wheel_separation + wheelbase) / 2 is the controller's sx + sy
    assert (float(plugin.find("wheel_separation").text) + float(plugin.find("wheelbase").text)) / 2 == \
        pytest.approx(robot.s)
    lim = export.motion_limits(robot)
    assert float(plugin.find("max_acceleration").text) == pytest.approx(lim["linear_acceleration"])
    assert float(plugin.find("min_velocity").text) == pytest.approx(-lim["linear_velocity"])
    joints = {j.get("name"): j for j in model.findall("joint")}
    assert list(joints) == list(export.joint_names())
    for j, nf in zip(joints.values(), robot.wheel_friction(), strict=True):
        assert j.get("type") == "revolute" and j.find("axis/xyz").text == "0 1 0"
        assert float(j.find("axis/dynamics/friction").text) == pytest.approx(nf)
        assert float(j.find("axis/limit/effort").text) == pytest.approx(0.5)
    masses = [float(link.find("inertial/mass").text) for link in model.findall("link")]
    assert sum(masses) == pytest.approx(robot.mass.value, rel=_DIGITS)
    for link in model.findall("link"):
        i = {n: float(link.find(f"inertial/inertia/{n}").text) for n in ("ixx", "iyy", "izz")}
        _inertia_ok(np.diag([i["ixx"], i["iyy"], i["izz"]]))
    block = ET.fromstring(export.mecanum_drive_block(export.robot_from(nominal=mj.ModelParams.paper())))
    assert block.find("max_acceleration") is None  # no torque limit: no limits


def test_cli_writes_any_combination(tmp_path, capsys):
    from mecanum_jax.cli import main

    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps(_fit_dict()))
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps(_calibration()))
    urdf, cfg, sdf = tmp_path / "robot.urdf", tmp_path / "ctrl.yaml", tmp_path / "robot.sdf"
    assert main(["export", str(fit)]) == 2  # no output
    assert "at least one of" in capsys.readouterr().err
    assert main(["export", str(fit), "--controller-yaml", str(cfg), "--ros2-control"]) == 2
    assert "--urdf" in capsys.readouterr().err and not cfg.exists()
    assert main(["export", str(fit), "--urdf", str(urdf), "--sdf", str(urdf)]) == 2  # one file twice
    assert not urdf.exists()
    cfg.write_text("earlier")
    assert main(["export", str(fit), "--urdf", str(urdf), "--ros2-control", "--controller-yaml", str(cfg),
                 "--sdf", str(sdf), "--calibration", str(cal), "--torque", "0.5",
                 "--hardware-plugin", "my/Plugin", "--controller-name", "wheels", "--overwrite"]) == 0
    out = capsys.readouterr().out
    assert f"wrote {urdf}" in out and f"wrote {sdf}" in out
    assert "<plugin>my/Plugin</plugin>" in urdf.read_text() and "fit: fit.json (sha256" in urdf.read_text()
    assert "calibration: cal.json (sha256" in cfg.read_text()
    params = _flatten(yaml.safe_load(cfg.read_text())["wheels"]["ros__parameters"])
    _check_against_definitions(params)
    assert params["kinematics.wheels_radius"] == pytest.approx(0.051) and "pose_covariance_diagonal" in params
    ET.fromstring(sdf.read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.json", "ctrl.yaml", "fit.json", "robot.sdf",
                                                          "robot.urdf"]  # no temporaries


def test_cli_refusal_keeps_the_earlier_file(tmp_path, capsys):
    from mecanum_jax.cli import main

    fit = tmp_path / "fit.json"
    d = _fit_dict()
    d["combinations"]["Nf"]["identified"] = False
    fit.write_text(json.dumps(d))
    out = tmp_path / "robot.urdf"
    out.write_text("earlier")
    assert main(["export", str(fit), "--urdf", str(out), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "did not identify Nf" in err and len(err.strip().splitlines()) == 1
    assert out.read_text() == "earlier"
