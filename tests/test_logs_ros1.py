"""ROS 1 bags read directly (the ``ros1`` extra: rosbags), made here with rosbags' own writer."""

import sys

import numpy as np
import pytest
from _logs_util import wheel_signals

from mecanum_jax import cli
from mecanum_jax.logs import LogError, read_log

N = 300
T0 = 1_650_000_000 * 10**9
NAMES = ("front_left", "front_right", "rear_left", "rear_right")


def _bag(path, *, lidar=False):
    """A ROS 1 bag: /wheel_states JointState (ticks, like the real robot) and /robot/pose."""
    pytest.importorskip("rosbags")
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    JointState = ts.types["sensor_msgs/msg/JointState"]
    g = ts.types
    t, phi, dphi, _ = wheel_signals(N, dt=0.02)
    ticks = np.round(phi * 42 * 5 / (2 * np.pi))
    with Writer(path) as w:
        js = w.add_connection("/wheel_states", JointState.__msgtype__, typestore=ts)
        ps = w.add_connection("/robot/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        for i in range(N):
            ns = T0 + int(round(t[i] * 1e9))
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            m = JointState(header=Header(seq=i, stamp=stamp, frame_id=""), name=list(NAMES),
                           position=ticks[i], velocity=dphi[i] * 5 * 60,
                           effort=np.zeros(0))
            w.write(js, ns, ts.serialize_ros1(m, JointState.__msgtype__))
            if lidar:
                m = JointState(header=Header(seq=i, stamp=stamp, frame_id=""), name=["lidar"],
                               position=np.zeros(1), velocity=np.zeros(1), effort=np.zeros(0))
                w.write(js, ns + 1000, ts.serialize_ros1(m, JointState.__msgtype__))
            pose = g["geometry_msgs/msg/Pose"](
                position=g["geometry_msgs/msg/Point"](x=0.1 * t[i], y=0.0, z=0.0),
                orientation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
            m = g["geometry_msgs/msg/PoseStamped"](
                header=Header(seq=i, stamp=stamp, frame_id="world"), pose=pose)
            w.write(ps, ns, ts.serialize_ros1(m, "geometry_msgs/msg/PoseStamped"))
    return t, phi, dphi, ticks


def test_ros1_bag_reads_like_its_ros2_conversion(tmp_path):
    f = tmp_path / "robot.bag"
    t, phi, dphi, ticks = _bag(f)
    lg = read_log(f, effort="absent", position_unit="ticks", counts_per_rev=42, gear_ratio=5,
                  velocity_unit="rad/min")
    assert lg.joint_names == NAMES and lg.clock == "header"
    np.testing.assert_allclose(lg.phi, ticks * 2 * np.pi / 210, atol=1e-12)
    np.testing.assert_allclose(lg.dphi, dphi, rtol=1e-12)
    assert lg.pose.topic == "/robot/pose" and lg.pose.frame == "world"
    np.testing.assert_allclose(lg.pose.x, 0.1 * t, atol=1e-12)


def test_ros1_log_info(tmp_path, capsys):
    f = tmp_path / "robot.bag"
    _bag(f)
    assert cli.main(["log-info", "--effort", "absent", "--position-unit", "ticks",
                     "--counts-per-rev", "42", "--gear-ratio", "5", "--velocity-unit",
                     "rad/min", str(f)]) == 0
    out = capsys.readouterr().out
    assert "sensor_msgs/msg/JointState" in out and "calibrate: yes" in out


def test_missing_rosbags_names_the_extra(tmp_path, monkeypatch):
    f = tmp_path / "robot.bag"
    _bag(f)
    for name in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags -> ImportError
    with pytest.raises(LogError, match=r"pip install 'mecanum-jax\[ros1\]'"):
        read_log(f)


def test_corrupt_ros1_bag_is_one_line(tmp_path):
    f = tmp_path / "robot.bag"
    _bag(f)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 3])
    with pytest.raises(LogError, match="ROS 1 bag") as e:
        read_log(f)
    assert "\n" not in str(e.value)


def test_ros1_passive_joint_in_its_own_messages(tmp_path):
    f = tmp_path / "lidar.bag"
    _, _, dphi, ticks = _bag(f, lidar=True)
    lg = read_log(f, effort="absent", position_unit="ticks", counts_per_rev=42, gear_ratio=5,
                  velocity_unit="rad/min")
    np.testing.assert_allclose(lg.dphi, dphi, rtol=1e-12)
