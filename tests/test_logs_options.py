"""read_log options: joint names, signs, effort kinds and topics, clocks, grids, gaps, bags."""

import shutil

import numpy as np
import pytest
from _logs_util import START, wheel_signals, write_joint_log
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic

from mecanum_jax.logs import LogError, read_log, read_log_segments, wheel_of
from mecanum_jax.logs._container import _cdr as cdr
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef

N = 400
FLOAT64_MULTI_ARRAY = (
    "std_msgs/MultiArrayLayout layout\nfloat64[] data\n" + "=" * 80
    + "\nMSG: std_msgs/MultiArrayLayout\nstd_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n"
    + "=" * 80 + "\nMSG: std_msgs/MultiArrayDimension\nstring label\nuint32 size\nuint32 stride\n")


@pytest.mark.parametrize("names", [
    ("front_left_wheel_joint", "front_right_wheel_joint", "rear_left_wheel_joint",
     "rear_right_wheel_joint"),
    ("fl_wheel_joint", "fr_wheel_joint", "rl_wheel_joint", "rr_wheel_joint"),
    ("wheel_joint_fl", "wheel_joint_fr", "wheel_joint_rl", "wheel_joint_rr"),
    ("Front_Left_Wheel", "FRONT_RIGHT_WHEEL", "rear_left_wheel", "rear_right_wheel"),
    ("FrontLeftWheel", "FrontRightWheel", "BackLeftWheel", "BackRightWheel"),
    ("left_front_wheel", "right_front_wheel", "left_rear_wheel", "right_rear_wheel"),
    ("robot/wheel_fl", "robot/wheel_fr", "robot/wheel_bl", "robot/wheel_br"),
])
def test_joint_names_recognised(names):
    assert [wheel_of(n) for n in names] == [0, 1, 2, 3]


@pytest.mark.parametrize("name", ["lidar_joint", "left_wheel", "front_wheel", "arm_joint_1",
                                  "front_left_right"])
def test_non_wheels_not_recognised(name):
    assert wheel_of(name) is None


def test_any_message_order_extra_joints_ignored(tmp_path):
    t, phi, dphi, tau = wheel_signals(N)
    names = ("rear_right_wheel", "lidar_joint", "front_left_wheel", "rear_left_wheel",
             "front_right_wheel")
    perm = [3, None, 0, 2, 1]  # column of each message joint in wheel order (None: lidar)

    def cols(a):
        return np.stack([a[:, p] if p is not None else np.zeros(N) for p in perm], -1)

    f = tmp_path / "x.mcap"
    write_joint_log(f, names=names, phi=cols(phi), dphi=cols(dphi), tau=cols(tau))
    lg = read_log(f)
    assert lg.joint_names == ("front_left_wheel", "front_right_wheel", "rear_left_wheel",
                              "rear_right_wheel")
    np.testing.assert_array_equal(lg.phi, phi)
    np.testing.assert_array_equal(lg.tau, tau)
    explicit = read_log(f, joints=("rear_right_wheel", "front_left_wheel", "rear_left_wheel",
                                   "front_right_wheel"))
    np.testing.assert_array_equal(explicit.dphi, dphi[:, [3, 0, 2, 1]])
    with pytest.raises(LogError, match="not found"):
        read_log(f, joints=("a", "b", "c", "d"))


def test_name_order_changing_between_messages(tmp_path):
    """Two layouts on one topic (names reordered half way) decode to one wheel order."""
    t, phi, dphi, tau = wheel_signals(N)
    names = ("fl_wheel", "fr_wheel", "rl_wheel", "rr_wheel")
    ns = START + np.round(t * 1e9).astype(np.int64)
    a = cdr.joint_state(names).fill(N, stamp=ns, position=phi, velocity=dphi, effort=tau)
    rev = names[::-1]
    b = cdr.joint_state(rev).fill(N, stamp=ns, position=phi[:, ::-1], velocity=dphi[:, ::-1],
                                  effort=tau[:, ::-1])
    f = tmp_path / "x.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start("ros2", "test")
        sid = w.register_schema(JOINT_STATE, "ros2msg", msgdef(JOINT_STATE).encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        for j in range(N):
            row = a[j] if j < N // 2 else b[j]
            w.add_message(cid, int(ns[j]), row.tobytes(), int(ns[j]), j)
        w.finish()
    lg = read_log(f)
    np.testing.assert_array_equal(lg.phi, phi)
    np.testing.assert_array_equal(lg.tau, tau)


def test_signs(tmp_path):
    _, phi, dphi, tau = write_joint_log(tmp_path / "x.mcap")
    s = np.array([1.0, -1.0, 1.0, -1.0])
    lg = read_log(tmp_path / "x.mcap", position_sign=s, velocity_sign=-s, effort_sign=-1)
    np.testing.assert_array_equal(lg.phi, phi * s)
    np.testing.assert_array_equal(lg.dphi, -dphi * s)
    np.testing.assert_array_equal(lg.tau, -tau)
    assert any("opposite sign" in w for w in lg.warnings)  # position and velocity disagree
    assert not any("opposite sign" in w for w in read_log(tmp_path / "x.mcap").warnings)
    with pytest.raises(ValueError, match="position_sign"):
        read_log(tmp_path / "x.mcap", position_sign=2)


def test_effort_absent_and_current(tmp_path):
    f = tmp_path / "x.mcap"
    _, _, _, tau = write_joint_log(f)
    lg = read_log(f, effort="absent")
    assert lg.tau is None and lg.effort_kind == "absent"
    lg = read_log(f, effort="current", kt=0.2)
    np.testing.assert_allclose(lg.tau, 0.2 * tau, rtol=1e-15)


def _write_with_command_topic(f, kind):
    t, phi, dphi, tau = wheel_signals(N)
    ns = START + np.round(t * 1e9).astype(np.int64)
    rows = cdr.joint_state(("fl_wheel", "fr_wheel", "rl_wheel", "rr_wheel"), effort=False).fill(
        N, stamp=ns, position=phi, velocity=dphi)
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start("ros2", "test")
        sid = w.register_schema(JOINT_STATE, "ros2msg", msgdef(JOINT_STATE).encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        if kind == "multiarray":  # what ros2_control's forward command controllers publish
            sid2 = w.register_schema("std_msgs/msg/Float64MultiArray", "ros2msg",
                                     FLOAT64_MULTI_ARRAY.encode())
            enc = serialize_dynamic("std_msgs/msg/Float64MultiArray", FLOAT64_MULTI_ARRAY)[
                "std_msgs/msg/Float64MultiArray"]
            crows = [np.frombuffer(bytes(enc({"layout": {"dim": [], "data_offset": 0},
                                              "data": tau[j].tolist()})), np.uint8)
                     for j in range(N)]
        else:
            sid2 = sid
            crows = cdr.joint_state(("rr_wheel", "rl_wheel", "fr_wheel", "fl_wheel")).fill(
                N, stamp=ns, position=0 * tau, velocity=0 * tau, effort=tau[:, ::-1])
        cid2 = w.register_channel("/wheel_torque_cmd", "cdr", sid2)
        for j in range(N):
            w.add_message(cid, int(ns[j]), rows[j].tobytes(), int(ns[j]), j)
            w.add_message(cid2, int(ns[j]) - 1000, crows[j].tobytes(), int(ns[j]), j)
        w.finish()
    return tau


@pytest.mark.parametrize("kind", ["multiarray", "joint_state"])
def test_effort_from_command_topic(tmp_path, kind):
    f = tmp_path / "x.mcap"
    tau = _write_with_command_topic(f, kind)
    with pytest.raises(LogError, match="effort missing"):
        read_log(f)
    lg = read_log(f, effort_topic="/wheel_torque_cmd")
    np.testing.assert_array_equal(lg.tau, tau)
    with pytest.raises(LogError, match="not found"):
        read_log(f, effort_topic="/nope")


def test_log_clock_and_jittered_stamps(tmp_path):
    t, _, _, _ = wheel_signals(N)
    rng = np.random.default_rng(0)
    good = START + np.round(t * 1e9).astype(np.int64)
    jitter = good + rng.integers(-2_000_000, 2_000_000, N)  # +-2 ms at 5 ms: 'linear'
    f = tmp_path / "x.mcap"
    _, phi, _, _ = write_joint_log(f, stamp_ns=jitter, log_ns=good)
    lg = read_log(f, clock="log")
    assert lg.clock == "log" and lg.warnings == []
    np.testing.assert_array_equal(lg.phi, phi)
    lg = read_log(f)  # header stamps: too much jitter to snap, interpolated
    assert lg.clock == "header" and any("interpolation" in w for w in lg.warnings)
    with pytest.raises(LogError, match="not on a grid"):
        read_log(f, resample="snap")


def test_linear_resampling_is_accurate(tmp_path):
    t = np.sort(np.random.default_rng(1).uniform(0, 2.0, N))  # irregular sampling
    phi = np.stack([np.sin(t + i) for i in range(4)], -1)
    f = tmp_path / "x.mcap"
    write_joint_log(f, stamp_ns=START + np.round(t * 1e9).astype(np.int64), phi=phi,
                    dphi=np.cos(phi), tau=np.cos(phi))
    lg = read_log(f, max_gap=0.1)
    tt = lg.t + (lg.start_ns - START) * 1e-9
    ref = np.stack([np.sin(tt + i) for i in range(4)], -1)
    assert np.max(np.abs(lg.phi - ref)) < 1e-3  # linear interpolation of a sine, dt ~ 5 ms


def test_gaps_fill_or_split(tmp_path):
    t, phi, dphi, tau = wheel_signals(1000)
    keep = np.ones(1000, bool)
    keep[300:305] = False  # 25 ms: filled
    keep[600:700] = False  # 0.5 s: splits
    f = tmp_path / "x.mcap"
    ns = START + np.round(t * 1e9).astype(np.int64)
    write_joint_log(f, n=int(keep.sum()), stamp_ns=ns[keep], phi=phi[keep], dphi=dphi[keep],
                    tau=tau[keep])
    with pytest.raises(LogError, match="2 segments"):
        read_log(f)
    segs = read_log_segments(f)
    assert [len(s.t) for s in segs] == [600, 300]
    k = np.arange(300, 305)
    lin = tau[299] + (tau[305] - tau[299]) * ((k - 299) / 6.0)[:, None]
    np.testing.assert_allclose(segs[0].tau[300:305], lin, rtol=1e-12)  # hold unknown: linear
    np.testing.assert_allclose(segs[0].phi[300:305], phi[300:305], atol=1e-3)
    np.testing.assert_array_equal(segs[1].phi, phi[700:])
    assert segs[1].start_ns == ns[700]
    lg = read_log(f, max_gap=1.0)
    assert len(lg.t) == 1000


def test_wrapped_angles_unwrapped(tmp_path):
    t, phi, dphi, tau = wheel_signals(N)
    f = tmp_path / "x.mcap"
    write_joint_log(f, phi=np.angle(np.exp(1j * phi)))
    lg = read_log(f)
    np.testing.assert_allclose(lg.phi - lg.phi[0], phi - phi[0], atol=1e-12)
    assert any("unwrapped" in w for w in lg.warnings)


def test_bag_directory_of_split_files(tmp_path):
    t, phi, dphi, tau = wheel_signals(1200)
    ns = START + np.round(t * 1e9).astype(np.int64)
    bag = tmp_path / "bag"
    bag.mkdir()
    for k in range(3):
        s = slice(400 * k, 400 * (k + 1))
        write_joint_log(bag / f"bag_{k}.mcap", stamp_ns=ns[s], phi=phi[s], dphi=dphi[s],
                        tau=tau[s])
    (bag / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n  - bag_0.mcap\n  - bag_1.mcap\n  - bag_2.mcap\n")
    lg = read_log(bag)
    np.testing.assert_array_equal(lg.phi, phi)
    assert read_log(bag / "metadata.yaml").phi.shape == (1200, 4)
    (bag / "bag_1.mcap").unlink()
    with pytest.raises(LogError, match="missing: bag_1.mcap"):
        read_log(bag)
    (bag / "metadata.yaml").unlink()
    with pytest.raises(LogError, match="2 .mcap files but no metadata.yaml"):
        read_log(bag)
    (bag / "bag_2.mcap").unlink()
    np.testing.assert_array_equal(read_log(bag).phi, phi[:400])  # one file: read it
    shutil.rmtree(bag)
    bag.mkdir()
    with pytest.raises(LogError, match="no .mcap files"):
        read_log(bag)


def test_short_log_threshold(tmp_path):
    f = tmp_path / "x.mcap"
    write_joint_log(f, n=150)
    assert len(read_log(f, min_duration=0.5).t) == 150
    with pytest.raises(LogError, match="0.745 s long"):
        read_log(f)


def test_velocity_missing_differentiated(tmp_path):
    t, phi, dphi, tau = wheel_signals(N)
    f = tmp_path / "x.mcap"
    names = ("fl", "fr", "rl", "rr")
    ns = START + np.round(t * 1e9).astype(np.int64)
    tmpl = cdr.Template()
    tmpl.time("stamp")
    tmpl.string("")
    tmpl.strings(list(names))
    tmpl.f64("position", 4, sequence=True)
    tmpl.f64("velocity", 0, sequence=True)
    tmpl.f64("effort", 4, sequence=True)
    rows = tmpl.fill(N, stamp=ns, position=phi, effort=tau)
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start("ros2", "t")
        sid = w.register_schema(JOINT_STATE, "ros2msg", msgdef(JOINT_STATE).encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        for j in range(N):
            w.add_message(cid, int(ns[j]), rows[j].tobytes(), int(ns[j]), j)
        w.finish()
    lg = read_log(f)
    assert any("velocity missing" in w for w in lg.warnings)
    assert np.max(np.abs(lg.dphi[5:-5] - dphi[5:-5])) < 1e-3


def _json_log(f, make_msg, n=N):
    t, phi, dphi, tau = wheel_signals(n)
    ns = START + np.round(t * 1e9).astype(np.int64)
    import json

    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start("", "test")
        sid = w.register_schema("JointStateJson", "jsonschema", b"{}")
        cid = w.register_channel("/joint_states_json", "json", sid)
        for j in range(n):
            msg = make_msg(int(ns[j]), phi[j].tolist(), dphi[j].tolist(), tau[j].tolist())
            w.add_message(cid, int(ns[j]), json.dumps(msg).encode(), int(ns[j]), j)
        w.finish()
    return phi, tau


def test_json_ros_style_joint_states(tmp_path):
    names = ["fl_wheel", "fr_wheel", "rl_wheel", "rr_wheel"]

    def ros(ns, p, v, e):
        return {"header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}},
                "name": names, "position": p, "velocity": v, "effort": e}

    f = tmp_path / "x.mcap"
    phi, tau = _json_log(f, ros)
    lg = read_log(f, topic="/joint_states_json")
    np.testing.assert_array_equal(lg.phi, phi)
    np.testing.assert_array_equal(lg.tau, tau)
    with pytest.raises(LogError, match="no joint-state topic"):
        read_log(f)  # the schema name says nothing: the topic must be named


def test_json_foxglove_without_effort(tmp_path):
    def fox(ns, p, v, e):
        return {"timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                "joints": [{"name": n, "position": p[i], "velocity": v[i]}
                           for i, n in enumerate(["fl", "fr", "rl", "rr"])]}

    f = tmp_path / "x.mcap"
    _json_log(f, fox)
    with pytest.raises(LogError, match="effort missing: this log cannot identify dynamics"):
        read_log(f, topic="/joint_states_json")
    assert read_log(f, topic="/joint_states_json", effort="absent").tau is None


def test_json_garbage_message(tmp_path):
    f = tmp_path / "x.mcap"
    _json_log(f, lambda ns, p, v, e: {"something": "else"})
    with pytest.raises(LogError, match="not a JSON joint state"):
        read_log(f, topic="/joint_states_json")
