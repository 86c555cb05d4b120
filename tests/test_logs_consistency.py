"""Checks on every read: velocity vs positions (units, lag), digest, options vs metadata;
and log-info's verdict per command."""

import shutil

import numpy as np
import pytest
from _logs_util import wheel_signals, write_joint_log

from mecanum_jax import cli
from mecanum_jax.logs import RateCheck, read_log

N = 2000  # 10 s at 200 Hz
LAG_ATOL = 1e-3  # [s] a fifth of the 5 ms period: the parabola refines between samples


def _log(tmp_path, scale=1.0, shift=0, name="r.mcap", **kw):
    _, phi, dphi, tau = wheel_signals(N + shift)
    f = tmp_path / name  # the velocity of `shift` samples earlier than the position
    write_joint_log(f, n=N, phi=phi[shift:], dphi=dphi[:N] * scale, tau=tau[:N], **kw)
    return f


def test_consistent_log_has_no_warning(tmp_path):
    lg = read_log(_log(tmp_path))
    rc = lg.rate_check
    assert isinstance(rc, RateCheck) and rc.consistent and rc.message == ""
    np.testing.assert_allclose(rc.ratio, 1.0, atol=1e-3)
    assert abs(rc.lag_s) < LAG_ATOL
    assert not any("velocity field" in w for w in lg.warnings)


@pytest.mark.parametrize(("field", "unit", "ratio", "words"), [
    (60 / (2 * np.pi), "rad/s", 60 / (2 * np.pi), "probably in rpm, not rad/s"),
    (60.0, "rad/s", 60.0, "probably in rad/min, not rad/s"),
    (1.0, "rpm", 2 * np.pi / 60, "probably in rad/s, not rpm"),
    (5.0, "rad/s", 5.0, "other shaft of a gear of ratio about 5"),
    (1.12, "rad/s", 1.12, "a factor of 1.12 that matches no unit"),
])
def test_velocity_in_other_units_is_named_with_its_factor(tmp_path, field, unit, ratio, words):
    """rpm read as rad/s gave a confident 9.5x fit."""
    lg = read_log(_log(tmp_path, field), velocity_unit=unit)  # field: the logged unit per rad/s
    rc = lg.rate_check
    assert not rc.consistent and words in rc.message, rc.message
    np.testing.assert_allclose(rc.ratio, ratio, rtol=1e-3)
    assert rc.message in lg.warnings and "\n" not in rc.message


def test_lag_of_the_velocity_field(tmp_path):
    lg = read_log(_log(tmp_path, shift=4))  # velocity published 4 samples (20 ms) late
    assert lg.rate_check.lag_s == pytest.approx(0.02, abs=LAG_ATOL)


def test_no_rate_check_without_both_fields(tmp_path):
    f = _log(tmp_path)
    assert read_log(f, velocity_unit="derive").rate_check is None


def test_digest_detects_the_same_content(tmp_path):
    """The same log passed twice must be recognisable."""
    a = _log(tmp_path, name="a.mcap")
    b = tmp_path / "b.mcap"
    shutil.copy(a, b)
    c = _log(tmp_path, scale=1.01, name="c.mcap")
    da, db, dc = (read_log(f).digest for f in (a, b, c))
    assert len(da) == 64 and da == db and da != dc


def test_effort_override_contradicting_the_metadata_is_a_warning(tmp_path):
    """--effort torque on a log whose metadata says current, unflagged."""
    f = _log(tmp_path, metadata={"robot": {"effort": "current"}})
    lg = read_log(f, effort="torque")
    assert lg.meta_effort == "current"
    assert any("effort='torque'" in w and "current" in w for w in lg.warnings), lg.warnings
    assert not any("contradicts" in w for w in read_log(f).warnings)


def test_log_info_says_per_command_why(tmp_path, capsys):
    """`log-info --effort absent` said "identification: yes", then identify refused."""
    f = _log(tmp_path)
    assert cli.main(["log-info", "--effort", "absent", str(f)]) == 0
    out = capsys.readouterr().out
    assert "identify:  no (no effort)" in out and "identification:" not in out
    assert "calibrate: no (no ground truth; pose-like topics:" in out
    assert "simulate:  no" in out
    assert cli.main(["log-info", str(f)]) == 0
    out = capsys.readouterr().out
    assert "identify:  yes (torque effort)" in out and "identification:" not in out


def test_a_wheel_that_never_turns_is_named(tmp_path):
    _, phi, dphi, tau = wheel_signals(N)
    phi[:, 2], dphi[:, 2] = 0.0, 0.0
    f = tmp_path / "dead.mcap"
    write_joint_log(f, n=N, phi=phi, dphi=dphi, tau=tau)
    lg = read_log(f)
    assert any("wheel(s) [3] never turn" in w for w in lg.warnings), lg.warnings
    assert np.isnan(lg.rate_check.ratio[2]) and lg.rate_check.consistent
