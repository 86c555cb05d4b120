"""The writer's pieces: CDR templates against mcap-ros2-support's encoder, sensor effects,
metadata, options."""

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

import mecanum_jax as mj
from mecanum_jax.logs import Sensor, read_log, write_log
from mecanum_jax.logs._container import _cdr as cdr
from mecanum_jax.logs._container._mcap import scan
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, ODOMETRY, TF_MESSAGE, msgdef


def _encoder(datatype):
    return serialize_dynamic(datatype, msgdef(datatype))[datatype]


def _time(ns):
    return {"sec": int(ns // 10**9), "nanosec": int(ns % 10**9)}


@pytest.mark.parametrize("names", [("a", "bb", "ccc", "dddd"),
                                   ("front_left_wheel_joint", "front_right_wheel_joint",
                                    "rear_left_wheel_joint", "rear_right_wheel_joint")])
@pytest.mark.parametrize("frame", ["", "base", "odom_"])
def test_joint_state_bytes_match_reference_encoder(names, frame):
    rng = np.random.default_rng(0)
    n = 5
    ns = 1_700_000_000 * 10**9 + rng.integers(0, 10**12, n)
    pos, vel, eff = rng.normal(size=(3, n, 4))
    rows = cdr.joint_state(names, frame_id=frame).fill(n, stamp=ns, position=pos, velocity=vel,
                                                       effort=eff)
    enc = _encoder(JOINT_STATE)
    for j in range(n):
        ref = enc({"header": {"stamp": _time(ns[j]), "frame_id": frame}, "name": list(names),
                   "position": pos[j].tolist(), "velocity": vel[j].tolist(),
                   "effort": eff[j].tolist()})
        assert rows[j].tobytes() == bytes(ref)


def test_odometry_and_tf_bytes_match_reference_encoder():
    rng = np.random.default_rng(1)
    n = 3
    ns = 1_700_000_000 * 10**9 + rng.integers(0, 10**12, n)
    pose, twist = rng.normal(size=(n, 7)), rng.normal(size=(n, 6))
    rows = cdr.odometry().fill(n, stamp=ns, pose=pose, twist=twist)
    tf = cdr.tf_message([("odom", "base_link"), ("base_link", "wheel")]).fill(
        n, stamp0=ns, tf0=pose, stamp1=ns, tf1=pose[::-1])
    enc_o, enc_t = _encoder(ODOMETRY), _encoder(TF_MESSAGE)

    def xyz(v):
        return {"x": v[0], "y": v[1], "z": v[2]}

    def q(v):
        return {"x": v[0], "y": v[1], "z": v[2], "w": v[3]}

    for j in range(n):
        p, t = pose[j].tolist(), twist[j].tolist()
        ref = enc_o({"header": {"stamp": _time(ns[j]), "frame_id": "odom"},
                     "child_frame_id": "base_link",
                     "pose": {"pose": {"position": xyz(p), "orientation": q(p[3:])},
                              "covariance": [0.0] * 36},
                     "twist": {"twist": {"linear": xyz(t), "angular": xyz(t[3:])},
                               "covariance": [0.0] * 36}})
        assert rows[j].tobytes() == bytes(ref)
        p2 = pose[::-1][j].tolist()
        ref = enc_t({"transforms": [
            {"header": {"stamp": _time(ns[j]), "frame_id": "odom"}, "child_frame_id": "base_link",
             "transform": {"translation": xyz(p), "rotation": q(p[3:])}},
            {"header": {"stamp": _time(ns[j]), "frame_id": "base_link"}, "child_frame_id": "wheel",
             "transform": {"translation": xyz(p2), "rotation": q(p2[3:])}}]})
        assert tf[j].tobytes() == bytes(ref)


def test_sensor_effects():
    n = 20000
    t = 0.005 * np.arange(n)
    phi = np.tile(np.linspace(0, 50, n)[:, None], (1, 4))
    dphi = np.ones((n, 4))
    tau = np.tile(np.sin(t)[:, None], (1, 4))
    s = Sensor(ticks_per_rev=1000, velocity_std=0.1, effort_rel=0.02, stamp_jitter=1e-4,
               latency=2e-3, latency_jitter=1e-4, drop=0.01)
    out = s.apply(t, phi, dphi, tau, seed=5)
    q = 2 * np.pi / 1000
    np.testing.assert_allclose(out["phi"] / q, np.round(out["phi"] / q), atol=1e-9)
    assert np.max(np.abs(out["phi"] - phi)) <= q / 2 + 1e-12
    assert np.std(out["dphi"] - dphi) == pytest.approx(0.1, rel=0.03)
    rms = np.sqrt(np.mean(tau**2))
    assert np.std(out["tau"] - tau) == pytest.approx(0.02 * rms, rel=0.03)
    assert np.std(out["stamp"] - t) == pytest.approx(1e-4, rel=0.05)
    assert np.mean(out["log"] - t) == pytest.approx(2e-3, rel=0.02)
    assert np.all(np.diff(out["log"]) >= 0) and np.all(np.diff(out["stamp"]) > 0)
    assert 1 - out["keep"].mean() == pytest.approx(0.01, abs=0.003)
    again = s.apply(t, phi, dphi, tau, seed=5)
    assert all(np.array_equal(out[k], again[k]) for k in out)  # seeded
    assert not np.array_equal(s.apply(t, phi, dphi, tau, seed=6)["tau"], out["tau"])
    ideal = Sensor().apply(t, phi, dphi, tau)
    assert np.array_equal(ideal["phi"], phi) and ideal["keep"].all()


@pytest.fixture(scope="module")
def traj():
    tau = 0.05 * np.sin(np.arange(301)[:, None] / 30.0 + np.arange(4))
    return mj.simulate(mj.ModelParams.paper(), mj.State.zeros(), tau, 0.005, 300,
                       sample_dt=0.005)


def test_metadata_records_and_file_layout(tmp_path, traj):
    f = write_log(tmp_path / "x.mcap", traj, mj.ModelParams.paper(), model="paper",
                  metadata={"operator": {"name": "test"}}, simulation_info={"note": "n"})
    m = scan(f)
    md = dict(m.metadata)
    assert set(md) == {"robot", "simulation", "operator"}
    assert md["robot"]["joints"].split(",")[0] == "front_left_wheel_joint"
    assert md["simulation"]["hold"] == "zoh" and md["simulation"]["note"] == "n"
    assert m.profile == "ros2" and m.chunked and m.indexed
    assert {c.topic for c in m.channels.values()} == {"/joint_states", "/odom", "/tf"}
    assert all(c.message_encoding == "cdr" and m.schemas[c.schema_id].encoding == "ros2msg"
               for c in m.channels.values())
    assert m.statistics["message_count"] == 3 * 301
    raw = f.read_bytes()
    assert raw.count(b"zstd") >= 1  # zstd chunks
    no_truth = write_log(tmp_path / "y.mcap", traj, mj.ModelParams.paper(), truth=False)
    lg = read_log(no_truth)
    assert lg.truth is None and lg.hold is None and lg.geometry is not None


def test_custom_joint_names_and_json_encoding(tmp_path, traj):
    names = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
    f = write_log(tmp_path / "x.mcap", traj, mj.ModelParams.paper(), joint_names=names,
                  encoding="json")
    m = scan(f)
    assert m.profile == ""
    assert {m.schemas[c.schema_id].name for c in m.channels.values()} == {
        "foxglove.JointStates", "foxglove.Odometry", "foxglove.FrameTransform"}
    assert read_log(f).joint_names == names


def test_bad_writer_options(tmp_path, traj):
    p = mj.ModelParams.paper()
    with pytest.raises(ValueError, match="encoding"):
        write_log(tmp_path / "x.mcap", traj, p, encoding="xml")
    with pytest.raises(ValueError, match="joint_names"):
        write_log(tmp_path / "x.mcap", traj, p, joint_names=("a", "a", "b", "c"))
    with pytest.raises(ValueError, match="compression"):
        write_log(tmp_path / "x.mcap", traj, p, compression="gzip")
    assert not list(tmp_path.iterdir())
