"""Units of the position and velocity fields, ReadOptions, the unwrap rule, counter rollover."""

import dataclasses
import math

import numpy as np
import pytest
from _logs_util import START, wheel_signals, write_joint_log

from mecanum_jax import OptionError
from mecanum_jax.logs import ReadOptions, read_log, read_log_segments

N = 400
DT = 0.005
TICKS, GEAR = 42, 5  # the real robot of tests/test_logs_real.py: motor encoder, 5:1 gearbox


def _log(tmp_path, phi, dphi, name="u.mcap", **kw):
    f = tmp_path / name
    write_joint_log(f, n=len(phi), phi=phi, dphi=dphi, tau=False, **kw)
    return f


def test_ticks_and_motor_rad_per_min_become_wheel_units(tmp_path):
    _, phi, dphi, _ = wheel_signals(N)
    ticks = np.round(phi * TICKS * GEAR / (2 * np.pi))
    f = _log(tmp_path, ticks, dphi * GEAR * 60.0)
    o = ReadOptions(effort="absent", position_unit="ticks", counts_per_rev=TICKS,
                    gear_ratio=GEAR, velocity_unit="rad/min")
    lg = read_log(f, o)
    np.testing.assert_allclose(lg.phi, ticks * 2 * np.pi / (TICKS * GEAR), rtol=1e-12)
    np.testing.assert_allclose(lg.dphi, dphi, rtol=1e-12)
    assert not any("unwrap" in w for w in lg.warnings), lg.warnings  # cumulative: never unwrapped
    # keywords override the object's fields
    assert np.array_equal(read_log(f, o, velocity_unit="derive").phi, lg.phi)


@pytest.mark.parametrize(("unit", "factor"), [("rpm", 60 / (2 * np.pi)), ("rad/min", 60.0),
                                              ("ticks/s", 1000 / (2 * np.pi))])
def test_velocity_units(tmp_path, unit, factor):
    _, phi, dphi, _ = wheel_signals(N)
    f = _log(tmp_path, phi, dphi * factor)
    lg = read_log(f, effort="absent", velocity_unit=unit, encoder_side="wheel", counts_per_rev=1000)
    np.testing.assert_allclose(lg.dphi, dphi, rtol=1e-12)


def test_degrees_scales_and_derive(tmp_path):
    _, phi, dphi, _ = wheel_signals(N)
    scale = np.array([1.0, 2.0, 0.5, -1.0])
    f = _log(tmp_path, np.degrees(phi) / scale, dphi / scale)
    lg = read_log(f, effort="absent", position_unit="deg", position_scale=scale,
                  velocity_scale=tuple(scale))
    np.testing.assert_allclose(lg.phi, phi, rtol=1e-12)
    np.testing.assert_allclose(lg.dphi, dphi, rtol=1e-12)
    derived = read_log(f, effort="absent", position_unit="deg", position_scale=scale,
                       velocity_unit="derive")
    np.testing.assert_allclose(derived.dphi[1:-1], dphi[1:-1], atol=2e-3)


def test_wrapped_angles_unwrapped_before_differentiating(tmp_path):
    """Angles in (-pi, pi] without a velocity field gave 600 rad/s spikes."""
    _, phi, dphi, _ = wheel_signals(N)
    wrapped = np.angle(np.exp(1j * phi))
    f = _log(tmp_path, wrapped, np.full_like(phi, np.nan))
    lg = read_log(f, effort="absent")
    np.testing.assert_allclose(lg.phi - lg.phi[0], phi - phi[0], atol=1e-9)
    assert np.max(np.abs(lg.dphi[1:-1] - dphi[1:-1])) < 1e-3


def test_gap_does_not_shift_the_next_segment(tmp_path):
    """A 2 s gap shifted the second segment by 2 pi k with a "wrap" warning."""
    n = 1200
    t = DT * np.arange(n)
    t = np.where(t > 2.0, t + 2.0, t)  # a 2 s gap after 2 s
    phi = np.tile(3.0 * t[:, None], (1, 4)) * [1.0, 1.1, 0.9, 1.2]  # 6+ rad in the gap
    dphi = np.full_like(phi, 3.0) * [1.0, 1.1, 0.9, 1.2]
    stamps = START + np.round(t * 1e9).astype(np.int64)
    f = _log(tmp_path, phi, dphi, stamp_ns=stamps)
    a, b = read_log_segments(f, effort="absent")
    np.testing.assert_allclose(b.phi, phi[t > 2.0], atol=1e-12)
    assert not any("wrap" in w for w in b.warnings), b.warnings


def test_wrapped_angles_not_unwrapped_across_a_gap(tmp_path):
    n = 1200
    t = DT * np.arange(n)
    t = np.where(t > 2.0, t + 2.0, t)
    phi = np.tile(3.0 * t[:, None], (1, 4))
    stamps = START + np.round(t * 1e9).astype(np.int64)
    f = _log(tmp_path, np.angle(np.exp(1j * phi)), np.full_like(phi, 3.0), stamp_ns=stamps)
    a, b = read_log_segments(f, effort="absent")
    # each segment is continuous and starts within one turn of what was reported
    assert np.all(np.abs(np.diff(b.phi, axis=0)) < 0.1)
    assert -np.pi <= b.phi[0, 0] <= np.pi
    assert any("never across a gap" in w for w in a.warnings)


@pytest.mark.parametrize("bits", [16, 32])
def test_tick_counter_rollover_unrolled_with_a_warning(tmp_path, bits):
    m = 2**bits
    phi = np.linspace(0, 2000, N)[:, None] * [1, -1, 1, -1] + [m / 2 - 1000, -m / 2 + 1000, 0, 5]
    wrapped = (phi + m / 2) % m - m / 2  # a signed counter
    f = _log(tmp_path, wrapped, np.full_like(phi, np.nan))
    lg = read_log(f, effort="absent", position_unit="ticks", counts_per_rev=1000,
                  encoder_side="wheel")
    np.testing.assert_allclose(lg.phi - lg.phi[0], (phi - phi[0]) * 2 * np.pi / 1000, atol=1e-9)
    msgs = [w for w in lg.warnings if "rolled over" in w]
    assert len(msgs) == 2 and f"{bits}-bit" in msgs[0], lg.warnings


@pytest.mark.parametrize(("kw", "name"), [
    ({"position_unit": "ticks"}, "counts_per_rev"),
    ({"velocity_unit": "furlong"}, "velocity_unit"),
    ({"gear_ratio": 0.0}, "gear_ratio"),
    ({"position_scale": (1, 2)}, "position_scale"),
    ({"max_gap": math.inf}, "max_gap"),
    ({"kt": -1.0}, "kt"),
    ({"counts_per_rev": 2.5}, "counts_per_rev"),
    ({"pose_frames": ("world",)}, "pose_frames"),
    ({"position_scale_typo": 1.0}, "position_scale_typo"),
])
def test_bad_options_are_one_line_option_errors(tmp_path, kw, name):
    f = _log(tmp_path, *wheel_signals(50)[1:3])
    with pytest.raises(OptionError) as e:
        read_log(f, **kw)
    assert e.value.name == name and "\n" not in str(e.value)


def test_odom_topic_is_a_deprecated_alias(tmp_path):
    f = _log(tmp_path, *wheel_signals(N)[1:3])
    with pytest.warns(DeprecationWarning, match="pose_topic"):
        lg = read_log(f, effort="absent", odom_topic=None)
    assert lg.odom is None


def test_cli_flags_are_the_read_options():
    import argparse

    from mecanum_jax.cli._read_flags import add_read_arguments, read_options

    p = argparse.ArgumentParser()
    add_read_arguments(p)
    args = p.parse_args(["--position-unit", "ticks", "--counts-per-rev", "42", "--gear-ratio", "5",
                         "--velocity-unit", "rad/min", "--position-scale", "1,1,-1,1",
                         "--pose-frames", "world,robot", "--no-crc"])
    o = ReadOptions(**read_options(args))
    assert (o.position_unit, o.counts_per_rev, o.gear_ratio, o.velocity_unit) == (
        "ticks", 42, 5.0, "rad/min")
    assert o.position_scale == (1.0, 1.0, -1.0, 1.0) and o.pose_frames == ("world", "robot")
    assert o.validate_crcs is False
    cli_fields = {f.name for f in dataclasses.fields(ReadOptions)} - {"require_pose"}
    assert set(read_options(p.parse_args([]))) == cli_fields
    assert ReadOptions(**read_options(p.parse_args([]))) == ReadOptions()
