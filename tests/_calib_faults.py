"""Faulty copies of a log with ground truth, one realistic fault each.

``copy_with(src, dst, fault)`` copies an MCAP file record by record, the ground-truth messages
(geometry_msgs PoseStamped or nav_msgs Odometry) changed by ``fault``: a function of a dict
of arrays ``stamp`` (n,) [ns], ``log`` (n,) [ns], ``p`` (n, 3) [m], ``q`` (n, 4) x, y, z, w that
returns the changed dict (the same n). The faults below are the ones a motion-capture log in the
wild has. Everything else of the file (joint states, metadata) is copied unchanged.
"""

from __future__ import annotations

import json
import struct

import numpy as np

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry")


def run_calibrate(path, *flags, capsys, json_path=None):
    """rc, stdout, stderr and the JSON result (or None) of one ``mecanum-jax calibrate`` run."""
    from mecanum_jax.cli import main

    args = ["calibrate", str(path), *flags]
    if json_path is not None:
        args += ["--json", str(json_path)]
    rc = main(args)
    out = capsys.readouterr()
    d = json.loads(json_path.read_text()) if json_path is not None and json_path.exists() else None
    return rc, out.out, out.err, d


def _pose_of(m):
    return m.pose.pose if hasattr(m.pose, "pose") else m.pose


_SOURCES: dict = {}  # what copy_with read of each source file (read and decoded once per process)


def _cdr_offsets(data: bytes, odometry: bool) -> tuple[str, int]:
    """Byte order and offset of the pose (position x, y, z, orientation x, y, z, w: float64) in
    one CDR-encoded PoseStamped or Odometry: after the 4-byte encapsulation header, the stamp
    (int32 sec, uint32 nanosec at bytes 4-12), frame_id (and child_frame_id) as uint32 length +
    bytes, then 8-byte aligned from the end of the encapsulation header."""
    order = "<" if data[1] & 1 else ">"
    off = 12
    for _ in range(2 if odometry else 1):
        off += -(off - 4) % 4
        off += 4 + struct.unpack_from(order + "I", data, off)[0]
    return order, off + -(off - 4) % 8


def _read_source(src):
    """The summary, metadata and records of ``src``, and its ground truth: arrays and where each
    message holds them (checked against mcap_ros2's decoding of every message)."""
    key = str(src)
    if key in _SOURCES:
        return _SOURCES[key]
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import generate_dynamic

    with open(src, "rb") as fh:
        r = make_reader(fh)
        summary = r.get_summary()
        meta = [(m.name, dict(m.metadata)) for m in r.iter_metadata()]
        pose_ch = next(c for c in summary.channels.values()
                       if summary.schemas[c.schema_id].name in POSE_TYPES)
        sch = summary.schemas[pose_ch.schema_id]
        dec = generate_dynamic(sch.name, sch.data.decode())[sch.name]
        records, msgs = [], []
        for _, ch, m in r.iter_messages(log_time_order=False):
            records.append((ch.id, m))
            if ch.id == pose_ch.id:
                msgs.append((dec(m.data), m))
    odometry = sch.name == "nav_msgs/msg/Odometry"
    st = np.array([d.header.stamp.sec * 10**9 + d.header.stamp.nanosec for d, _ in msgs], np.int64)
    a = {"stamp": st, "log": np.array([m.log_time for _, m in msgs], np.int64),
         "p": np.array([[_pose_of(d).position.x, _pose_of(d).position.y, _pose_of(d).position.z]
                        for d, _ in msgs]),
         "q": np.array([[_pose_of(d).orientation.x, _pose_of(d).orientation.y,
                         _pose_of(d).orientation.z, _pose_of(d).orientation.w] for d, _ in msgs])}
    where = {}
    for j, (_, m) in enumerate(msgs):
        order, off = _cdr_offsets(m.data, odometry)
        sec, nsec = struct.unpack_from(order + "iI", m.data, 4)
        pose = struct.unpack_from(order + "7d", m.data, off)
        assert sec * 10**9 + nsec == st[j] and pose == (*a["p"][j], *a["q"][j]), (src, j)
        where[id(m)] = (j, order, off)
    _SOURCES[key] = (summary, meta, records, where, a)
    return _SOURCES[key]


def copy_with(src, dst, fault, seed: int = 0):
    """Copy ``src`` to ``dst`` with the ground truth changed by ``fault(arrays, rng)``."""
    from mcap.writer import Writer

    summary, meta, records, where, clean = _read_source(src)
    a = fault({k: v.copy() for k, v in clean.items()}, np.random.default_rng(seed))
    with open(dst, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="tests")
        sids = {sid: w.register_schema(name=s.name, encoding=s.encoding, data=s.data)
                for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel(topic=c.topic, message_encoding=c.message_encoding,
                                        schema_id=sids[c.schema_id], metadata=dict(c.metadata))
                for cid, c in summary.channels.items()}
        for cid, m in records:
            data, lt = m.data, m.log_time
            if id(m) in where:  # a ground-truth message: its stamp, log time and pose changed
                j, order, off = where[id(m)]
                buf = bytearray(data)
                struct.pack_into(order + "iI", buf, 4, *divmod(int(a["stamp"][j]), 10**9))
                struct.pack_into(order + "7d", buf, off, *map(float, a["p"][j]), *map(float, a["q"][j]))
                data, lt = bytes(buf), int(a["log"][j])
            w.add_message(channel_id=cids[cid], log_time=lt, publish_time=lt, sequence=m.sequence,
                          data=data)
        for name, md in meta:
            w.add_metadata(name, md)
        w.finish()
    return dst


# -- the faults ----------------------------------------------------------------------------------
def _yaw_quat(yaw):
    return np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)], 1)


def _qmul(a, b):
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], 1)


def noise(pos=5e-4, yaw=1.745e-3):
    """Capture noise, ``pos`` [m] and ``yaw`` [rad] (0.1 deg) standard deviations (a
    simulator's ground truth is exact): the clean copy of a simulated log."""
    def f(a, rng):
        n = len(a["p"])
        a["p"] = a["p"] + np.c_[rng.normal(0, pos, (n, 2)), np.zeros(n)]
        a["q"] = _qmul(_yaw_quat(rng.normal(0, yaw, n)), a["q"])
        return a
    return f


def then(*faults):
    """Several faults one after the other."""
    def f(a, rng):
        for g in faults:
            a = g(a, rng)
        return a
    return f


def late(seconds):
    """The capture stamps ``seconds`` late (header and log time)."""
    def f(a, rng):
        a["stamp"] = a["stamp"] + int(round(seconds * 1e9))
        a["log"] = a["log"] + int(round(seconds * 1e9))
        return a
    return f


def scaled_quaternion(c=1.7):
    def f(a, rng):
        a["q"] = a["q"] * c
        return a
    return f


def quaternion_wxyz():
    """The components written w, x, y, z into the x, y, z, w fields."""
    def f(a, rng):
        a["q"] = a["q"][:, [3, 0, 1, 2]]
        return a
    return f


def millimetres():
    def f(a, rng):
        a["p"] = a["p"] * 1000.0
        return a
    return f


def y_up():
    """A capture frame with y up (x kept, z-up y becomes -z): positions and quaternion axes."""
    def f(a, rng):
        p, q = a["p"], a["q"]
        a["p"] = np.stack([p[:, 0], p[:, 2], -p[:, 1]], 1)
        a["q"] = np.stack([q[:, 0], q[:, 2], -q[:, 1], q[:, 3]], 1)
        return a
    return f


def on_a_stand(pos=5e-4):
    """The body stands still (the first pose, with capture noise) while the wheels turn."""
    def f(a, rng):
        n = len(a["p"])
        a["p"] = a["p"][:1] + np.c_[rng.normal(0, pos, (n, 2)), np.zeros(n)]
        a["q"] = np.repeat(a["q"][:1], n, 0)
        return a
    return f


def lost_tracking(count=40, run=5, part=(0.0, 1.0)):
    """``count`` runs of ``run`` samples at the origin with the identity orientation, in the
    ``part`` (fractions of the log, start and end) of the log."""
    def f(a, rng):
        n = len(a["p"])
        lo, hi = max(10, int(part[0] * n)), min(n - run - 10, int(part[1] * n))
        for s in rng.choice(np.arange(lo, hi), count, replace=False):
            a["p"][s:s + run] = 0.0
            a["q"][s:s + run] = [0.0, 0.0, 0.0, 1.0]
        return a
    return f


def glitches(count=20, burst=1, size=0.05):
    """``count`` bursts of ``burst`` samples moved ``size`` [m] in a random direction."""
    def f(a, rng):
        n = len(a["p"])
        for s in rng.choice(np.arange(10, n - burst - 10), count, replace=False):
            ang = rng.uniform(0, 2 * np.pi)
            a["p"][s:s + burst, :2] += size * np.array([np.cos(ang), np.sin(ang)])
        return a
    return f


def body_turned(deg=90.0):
    """The capture body mounted turned by ``deg`` about the vertical."""
    def f(a, rng):
        a["q"] = _qmul(a["q"], _yaw_quat(np.full(len(a["q"]), np.radians(deg))))
        return a
    return f
