"""Ground truth (Log.pose): PoseStamped, PoseWithCovarianceStamped, Odometry, TF, Imu."""

import numpy as np
import pytest
from _logs_util import START, add_topic, pose_message, wheel_signals, write_joint_log

import mecanum_jax as mj
from mecanum_jax.logs import LogError, Poses, read_log, write_log

N = 400  # joint states at 200 Hz: 2 s
POSE_HZ = 169.0
POSE = "geometry_msgs/msg/PoseStamped"


def _truth_path(t):
    return 0.3 * t, 0.1 * np.sin(t), 1.5 * t  # x, y, yaw: more than a turn in 4 s


def _log(tmp_path, msgtype=POSE, topic="/robot/pose", held=(), nan=(), zero_stamps=False,
         imu=False, extra_topic=None):
    t = np.arange(0, N * 0.005 + 0.05, 1 / POSE_HZ)
    x, y, yaw = _truth_path(t)
    x, y, yaw = x.copy(), y.copy(), yaw.copy()
    for i in held:  # the capture system repeats the previous sample with a new stamp
        x[i], y[i], yaw[i] = x[i - 1], y[i - 1], yaw[i - 1]
    x[list(nan)] = np.nan
    stamps = START + np.round(t * 1e9).astype(np.int64)

    def extra(w):
        msgs = [pose_message(msgtype, 0 if zero_stamps else s, a, b, c)
                for s, a, b, c in zip(stamps, x, y, yaw, strict=True)]
        add_topic(w, topic, msgtype, msgs, stamps + 3_000_000)  # 3 ms recorder latency
        if extra_topic:
            add_topic(w, extra_topic, POSE, msgs, stamps)
        if imu:
            add_topic(w, "/imu", "sensor_msgs/msg/Imu",
                      [pose_message("sensor_msgs/msg/Imu", s, 0, 0, 0, yaw_rate=1.5)
                       for s in stamps[::2]], stamps[::2])

    f = tmp_path / "gt.mcap"
    write_joint_log(f, n=N, tau=False, extra=extra)
    return f, t


@pytest.mark.parametrize("msgtype", [POSE, "geometry_msgs/msg/PoseWithCovarianceStamped"])
def test_pose_topic_found_held_and_nan_dropped(tmp_path, msgtype):
    held, nan = [5, 6, 40, 41, 42], [100, 200]
    f, t = _log(tmp_path, msgtype, held=held, nan=nan)
    lg = read_log(f, effort="absent")
    p = lg.pose
    assert isinstance(p, Poses) and p.topic == "/robot/pose" and p.msgtype == msgtype
    assert p.frame == "world" and p.n_held == len(held) and p.clock == "header"
    keep = np.setdiff1d(np.arange(len(t)), held + nan)
    np.testing.assert_allclose(p.t, t[keep], atol=1e-9)  # header stamps, same origin as Log.t
    x, y, yaw = _truth_path(t[keep])
    np.testing.assert_allclose(p.x, x, atol=1e-12)
    np.testing.assert_allclose(p.yaw, yaw, atol=1e-9)  # unwrapped past pi
    assert any("2 NaN" in w for w in lg.warnings), lg.warnings
    assert p.yaw_rate is None


def test_log_time_when_header_stamps_are_zero_and_imu_yaw_rate(tmp_path):
    f, t = _log(tmp_path, zero_stamps=True, imu=True)
    p = read_log(f, effort="absent").pose
    assert p.clock == "log"
    np.testing.assert_allclose(p.t, t + 3e-3, atol=1e-9)
    assert np.all(p.yaw_rate == 1.5) and len(p.t_yaw_rate) == len(t[::2])


def test_named_topic_of_the_wrong_type_is_a_log_error(tmp_path):
    f, _ = _log(tmp_path)
    with pytest.raises(LogError, match="'/joint_states' has type 'sensor_msgs/msg/JointState'"):
        read_log(f, effort="absent", pose_topic="/joint_states")
    with pytest.raises(LogError, match="not found"):
        read_log(f, effort="absent", pose_topic="/nope")


def test_pose_topic_through_the_old_odom_topic_keyword(tmp_path):
    """odom_topic='/robot/pose' (a PoseStamped) died with an AttributeError."""
    f, _ = _log(tmp_path)
    with pytest.warns(DeprecationWarning):
        lg = read_log(f, effort="absent", odom_topic="/robot/pose")
    assert lg.pose.topic == "/robot/pose" and lg.odom is None


def test_no_ground_truth_is_fine_unless_required(tmp_path):
    f = tmp_path / "j.mcap"
    write_joint_log(f, n=N, tau=False)
    assert read_log(f, effort="absent").pose is None
    with pytest.raises(LogError, match=r"no ground-truth pose topic.*\[sensor_msgs/msg/JointState\]"):
        read_log(f, effort="absent", require_pose=True)


def test_two_pose_topics_are_ambiguous(tmp_path):
    f, _ = _log(tmp_path, extra_topic="/other/pose")
    lg = read_log(f, effort="absent")
    assert lg.pose is None and any("several ground-truth topics" in w for w in lg.warnings)
    assert read_log(f, effort="absent", pose_topic="/other/pose").pose.topic == "/other/pose"
    with pytest.raises(LogError, match="pose-like topics: /robot/pose"):
        read_log(f, effort="absent", require_pose=True)


def test_simulated_odometry_and_tf_give_the_same_poses(tmp_path):
    p = mj.ModelParams.paper()
    t, phi, dphi, tau = wheel_signals(N)
    traj = mj.Trajectory(t=t, phi=phi, dphi=dphi, ddphi=0 * phi, tau=tau,
                         x_S=0.2 * t, y_S=0.05 * t, beta=2.0 * t,
                         v_body=np.stack([0.2 + 0 * t, 0.05 + 0 * t, 2.0 + 0 * t], -1),
                         v_world=np.zeros((N, 3)))
    f = write_log(tmp_path / "sim.mcap", traj, p)
    lg = read_log(f)
    assert lg.pose.msgtype == "nav_msgs/msg/Odometry" and lg.pose.frame == "odom"
    np.testing.assert_allclose(lg.pose.yaw, 2.0 * t, atol=1e-9)
    tf = read_log(f, pose_frames=("odom", "base_link")).pose
    assert tf.topic == "/tf" and tf.frame == "odom"
    np.testing.assert_array_equal(tf.t, lg.pose.t)
    np.testing.assert_allclose(tf.x, lg.pose.x, atol=1e-15)
    js = read_log(write_log(tmp_path / "sim_json.mcap", traj, p, encoding="json")).pose
    assert js.msgtype == "foxglove.Odometry"
    np.testing.assert_allclose(js.yaw, lg.pose.yaw, atol=1e-12)
    with pytest.raises(LogError, match="odom->base_link"):  # TF needs the frames; lists them
        read_log(f, pose_topic="/tf")
    with pytest.raises(LogError, match="no transform world->robot"):
        read_log(f, pose_frames=("world", "robot"))


def test_gaps_in_the_ground_truth_are_counted(tmp_path):
    f, t = _log(tmp_path, held=list(range(100, 160)))  # 60 held samples: a 0.36 s hole
    lg = read_log(f, effort="absent")
    assert lg.pose.n_held == 60
    assert any("1 gap(s) longer than max_gap=0.1 s" in w for w in lg.warnings), lg.warnings
