"""Vectorised decoding of sensor_msgs/msg/JointState CDR messages.

A JointState's byte layout depends only on its frame id, its joint names and its array
lengths. Messages of one payload length are decoded against the first of them (the
template): every byte except the stamp and the float64 arrays must equal the template's, which
one NumPy comparison checks for the whole group; the numbers are then read with one gather.
Messages that differ from their template become templates of their own; layouts the template
parser does not know (big-endian CDR, anything malformed) fall back to mcap-ros2-support's
generic decoder, which is the reference the tests compare against.
"""

from __future__ import annotations

import dataclasses
import struct

import numpy as np

from ._mcap import MESSAGE_HEAD, Messages, _gather, _rows
from ._nd import unique

_BLOCK = 8192  # messages gathered at once (bounds the temporary (n, L) index array)


@dataclasses.dataclass
class JointGroup:
    """Joint states sharing one list of joint names.

    Attributes:
        index: (n,) positions of these messages in the channel's message order.
        names: the joint names, in message order.
        sec, nanosec: (n,) header stamps.
        position, velocity, effort: (n, k) arrays, k = len(names) or 0 when the message
            leaves that array empty.
    """

    index: np.ndarray
    names: tuple[str, ...]
    sec: np.ndarray
    nanosec: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class _Layout:
    """Where the numbers of one JointState template are; None from :func:`_parse` if unknown."""

    def __init__(self, names, arrays, structural, length):
        self.names = names
        self.arrays = arrays  # [(offset, count)] for position, velocity, effort
        self.structural = structural  # bool mask of bytes that must equal the template
        self.length = length


def _parse(b: bytes) -> _Layout | None:
    """Parse one little-endian CDR JointState; None when it is not one we can template."""
    if len(b) < 12 or b[:4] != b"\x00\x01\x00\x00":
        return None
    pos = 12  # encapsulation, sec, nanosec

    def align(p, n):
        return p + (-(p - 4)) % n

    def u32(p):
        p = align(p, 4)
        if p + 4 > len(b):
            raise IndexError
        return struct.unpack_from("<I", b, p)[0], p + 4

    def string(p):
        n, p = u32(p)
        if n < 1 or p + n > len(b) or b[p + n - 1] != 0:
            raise IndexError
        return b[p : p + n - 1].decode("utf-8"), p + n

    try:
        _, pos = string(pos)
        k, pos = u32(pos)
        if k > 1000:
            return None
        names = []
        for _ in range(k):
            s, pos = string(pos)
            names.append(s)
        arrays = []
        for _ in range(3):
            m, pos = u32(pos)
            if m:
                pos = align(pos, 8)
            if pos + 8 * m > len(b):
                return None
            arrays.append((pos, m))
            pos += 8 * m
    except (IndexError, UnicodeDecodeError):
        return None
    if len(b) - pos > 3:  # at most the padding some middlewares append
        return None
    mask = np.ones(len(b), bool)
    mask[4:12] = False
    for off, m in arrays:
        mask[off : off + 8 * m] = False
    return _Layout(tuple(names), arrays, mask, len(b))


def decode_joint_states(msgs: Messages, generic=None, fast: bool = True) -> list[JointGroup]:
    """Decode every JointState of one channel.

    Args:
        msgs: the channel's messages (from ``logs/_mcap.py``'s ``scan``).
        generic: ``f(payload bytes) -> decoded message`` for the messages the fast path cannot
            template (mcap-ros2-support's decoder); None raises ``ValueError`` instead.
        fast: False decodes every message with ``generic`` (for schemas that are not the
            standard JointState).

    Returns:
        One :class:`JointGroup` per distinct list of joint names and array lengths, each in
        channel order.
    """
    parts: dict[tuple, list] = {}  # (names, counts) -> [(index, sec, nsec, pos, vel, eff)]
    slow: list[int] = []
    base = 0
    for buf, offs, _ in msgs.segments:
        lens = _gather(buf, offs + 1, 8).view("<u8").ravel().astype(np.int64) - MESSAGE_HEAD
        starts = offs + 9 + MESSAGE_HEAD
        idx_all = np.arange(len(offs)) + base
        base += len(offs)
        if not fast:
            slow.extend(idx_all.tolist())
            continue
        for L in unique(lens):
            sel = np.nonzero(lens == L)[0]
            _decode_same_length(buf, starts[sel], idx_all[sel], L, parts, slow)
    if slow:
        if generic is None:
            raise ValueError(f"{len(slow)} JointState messages have a layout the fast decoder "
                             "does not handle")
        _decode_generic(msgs, np.array(sorted(slow)), generic, parts)
    groups = []
    for (names, _), chunks in parts.items():
        cat = [np.concatenate(c) for c in zip(*chunks, strict=True)]
        if np.any(np.diff(cat[0]) < 0):
            order = np.argsort(cat[0], kind="stable")
            cat = [a[order] for a in cat]
        groups.append(JointGroup(cat[0], names, *cat[1:]))
    return groups


def _ranges(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous [a, b) runs of True in a bool mask."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist(), strict=True))


def _decode_same_length(buf, starts, index, L, parts, slow, parse=_parse):
    todo = np.arange(len(starts))
    while len(todo):
        s0 = int(starts[todo[0]])
        lay = parse(bytes(buf[s0 : s0 + L]))
        if lay is None:
            slow.extend(index[todo].tolist())
            return
        template = buf[s0 : s0 + L]
        ok = np.empty(len(todo), bool)
        for a in range(0, len(todo), _BLOCK):
            rows = _rows(buf, starts[todo[a : a + _BLOCK]], L)
            blk = np.ones(len(rows), bool)
            for lo, hi in _ranges(lay.structural):
                blk &= np.all(rows[:, lo:hi] == template[lo:hi], axis=1)
            ok[a : a + _BLOCK] = blk
        hit = todo[ok]
        rows = _rows(buf, starts[hit], L)
        # views into the chunk (the last axis is contiguous); the final concatenate copies once
        sec = rows[:, 4:8].view("<i4")[:, 0]
        nsec = rows[:, 8:12].view("<u4")[:, 0]
        arrays = []
        for off, m in lay.arrays:
            if m:
                arrays.append(rows[:, off : off + 8 * m].view("<f8"))
            else:
                arrays.append(np.zeros((len(hit), 0)))
        parts.setdefault((lay.names, tuple(m for _, m in lay.arrays)), []).append(
            (index[hit], sec, nsec, *arrays))
        todo = todo[~ok]


def _decode_generic(msgs: Messages, wanted: np.ndarray, generic, parts):
    payloads = msgs.payloads()
    j = 0
    for i, data in enumerate(payloads):
        if j >= len(wanted):
            break
        if i != wanted[j]:
            continue
        j += 1
        m = generic(data)
        names = tuple(m.name)
        k = len(names)

        def arr(v, k=k):
            a = np.asarray(list(v), float)
            return a.reshape(1, len(a)) if len(a) else np.zeros((1, 0))

        pos, vel, eff = arr(m.position), arr(m.velocity), arr(m.effort)
        key = (names, (pos.shape[1], vel.shape[1], eff.shape[1]))
        parts.setdefault(key, []).append((
            np.array([i]), np.array([m.header.stamp.sec], np.int32),
            np.array([m.header.stamp.nanosec], np.uint32), pos, vel, eff))


def fixed_parser(n_strings: int, n_floats: int):
    """Parser of one little-endian CDR message laid out as a header stamp, ``n_strings``
    strings (frame ids), then ``n_floats`` float64 (aligned to 8): Odometry (2, 85),
    PoseStamped (1, 7), PoseWithCovarianceStamped (1, 43), Imu (1, 37)."""
    def parse(b: bytes) -> _Layout | None:
        if len(b) < 12 or b[:4] != b"\x00\x01\x00\x00":
            return None
        pos, names = 12, []
        for _ in range(n_strings):
            pos += (-(pos - 4)) % 4
            if pos + 4 > len(b):
                return None
            n = struct.unpack_from("<I", b, pos)[0]
            pos += 4
            if n < 1 or pos + n > len(b) or b[pos + n - 1] != 0:
                return None
            names.append(b[pos : pos + n - 1].decode("utf-8", "replace"))
            pos += n
        pos += (-(pos - 4)) % 8
        if not 0 <= len(b) - (pos + 8 * n_floats) <= 3:
            return None
        mask = np.ones(len(b), bool)
        mask[4:12] = False
        mask[pos : pos + 8 * n_floats] = False
        return _Layout(tuple(names), [(pos, n_floats)], mask, len(b))

    return parse


def decode_fixed(msgs: Messages, generic, n_strings: int, n_floats: int, values_of):
    """All messages of a fixed-layout channel (see :func:`fixed_parser`).

    Args:
        msgs: the channel's messages.
        generic: ``f(payload) -> decoded message`` for what the fast path cannot template.
        n_strings, n_floats: the layout.
        values_of: ``f(decoded message) -> (frame ids tuple, n_floats numbers)``.

    Returns:
        ``(sec, nanosec, values (n, n_floats), frame ids of the first message)``, in channel
        order.
    """
    parts: dict = {}
    slow: list[int] = []
    base = 0
    parse = fixed_parser(n_strings, n_floats)
    for buf, offs, _ in msgs.segments:
        lens = _gather(buf, offs + 1, 8).view("<u8").ravel().astype(np.int64) - MESSAGE_HEAD
        starts = offs + 9 + MESSAGE_HEAD
        idx_all = np.arange(len(offs)) + base
        base += len(offs)
        for L in unique(lens):
            sel = np.nonzero(lens == L)[0]
            _decode_same_length(buf, starts[sel], idx_all[sel], L, parts, slow, parse)
    n = base
    sec, nsec, vals = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros((n, n_floats))
    first: tuple[int, tuple[str, ...]] | None = None
    for (names, _), rows in parts.items():
        for idx, s, ns, v in rows:
            sec[idx], nsec[idx], vals[idx] = s, ns, v
            if len(idx) and (first is None or idx[0] < first[0]):
                first = (int(idx[0]), names)
    if slow:
        want = set(slow)
        for i, data in enumerate(msgs.payloads()):
            if i in want:
                m = generic(data)
                sec[i], nsec[i] = m.header.stamp.sec, m.header.stamp.nanosec
                names, vals[i] = values_of(m)
                if first is None or i < first[0]:
                    first = (i, names)
    return sec, nsec, vals, (first[1] if first else ())


def _odometry_values(m):
    pp, tw = m.pose, m.twist
    p, q = pp.pose.position, pp.pose.orientation
    return (m.header.frame_id, m.child_frame_id), [
        p.x, p.y, p.z, q.x, q.y, q.z, q.w, *pp.covariance, tw.twist.linear.x, tw.twist.linear.y,
        tw.twist.linear.z, tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z,
        *tw.covariance]


