"""Joint states merged by joint name and time: passive joints in their own
messages, one message per wheel joint (as robot_state_publisher users publish them)."""

import numpy as np
import pytest
from _logs_util import START, wheel_signals
from mcap.writer import Writer

from mecanum_jax import cli
from mecanum_jax.logs import read_log
from mecanum_jax.logs._container import _cdr as cdr
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef

N = 400
DT = 0.005
NAMES = ("fl_wheel_joint", "fr_wheel_joint", "rl_wheel_joint", "rr_wheel_joint")


def _write(path, messages):
    """messages: (log_ns, stamp_ns, names, position, velocity, effort) in log order."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name=JOINT_STATE, encoding="ros2msg",
                                data=msgdef(JOINT_STATE).encode())
        cid = w.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        for j, (lt, st, names, p, v, e) in enumerate(messages):
            row = cdr.joint_state(names).fill(1, stamp=[st], position=[p], velocity=[v],
                                              effort=[e])
            w.add_message(channel_id=cid, log_time=int(lt), publish_time=int(lt), sequence=j,
                          data=row[0].tobytes())
        w.finish()


def _signals():
    t, phi, dphi, tau = wheel_signals(N, DT)
    return START + np.round(t * 1e9).astype(np.int64), phi, dphi, tau


def test_passive_joint_in_its_own_messages(tmp_path):
    ns, phi, dphi, tau = _signals()
    msgs = []
    for i in range(N):
        msgs.append((ns[i], ns[i], NAMES, phi[i], dphi[i], tau[i]))
        msgs.append((ns[i] + 1000, ns[i] + 1000, ("lidar_joint",), [0.3], [0.0], [0.0]))
    f = tmp_path / "lidar.mcap"
    _write(f, msgs)
    lg = read_log(f)
    assert lg.joint_names == NAMES
    np.testing.assert_array_equal(lg.phi, phi)
    np.testing.assert_array_equal(lg.tau, tau)


@pytest.mark.parametrize("stagger_ns", [0, 1_000_000])
def test_one_message_per_wheel_joint(tmp_path, stagger_ns):
    ns, phi, dphi, tau = _signals()
    msgs = []
    for i in range(N):
        for w in range(4):  # each wheel its own message, 1 ms apart (or at the same stamp)
            st = ns[i] + w * stagger_ns
            msgs.append((st + 200_000, st, (NAMES[w],), [phi[i, w]], [dphi[i, w]], [tau[i, w]]))
    f = tmp_path / "per_wheel.mcap"
    _write(f, msgs)
    lg = read_log(f, max_gap=0.1)
    assert lg.joint_names == NAMES and lg.clock == "header"
    if stagger_ns == 0:
        np.testing.assert_array_equal(lg.phi, phi)
        np.testing.assert_array_equal(lg.tau, tau)
    else:  # wheels 2-4 interpolated onto wheel 1's times (the first instant precedes them)
        assert len(lg.t) == N - 1
        assert any("wheel(s) [2, 3, 4] interpolated onto the times of wheel 1" in w
                   for w in lg.warnings), lg.warnings
        t_ref = ns[1:].astype(float)
        for w in range(4):
            own = ns + w * stagger_ns
            np.testing.assert_allclose(lg.phi[:, w], np.interp(t_ref, own, phi[:, w]), atol=1e-12)
            np.testing.assert_allclose(lg.dphi[:, w], np.interp(t_ref, own, dphi[:, w]),
                                       atol=1e-12)


def test_joints_option_with_per_wheel_messages(tmp_path, capsys):
    """`--joints` names wheels that the recogniser cannot: it must work on split messages too."""
    ns, phi, dphi, tau = _signals()
    names = ("m1", "m2", "m3", "m4")
    msgs = [(ns[i], ns[i], (names[w],), [phi[i, w]], [dphi[i, w]], [tau[i, w]])
            for i in range(N) for w in range(4)]
    msgs += [(ns[i] + 10, ns[i] + 10, ("lidar_joint",), [0.0], [0.0], [0.0]) for i in range(N)]
    f = tmp_path / "named.mcap"
    _write(f, msgs)
    lg = read_log(f, joints=names)
    np.testing.assert_array_equal(lg.dphi, dphi)
    assert cli.main(["log-info", "--joints", "m1,m2,m3,m4", str(f)]) == 0
    assert "1 front-left = m1" in capsys.readouterr().out
