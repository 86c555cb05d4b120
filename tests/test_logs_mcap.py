"""The MCAP scanner against the conformance suite, the mcap library, and damaged files."""

import json
import pathlib
import shutil

import numpy as np
import pytest
from _logs_util import write_joint_log
from mcap.reader import make_reader

from mecanum_jax.logs import LogError, read_log
from mecanum_jax.logs._container._mcap import scan

DATA = pathlib.Path(__file__).parent / "data"
CONFORMANCE = sorted((DATA / "conformance").glob("*/*.mcap"))
ROSBAG2 = sorted((DATA / "rosbag2").glob("*.mcap"))


def _expected(path):
    recs = json.loads(path.with_suffix(".json").read_text())["records"]
    out = {}
    for r in recs:
        out.setdefault(r["type"], []).append(dict(r["fields"]))
    return out


def test_conformance_suite_is_complete():
    assert len(CONFORMANCE) == 416
    features = {f for p in CONFORMANCE for f in p.stem.split("-")[1:]}
    assert features == {"ch", "mx", "st", "rsh", "rch", "ax", "mdx", "chx", "sum", "pad"}


@pytest.mark.parametrize("path", CONFORMANCE, ids=lambda p: p.stem)
def test_conformance_file_read_as_expected(path):
    exp = _expected(path)
    m = scan(path)
    got = [(str(c), str(s), str(lt), str(pt), [str(b) for b in d])
           for c, s, lt, pt, d in m.iter_messages()]
    want = [(r["channel_id"], r["sequence"], r["log_time"], r["publish_time"], r["data"])
            for r in exp.get("Message", [])]
    assert got == want
    for r in exp.get("Channel", []):
        c = m.channels[int(r["id"])]
        assert (c.topic, c.message_encoding, str(c.schema_id), c.metadata) == (
            r["topic"], r["message_encoding"], r["schema_id"], r["metadata"])
    for r in exp.get("Schema", []):
        s = m.schemas[int(r["id"])]
        assert (s.name, s.encoding, [str(b) for b in s.data]) == (r["name"], r["encoding"],
                                                                  r["data"])
    assert m.metadata == [(r["name"], r["metadata"]) for r in exp.get("Metadata", [])]
    assert [(a.name, a.media_type, [str(b) for b in a.data], str(a.log_time))
            for a in m.attachments] == [(r["name"], r["media_type"], r["data"], r["log_time"])
                                        for r in exp.get("Attachment", [])]
    header = exp["Header"][0]
    assert (m.profile, m.library) == (header["profile"], header["library"])


@pytest.mark.parametrize("path", CONFORMANCE[::7], ids=lambda p: p.stem)
def test_conformance_files_rejected_cleanly_by_read_log(path):
    # none holds wheel data: each must give one LogError line, never another exception
    with pytest.raises(LogError) as e:
        read_log(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


def _library_messages(path):
    with open(path, "rb") as fh:
        r = make_reader(fh)
        return sorted((c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                      for _, c, m in r.iter_messages(log_time_order=False))


def _scanned_messages(path):
    m = scan(path)
    return sorted((m.channels[c].topic, lt, pt, s, d) for c, s, lt, pt, d in m.iter_messages())


@pytest.mark.parametrize("path", ROSBAG2, ids=lambda p: p.stem)
def test_rosbag2_files_match_mcap_library(path):
    assert _scanned_messages(path) == _library_messages(path)


@pytest.mark.parametrize("path", ROSBAG2, ids=lambda p: p.stem)
def test_rosbag2_files_without_wheels_reported(path):
    with pytest.raises(LogError, match="no joint-state topic"):
        read_log(path)


@pytest.mark.parametrize("kw", [dict(compression="zstd"), dict(compression="lz4"),
                                dict(compression="none"), dict(chunked=False),
                                dict(indexed=False), dict(chunked=False, indexed=False)],
                         ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items()))
def test_layouts_match_library_and_read(tmp_path, kw):
    f = tmp_path / "x.mcap"
    _, phi, dphi, tau = write_joint_log(f, **kw)
    assert _scanned_messages(f) == _library_messages(f)
    lg = read_log(f)
    np.testing.assert_array_equal(lg.phi, phi)
    np.testing.assert_array_equal(lg.tau, tau)
    assert any("unindexed" in w for w in lg.warnings) == (not kw.get("indexed", True))
    assert any("unchunked" in w for w in lg.warnings) == (not kw.get("chunked", True))


@pytest.fixture(scope="module")
def good_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("good") / "good.mcap"
    write_joint_log(f, n=300)
    return f


def test_every_flipped_bit_detected_or_harmless(good_file, tmp_path):
    data = good_file.read_bytes()
    ref = read_log(good_file)
    rng = np.random.default_rng(0)
    positions = np.unique(np.concatenate([np.arange(0, 64), rng.integers(0, len(data), 150),
                                          np.arange(len(data) - 64, len(data))]))
    detected = 0
    for pos in positions:
        bad = bytearray(data)
        bad[pos] ^= 1 << int(rng.integers(0, 8))
        f = tmp_path / "flip.mcap"
        f.write_bytes(bytes(bad))
        try:
            lg = read_log(f)
        except LogError as e:
            assert "\n" not in str(e) and str(f) in str(e)
            detected += 1
            continue
        # a bit the format does not use (e.g. an unread summary offset) may change nothing
        np.testing.assert_array_equal(lg.phi, ref.phi)
        np.testing.assert_array_equal(lg.tau, ref.tau)
    assert detected >= 0.9 * len(positions)


def test_flipped_bits_without_crcs_never_crash(good_file, tmp_path):
    """As in a rosbag2 file with zero CRCs: damage is an error line or changed numbers."""
    data = good_file.read_bytes()
    rng = np.random.default_rng(1)
    outcomes = set()
    for pos in rng.integers(0, len(data), 300):
        bad = bytearray(data)
        bad[pos] ^= 1 << int(rng.integers(0, 8))
        f = tmp_path / "flip.mcap"
        f.write_bytes(bytes(bad))
        try:
            read_log(f, validate_crcs=False)
            outcomes.add("read")
        except LogError as e:
            assert "\n" not in str(e)
            outcomes.add("error")
    assert outcomes == {"read", "error"}


def test_crc_mismatch_named(good_file, tmp_path):
    data = bytearray(good_file.read_bytes())
    data[len(data) // 3] ^= 0x10  # inside the (compressed) chunk
    f = tmp_path / "flip.mcap"
    f.write_bytes(bytes(data))
    with pytest.raises(LogError, match="CRC mismatch|decompress|corrupt"):
        read_log(f)
    # without CRC validation, the damage shows up elsewhere or not at all, never as a crash
    try:
        read_log(f, validate_crcs=False)
    except LogError:
        pass


@pytest.mark.parametrize("frac", [0.0, 0.05, 0.3, 0.6, 0.95, 0.999])
def test_truncated_file(good_file, tmp_path, frac):
    data = good_file.read_bytes()
    f = tmp_path / "cut.mcap"
    f.write_bytes(data[: int(len(data) * frac)])
    with pytest.raises(LogError, match="truncated|not an MCAP|magic"):
        read_log(f)


def test_truncated_file_read_up_to_last_chunk(tmp_path):
    f = tmp_path / "long.mcap"
    write_joint_log(f, n=4000, chunked=False)
    data = f.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    lg = read_log(cut, allow_truncated=True, validate_crcs=True)
    assert any("truncated" in w for w in lg.warnings)
    assert 0 < len(lg.t) < 4000


def test_not_mcap(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"hello world, this is not mcap" * 10)
    with pytest.raises(LogError, match="not an MCAP file"):
        read_log(f)


def test_unknown_compression(good_file, tmp_path):
    data = good_file.read_bytes()
    i = data.find(b"zstd")
    assert i > 0
    f = tmp_path / "comp.mcap"
    f.write_bytes(data[:i] + b"zzzz" + data[i + 4:])
    with pytest.raises(LogError, match="unknown compression 'zzzz'"):
        read_log(f, validate_crcs=False)


@pytest.mark.parametrize("name, topic, match", [
    ("wrong_rmw_test_0", "/test_topic", "message encoding 'wrong_format'"),
    ("bag_with_topics_and_service_events", "/test_service1/_service_event",
     "ROS 2 parser rejects"),
    ("cdr_test_0", "/test_topic", "do not decode"),  # decodes, but is no JointState
    ("talker", "/nope", "topic '/nope' not found"),
])
def test_rosbag2_topics_forced_give_clear_errors(name, topic, match):
    path = DATA / "rosbag2" / f"{name}.mcap"
    with pytest.raises(LogError, match=match) as e:
        read_log(path, topic=topic)
    assert "\n" not in str(e.value) and str(path) in str(e.value)


def test_rosbag2_bag_directory(tmp_path):
    bag = tmp_path / "talker"
    bag.mkdir()
    shutil.copy(DATA / "rosbag2" / "talker.mcap", bag / "talker.mcap")
    shutil.copy(DATA / "rosbag2" / "talker_metadata.yaml", bag / "metadata.yaml")
    with pytest.raises(LogError, match="no joint-state topic") as e:
        read_log(bag)
    assert "/topic [std_msgs/msg/String]" in str(e.value)
