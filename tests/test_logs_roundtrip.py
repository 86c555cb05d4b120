"""simulate -> write -> read reproduces the arrays, for both encodings and both models."""

import dataclasses
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import mecanum_jax as mj
from mecanum_jax.logs import Sensor, read_log, simulate_log, write_log
from mecanum_jax.logs._codecs._joint_state import decode_joint_states
from mecanum_jax.logs._container._mcap import scan

RATE = 200.0
JSON_TOL = 0.0  # json.dumps writes repr(float): exact
CDR_TOL = 0.0  # float64 in CDR: exact
STAMP_TOL = 1e-9  # stamps are whole nanoseconds


@pytest.fixture(scope="module", params=["paper", "rolling"])
def run(request, tmp_path_factory):
    model = request.param
    d = tmp_path_factory.mktemp(model)
    path, traj = simulate_log(d / "run.mcap", excitation="multisine", duration=2.0, rate=RATE,
                              model=model, seed=3)
    return model, d, traj


@pytest.mark.parametrize("encoding", ["cdr", "json"])
def test_round_trip(run, encoding):
    model, d, traj = run
    f = d / f"rt_{encoding}.mcap"
    write_log(f, traj, mj.ModelParams.paper(), model=model, encoding=encoding)
    lg = read_log(f)
    np.testing.assert_allclose(lg.phi, np.asarray(traj.phi), rtol=0, atol=CDR_TOL)
    np.testing.assert_allclose(lg.dphi, np.asarray(traj.dphi), rtol=0, atol=CDR_TOL)
    np.testing.assert_allclose(lg.tau, np.asarray(traj.tau), rtol=0, atol=CDR_TOL)
    np.testing.assert_allclose(lg.t, np.asarray(traj.t), rtol=0, atol=STAMP_TOL)
    assert lg.dt == pytest.approx(1 / RATE, abs=1e-15)
    assert lg.hold == "zoh" and lg.clock == "header" and lg.warnings == []
    assert lg.truth["model"] == model
    p = mj.ModelParams.paper()
    for k in "ABCf":
        assert lg.truth[k] == float(getattr(p, k))
    assert lg.geometry == {k: float(getattr(p, k)) for k in ("R", "r", "sx", "sy")}
    assert lg.mass == pytest.approx(3.6, rel=1e-12)
    np.testing.assert_allclose(lg.odom["x"], np.asarray(traj.x_S), atol=1e-12)
    np.testing.assert_allclose(lg.odom["yaw"], np.asarray(traj.beta), atol=1e-12)
    np.testing.assert_allclose(lg.odom["w"], np.asarray(traj.v_body)[:, 2], atol=1e-12)
    assert lg.joint_names == ("front_left_wheel_joint", "front_right_wheel_joint",
                              "rear_left_wheel_joint", "rear_right_wheel_joint")


def test_fourth_mode_excited_in_paper_log(run):
    model, _, traj = run
    e4 = np.asarray(traj.dphi) @ np.array([1.0, 1.0, -1.0, -1.0])
    if model == "paper":
        assert np.std(e4) > 0.05 * np.std(np.asarray(traj.dphi))
    else:  # rolling: the wheels follow the platform, e4 . dphi = 0
        assert np.max(np.abs(e4)) < 1e-9


def test_fast_decoder_matches_mcap_ros2(run):
    _, d, _ = run
    f = d / "run.mcap"
    m = scan(f)
    (cid,) = [c.id for c in m.channels.values() if c.topic == "/joint_states"]
    (g,) = decode_joint_states(m.messages[cid])
    with open(f, "rb") as fh:
        ref = [msg for _, _, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()])
               .iter_decoded_messages(topics=["/joint_states"])]
    assert g.names == tuple(ref[0].name)
    np.testing.assert_array_equal(g.position, [r.position for r in ref])
    np.testing.assert_array_equal(g.velocity, [r.velocity for r in ref])
    np.testing.assert_array_equal(g.effort, [r.effort for r in ref])
    np.testing.assert_array_equal(g.sec, [r.header.stamp.sec for r in ref])
    np.testing.assert_array_equal(g.nanosec, [r.header.stamp.nanosec for r in ref])


def test_zoh_log_effort_is_what_drove_the_motion(run):
    """Re-simulating from the logged effort with its recorded hold gives the logged motion."""
    model, d, traj = run
    lg = read_log(d / "run.mcap")
    sub = 5
    re = mj.simulate(mj.ModelParams.paper(), mj.State.zeros(), lg.tau, lg.dt / sub,
                     (len(lg.t) - 1) * sub, model=lg.truth["model"], hold=lg.hold,
                     sample_dt=lg.dt, save_every=sub)
    np.testing.assert_allclose(np.asarray(re.dphi), lg.dphi, rtol=0, atol=1e-12)


def test_noisy_log(tmp_path):
    # 2 s at 200 Hz, as the module's logs: the same compiled simulation
    f, traj = simulate_log(tmp_path / "n.mcap", duration=2.0, sensor=Sensor.realistic(), seed=1)
    lg = read_log(f)
    assert len(lg.t) == len(traj.t)  # dropped messages filled
    assert lg.dt == pytest.approx(1 / RATE, rel=1e-4)
    q = 2 * np.pi / 4096
    assert np.max(np.abs(lg.phi - np.asarray(traj.phi))) < q  # quantised, maybe interpolated
    err = lg.dphi - np.asarray(traj.dphi)
    assert 0.005 < np.std(err) < 0.05
    assert any("jitter" in w for w in lg.warnings)
    assert lg.truth["sensor_ticks_per_rev"] == 4096


def test_current_effort_with_kt(tmp_path, run):
    _, _, traj = run
    f = tmp_path / "i.mcap"
    write_log(f, traj, mj.ModelParams.paper(), kt=0.05)
    raw = read_log(f, effort="torque")
    np.testing.assert_allclose(raw.tau * 0.05, np.asarray(traj.tau), rtol=1e-14, atol=1e-16)
    lg = read_log(f, kt=0.05)  # effort kind from the metadata
    assert lg.effort_kind == "current"
    np.testing.assert_allclose(lg.tau, np.asarray(traj.tau), rtol=1e-14, atol=1e-16)
    lg = read_log(f)
    assert any("current" in w for w in lg.warnings)


def test_batch_written_to_one_file_each(tmp_path, run):
    """A batch (robots on the leading axis, as ``jax.vmap(simulate)`` gives): here the module's
    trajectory twice, the second robot's torques negated (their values are not what is checked)."""
    _, _, traj = run
    p = mj.ModelParams.paper()
    A = np.array([1.0e-3, 1.2e-3])  # one parameter set per robot
    batch = jax.tree.map(lambda a: jnp.stack([a, a]), traj)
    batch = dataclasses.replace(batch, tau=jnp.stack([traj.tau, -traj.tau]))
    paths = write_log(tmp_path / "robot_{i:02d}.mcap", batch, p.replace(A=A))
    assert [x.name for x in paths] == ["robot_00.mcap", "robot_01.mcap"]
    for i, f in enumerate(paths):
        lg = read_log(f)
        np.testing.assert_array_equal(lg.tau, np.asarray(batch.tau[i]))
        assert lg.truth["A"] == A[i] and lg.truth["B"] == float(p.B)
    shared = write_log(tmp_path / "shared.mcap", batch, p)  # one parameter set for all
    assert [x.name for x in shared] == ["shared_0.mcap", "shared_1.mcap"]
    assert read_log(shared[1]).truth["A"] == float(p.A)


def test_write_is_atomic(tmp_path, run, monkeypatch):
    _, _, traj = run
    import mecanum_jax.logs._write._writer as w

    f = tmp_path / "a.mcap"

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(w, "_cdr_topics", boom)
    with pytest.raises(KeyboardInterrupt):
        write_log(f, traj, mj.ModelParams.paper())
    assert os.listdir(tmp_path) == []  # neither the final name nor a temporary is left
    monkeypatch.undo()
    write_log(f, traj, mj.ModelParams.paper())
    assert os.listdir(tmp_path) == ["a.mcap"]


def _channel_from_rows(tmp_path, rows):
    from mcap.writer import Writer

    from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef

    f = tmp_path / "rows.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start("ros2", "test")
        sid = w.register_schema(JOINT_STATE, "ros2msg", msgdef(JOINT_STATE).encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        for j, r in enumerate(rows):
            w.add_message(cid, 10**18 + j * 5_000_000, r, 10**18 + j * 5_000_000, j)
        w.finish()
    m = scan(f)
    return m.messages[cid]


def test_fast_decoder_padding_and_mixed_layouts(tmp_path):
    """Trailing middleware padding, varying frame ids and a corrupt message in one channel:
    the fast path templates each layout, the generic decoder takes what it cannot."""
    from mcap_ros2._dynamic import generate_dynamic

    from mecanum_jax.logs._container import _cdr as cdr
    from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef

    names = ("fl", "fr", "rl", "rr")
    rng = np.random.default_rng(0)
    n = 30
    pos, vel, eff = rng.normal(size=(3, n, 4))
    ns = 10**18 + 5_000_000 * np.arange(n)
    a = cdr.joint_state(names).fill(n, stamp=ns, position=pos, velocity=vel, effort=eff)
    b = cdr.joint_state(names, frame_id="base").fill(n, stamp=ns, position=pos, velocity=vel,
                                                     effort=eff)
    rows = []
    for j in range(n):
        r = (a if j % 3 else b)[j].tobytes()
        rows.append(r + b"\x00\x00" if j % 2 else r)  # some with 2 bytes of padding
    msgs = _channel_from_rows(tmp_path, rows)
    dec = generate_dynamic(JOINT_STATE, msgdef(JOINT_STATE))[JOINT_STATE]
    calls = []

    def generic(data):
        calls.append(1)
        return dec(data)

    (g,) = decode_joint_states(msgs, generic)
    assert not calls  # every layout templated
    np.testing.assert_array_equal(g.position, pos)
    np.testing.assert_array_equal(g.effort, eff)
    np.testing.assert_array_equal(g.index, np.arange(n))
    # a message the template parser cannot take goes to the generic decoder
    rows[7] = rows[7][:4] + b"\x00" * 4 + rows[7][8:]  # stamp changed only: still fast
    bad = bytearray(rows[11])
    bad[12:16] = (999).to_bytes(4, "little")  # frame_id length runs past the end
    rows[11] = bytes(bad)
    msgs = _channel_from_rows(tmp_path, rows)
    with pytest.raises(Exception):  # noqa: B017 - the generic decoder's own error
        decode_joint_states(msgs, generic)
    assert calls
    with pytest.raises(ValueError, match="fast decoder does not handle"):
        decode_joint_states(msgs, None)
