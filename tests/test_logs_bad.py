"""Generated bad logs: each gives one clear line naming the file and the problem (API and CLI)."""

import sqlite3

import numpy as np
import pytest
from _logs_util import START, write_joint_log

from mecanum_jax import cli
from mecanum_jax.logs import EFFORT_MISSING, LogError, read_log
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef

N = 400


def _nan_effort(f):
    _, _, _, tau = write_joint_log(f, n=N, tau=np.full((N, 4), np.nan))


def _stamps(f, sec, nsec):
    # log time equal to the (bad) stamps' intent, so no clock can rescue the file
    write_joint_log(f, n=N, sec=sec, nsec=nsec, log_ns=np.full(N, START))


def _backwards(f):
    ns = START + np.arange(N) * 5_000_000
    ns[200] = ns[198]
    write_joint_log(f, n=N, stamp_ns=ns)


def _duplicate(f):
    ns = START + np.arange(N) * 5_000_000
    ns[201] = ns[200]
    write_joint_log(f, n=N, stamp_ns=ns)


def _nanosec(f):
    sec = np.full(N, 1_700_000_000)
    nsec = (np.arange(N) * 5_000_000).astype(np.uint32)  # runs past 1e9 without a carry
    _stamps(f, sec, nsec)


CASES = {
    "missing topic": (lambda f: write_joint_log(f, topic="/wheels", schema_name="std_msgs/msg/X",
                                                schema_text="float64 x\n"),
                      "no joint-state topic"),
    "unknown joints": (lambda f: write_joint_log(f, names=("a", "b", "c", "d")),
                       "no front-left wheel joint"),
    "missing joint": (lambda f: write_joint_log(
        f, names=("front_left_wheel", "front_right_wheel", "rear_left_wheel", "lidar"),),
        "no rear-right wheel joint"),
    "ambiguous joints": (lambda f: write_joint_log(
        f, names=("fl_wheel", "front_left_wheel", "fr_wheel", "rl_wheel", "rr_wheel"),
        phi=np.zeros((N, 5)), dphi=np.zeros((N, 5)), tau=np.zeros((N, 5))),
        "several joints could be the front-left wheel"),
    "empty effort": (lambda f: write_joint_log(f, tau=False), EFFORT_MISSING),
    "nan effort": (_nan_effort, EFFORT_MISSING),
    "zero effort": (lambda f: write_joint_log(f, tau=np.zeros((N, 4))), "0 in every message"),
    "nanosec >= 1e9": (_nanosec, "nanosec"),
    "backwards": (_backwards, "goes backwards"),
    "duplicate": (_duplicate, "repeats"),
    "short": (lambda f: write_joint_log(f, n=150), "at least 1 s"),
    "one message": (lambda f: write_joint_log(f, n=1), "only 1 message"),
    "unknown encoding": (lambda f: write_joint_log(f, message_encoding="protobuf"),
                         "message encoding 'protobuf'"),
    "schema rejected": (lambda f: write_joint_log(f, schema_text=msgdef(JOINT_STATE).replace(
        "float64[] effort", "float64[ effort")), "ROS 2 parser rejects"),
    "message does not match its schema": (lambda f: write_joint_log(
        f, schema_text=msgdef(JOINT_STATE).replace("float64[] effort", "float64[] effort\nint64 x")),
        "does not decode as sensor_msgs/msg/JointState"),
    "wrong array length": (lambda f: write_joint_log(
        f, names=("front_left_wheel_joint", "front_right_wheel_joint", "rear_left_wheel_joint",
                  "rear_right_wheel_joint", "x"), phi=np.zeros((N, 5)), dphi=np.zeros((N, 5)),
        tau=np.full((N, 5), 0.01)), None),
    "zero stamps and log times": (lambda f: _stamps(f, np.zeros(N), np.zeros(N)),
                                  "header.stamp is zero"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_log_one_clear_line(tmp_path, case, capsys):
    make, match = CASES[case]
    f = tmp_path / "bad.mcap"
    make(f)
    if case == "wrong array length":
        # five names with five values: an extra joint, read fine
        assert read_log(f).phi.shape == (N, 4)
        return
    with pytest.raises(LogError) as e:
        read_log(f)
    msg = str(e.value)
    assert msg.startswith(str(f) + ": ") and "\n" not in msg
    if match:
        assert match in msg
    # the CLI: non-zero status, one line on stderr, no traceback
    rc = cli.main(["log-info", str(f)])
    out, err = capsys.readouterr()
    assert rc == 1 and "identify:  no (" in out and "identification:" not in out and "Traceback" not in out + err


def test_sqlite_bag(tmp_path, capsys):
    bag = tmp_path / "bag"
    bag.mkdir()
    db = bag / "bag_0.db3"
    sqlite3.connect(db).execute("create table t (x)").connection.commit()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  storage_identifier: "
                                       "sqlite3\n  relative_file_paths:\n  - bag_0.db3\n")
    for target in (bag, db):
        with pytest.raises(LogError, match="ros2 bag convert"):
            read_log(target)
        rc = cli.main(["log-info", str(target)])
        _, err = capsys.readouterr()
        assert rc == 2 and "ros2 bag convert" in err and len(err.strip().splitlines()) == 1
    renamed = tmp_path / "x.mcap"  # a db3 under another name
    renamed.write_bytes(db.read_bytes())
    with pytest.raises(LogError, match="SQLite"):
        read_log(renamed)


def test_corrupt_file_cli_exit_2_no_traceback(tmp_path, capsys):
    f = tmp_path / "x.mcap"
    write_joint_log(f)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    rc = cli.main(["log-info", str(f)])
    out, err = capsys.readouterr()
    assert rc == 2 and "truncated" in err and "Traceback" not in err
    assert err.count("\n") == 1
    with pytest.raises(LogError):
        cli.main(["--debug", "log-info", str(f)])  # --debug re-raises


def test_missing_file(tmp_path, capsys):
    rc = cli.main(["log-info", str(tmp_path / "nope.mcap")])
    assert rc == 2 and "no such file" in capsys.readouterr().err


def test_bad_header_stamps_fall_back_to_log_time(tmp_path):
    t = 0.005 * np.arange(N)
    sec = np.full(N, 1_700_000_000)
    nsec = (np.arange(N) * 5_000_000).astype(np.uint32)  # nonsense past 1 s
    f = tmp_path / "x.mcap"
    write_joint_log(f, n=N, sec=sec, nsec=nsec,
                    log_ns=START + np.round(t * 1e9).astype(np.int64))
    lg = read_log(f)
    assert lg.clock == "log" and any("nanosec" in w for w in lg.warnings)
    with pytest.raises(LogError, match="nanosec"):
        read_log(f, clock="header")


def test_partial_nan_samples_are_gaps(tmp_path):
    _, _, _, tau = write_joint_log(tmp_path / "ref.mcap", n=N)
    tau = tau.copy()
    tau[100:103] = np.nan
    f = tmp_path / "x.mcap"
    write_joint_log(f, n=N, tau=tau)
    lg = read_log(f)
    assert np.all(np.isfinite(lg.tau)) and any("NaN" in w for w in lg.warnings)
    tau[100:150] = np.nan  # 0.25 s: longer than max_gap
    write_joint_log(f, n=N, tau=tau)
    with pytest.raises(LogError, match="2 segments"):
        read_log(f, min_duration=0.4)


def test_implausible_values_are_dropped(tmp_path):
    _, phi, dphi, tau = write_joint_log(tmp_path / "ref.mcap", n=N)
    dphi = dphi.copy()
    dphi[50, 2] = 1e300  # a flipped exponent bit
    f = tmp_path / "x.mcap"
    write_joint_log(f, n=N, dphi=dphi)
    lg = read_log(f)
    assert any("wheel rate beyond" in w for w in lg.warnings)
    assert np.all(np.abs(lg.dphi) < 10)
