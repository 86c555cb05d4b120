"""The logs of a real robot (``$MECANUM_REAL_LOGS/polimi-2022``: never committed, see its README).

Ticks of the motor encoder (N = 42 counts per motor revolution, gear ratio T = 5), motor speed in
rad/min, no effort, OptiTrack PoseStamped on /robot/pose at 169 Hz with held samples.
"""

import os
import pathlib

import numpy as np
import pytest

from mecanum_jax.logs import ReadOptions, read_log

ROOT = pathlib.Path(os.environ.get("MECANUM_REAL_LOGS",
                                   pathlib.Path(__file__).resolve().parents[1] / ".." / "shared"
                                   / "real-logs")) / "polimi-2022"
BAGS = {"bag1": 58.8, "bag2": 103.4}  # name -> duration [s] (README there)
POLIMI = ReadOptions(effort="absent", position_unit="ticks", counts_per_rev=42, gear_ratio=5,
                     velocity_unit="rad/min")
R_NOMINAL = 0.070  # rolling radius [m], the robot's documentation
PATH_RTOL = 0.15  # nominal geometry dead-reckons 4-8% of the path wrong; 300x units fail


def _bag(name):
    f = ROOT / f"{name}.mcap"
    if not f.is_file():
        pytest.skip(f"real robot log {f} absent (set MECANUM_REAL_LOGS to the real-logs folder)")
    return f


@pytest.mark.parametrize("name", sorted(BAGS))
def test_real_log_units_and_ground_truth(name):
    lg = read_log(_bag(name), POLIMI)
    assert lg.duration == pytest.approx(BAGS[name], abs=0.2)
    assert lg.joint_names == ("front_left", "front_right", "rear_left", "rear_right")
    assert not any("unwrap" in w for w in lg.warnings), lg.warnings  # cumulative ticks
    p = lg.pose
    assert p.topic == "/robot/pose" and p.msgtype == "geometry_msgs/msg/PoseStamped"
    assert p.frame == "world" and p.n_held > 1000 and len(p) > 5000
    assert np.all(np.diff(p.t) > 0) and abs(p.t[0]) < 0.2
    # the wheel angles, through the nominal kinematics, travel the capture system's path
    tg = np.arange(0, lg.duration, 0.25)
    x, y = np.interp(tg, p.t, p.x), np.interp(tg, p.t, p.y)
    truth = np.sum(np.hypot(np.diff(x), np.diff(y)))
    d = np.diff(np.stack([np.interp(tg, lg.t, lg.phi[:, i]) for i in range(4)], -1), axis=0)
    vx = R_NOMINAL / 4 * d.sum(1)
    vy = R_NOMINAL / 4 * (-d[:, 0] + d[:, 1] + d[:, 2] - d[:, 3])
    assert np.sum(np.hypot(vx, vy)) == pytest.approx(truth, rel=PATH_RTOL)


def test_real_log_ticks_are_never_unwrapped():
    """np.unwrap on cumulative ticks; read as radians they stay as logged."""
    f = _bag("bag1")
    lg = read_log(f, effort="absent", pose_topic=None)
    assert any("cumulative, so they are not unwrapped" in w for w in lg.warnings), lg.warnings
    ticks = read_log(f, POLIMI, pose_topic=None).phi * 42 * 5 / (2 * np.pi)
    np.testing.assert_allclose(lg.phi, ticks, atol=1e-6)


def test_real_log_velocity_units_checked_against_the_ticks():
    f = _bag("bag2")
    wrong = read_log(f, POLIMI, velocity_unit="rad/s", pose_topic=None).rate_check
    assert not wrong.consistent and "probably in rad/min, not rad/s" in wrong.message
    right = read_log(f, POLIMI, pose_topic=None).rate_check
    # this robot's speed field runs 12% fast against its ticks at the nominal N and T: flagged,
    # and left for the calibration to sort out (it determines k/(N T) and k/T separately)
    assert np.all((right.ratio > 1.08) & (right.ratio < 1.16)), right.ratio
    assert not right.consistent and "matches no unit" in right.message
    assert 0.0 < right.lag_s < 0.1
