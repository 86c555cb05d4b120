"""Vectorised decoding of CDR messages whose byte layout repeats from one message to the next.

A message's byte layout depends only on its strings (frame ids, names) and its array lengths.
Messages of one payload length are decoded against the first of them (the template): every
byte except the stamp and the float64 numbers must equal the template's, which one NumPy
comparison checks for the whole group; the numbers are then read with one gather. Messages
that differ from their template become templates of their own; layouts a parser does not know
(big-endian CDR, anything malformed) are left to mcap-ros2-support's generic decoder, which is
the reference the tests compare against.

Each codec brings its parser (``bytes -> Layout | None``); `fixed_parser` is the one of
the fixed-layout messages (a stamp, frame ids, then float64 numbers).
"""

from __future__ import annotations

import struct

import numpy as np

from .._container._records import MESSAGE_HEAD, Messages, byte_rows, gather
from .._nd import unique

BLOCK = 8192  # messages gathered at once (bounds the temporary (n, L) index array)


class Layout:
    """Where the numbers of one template message are (a parser returns None for a layout it does not know)."""

    def __init__(self, names, arrays, structural, length):
        self.names = names
        self.arrays = arrays  # [(offset, count)] for position, velocity, effort
        self.structural = structural  # bool mask of bytes that must equal the template
        self.length = length


def message_starts(buf: np.ndarray, offs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(payload lengths, payload starts)`` of the Message records at ``offs`` in ``buf``."""
    lens = gather(buf, offs + 1, 8).view("<u8").ravel().astype(np.int64) - MESSAGE_HEAD
    return lens, offs + 9 + MESSAGE_HEAD


def _ranges(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous [a, b) runs of True in a bool mask."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist(), strict=True))


def decode_same_length(buf, starts, index, L, parts, slow, parse):
    """Decode the messages of one payload length ``L`` at ``starts`` in ``buf`` against templates.

    Appends ``(index, sec, nsec, *arrays)`` chunks to ``parts[(names, counts)]``; the indices
    of the messages no template fits go to ``slow``.
    """
    todo = np.arange(len(starts))
    while len(todo):
        s0 = int(starts[todo[0]])
        lay = parse(bytes(buf[s0 : s0 + L]))
        if lay is None:
            slow.extend(index[todo].tolist())
            return
        template = buf[s0 : s0 + L]
        ok = np.empty(len(todo), bool)
        for a in range(0, len(todo), BLOCK):
            rows = byte_rows(buf, starts[todo[a : a + BLOCK]], L)
            blk = np.ones(len(rows), bool)
            for lo, hi in _ranges(lay.structural):
                blk &= np.all(rows[:, lo:hi] == template[lo:hi], axis=1)
            ok[a : a + BLOCK] = blk
        hit = todo[ok]
        rows = byte_rows(buf, starts[hit], L)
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


def fixed_parser(n_strings: int, n_floats: int):
    """Parser of one little-endian CDR message laid out as a header stamp, ``n_strings``
    strings (frame ids), then ``n_floats`` float64 (aligned to 8): Odometry (2, 85),
    PoseStamped (1, 7), PoseWithCovarianceStamped (1, 43), Imu (1, 37)."""
    def parse(b: bytes) -> Layout | None:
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
        return Layout(tuple(names), [(pos, n_floats)], mask, len(b))

    return parse


def decode_fixed(msgs: Messages, generic, n_strings: int, n_floats: int, values_of):
    """All messages of a fixed-layout channel (see `fixed_parser`).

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
        lens, starts = message_starts(buf, offs)
        idx_all = np.arange(len(offs)) + base
        base += len(offs)
        for L in unique(lens):
            sel = np.nonzero(lens == L)[0]
            decode_same_length(buf, starts[sel], idx_all[sel], L, parts, slow, parse)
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
