"""MCAP records: the opcodes, a cursor over one record's fields (``Fields``), and what the
scanner (``_container/_mcap.py``) returns: schemas, channels, attachments, and the messages of each
channel as (buffer, offset) segments that decoders gather from with NumPy."""

from __future__ import annotations

import dataclasses
import struct
from typing import NamedTuple

import numpy as np

MESSAGE_HEAD = 22  # channel_id u16, sequence u32, log_time u64, publish_time u64
MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_ATTACHMENT, OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x07, 0x09, 0x0B, 0x0C, 0x0F
_U16, _U32, U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class Short(Exception):
    """A field runs past the end of its record (internal; becomes a LogError)."""


class Fields:
    """Cursor over one record's content; raises Short past its end."""

    __slots__ = ("mv", "pos", "end")

    def __init__(self, mv: memoryview, pos: int, end: int):
        self.mv, self.pos, self.end = mv, pos, end

    def take(self, n: int) -> int:
        p = self.pos
        if n < 0 or p + n > self.end:
            raise Short
        self.pos = p + n
        return p

    def u16(self) -> int:
        return _U16.unpack_from(self.mv, self.take(2))[0]

    def u32(self) -> int:
        return _U32.unpack_from(self.mv, self.take(4))[0]

    def u64(self) -> int:
        return U64.unpack_from(self.mv, self.take(8))[0]

    def raw(self, n: int) -> bytes:
        p = self.take(n)
        return bytes(self.mv[p : p + n])

    def string(self) -> str:
        return self.raw(self.u32()).decode("utf-8")

    def bytes32(self) -> bytes:
        return self.raw(self.u32())

    def map(self) -> dict[str, str]:
        n = self.u32()
        sub = Fields(self.mv, self.take(n), self.pos)
        out = {}
        while sub.pos < sub.end:
            k = sub.string()
            out[k] = sub.string()
        return out


# the immutable records are NamedTuples: a frozen dataclass takes ~0.7 ms to define, a
# NamedTuple ~0.2 ms, and every `log-info` (~0.14 s in all) defines them
class Schema(NamedTuple):
    """An MCAP Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


class Channel(NamedTuple):
    """An MCAP Channel record; ``schema`` is None for schemaless channels (schema id 0)."""

    id: int
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict[str, str]


class Attachment(NamedTuple):
    """An MCAP Attachment record."""

    log_time: int
    create_time: int
    name: str
    media_type: str
    data: bytes


@dataclasses.dataclass
class Messages:
    """The messages of one channel, in file order, as (buffer, record offset) segments.

    Attributes:
        segments: list of ``(buf, offsets, base)``: ``buf`` a uint8 array (a decompressed
            chunk or the file), ``offsets`` int64 record starts of this channel's Message
            records in it, ``base`` the chunk's file offset (None for the file itself).
    """

    segments: list[tuple[np.ndarray, np.ndarray, int | None]] = dataclasses.field(
        default_factory=list)

    @property
    def count(self) -> int:
        return int(sum(len(o) for _, o, _ in self.segments))

    def _field(self, at: int, dtype: str) -> np.ndarray:
        size = np.dtype(dtype).itemsize
        out = [gather(buf, off + 9 + at, size).view(dtype).ravel()
               for buf, off, _ in self.segments]
        return np.concatenate(out) if out else np.zeros(0, dtype)

    @property
    def log_time(self) -> np.ndarray:
        """(n,) uint64 log times [ns]."""
        return self._field(6, "<u8")

    @property
    def publish_time(self) -> np.ndarray:
        """(n,) uint64 publish times [ns]."""
        return self._field(14, "<u8")

    @property
    def sequence(self) -> np.ndarray:
        """(n,) uint32 sequence numbers."""
        return self._field(2, "<u4")

    def payloads(self):
        """Yield each message's data as ``bytes`` (for generic decoders)."""
        for buf, offs, _ in self.segments:
            mv = memoryview(buf)
            lens = gather(buf, offs + 1, 8).view("<u8").ravel()
            for o, n in zip(offs.tolist(), lens.tolist(), strict=True):
                yield bytes(mv[o + 9 + MESSAGE_HEAD : o + 9 + n])


@dataclasses.dataclass
class McapFile:
    """What `scan` found in one file.

    Attributes:
        path: the file.
        profile, library: from the Header record.
        schemas, channels: by id (from the data section and the summary).
        messages: by channel id.
        metadata: list of ``(name, {key: value})`` Metadata records, in file order.
        attachments: Attachment records.
        statistics: the Statistics record as a dict, or None.
        chunked: whether messages were in chunks; indexed: whether a summary section exists.
        warnings: one-line notes (e.g. a truncated file read up to its last whole record).
    """

    path: str
    profile: str = ""
    library: str = ""
    schemas: dict[int, Schema] = dataclasses.field(default_factory=dict)
    channels: dict[int, Channel] = dataclasses.field(default_factory=dict)
    messages: dict[int, Messages] = dataclasses.field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = dataclasses.field(default_factory=list)
    attachments: list[Attachment] = dataclasses.field(default_factory=list)
    statistics: dict | None = None
    chunked: bool = False
    indexed: bool = False
    warnings: list[str] = dataclasses.field(default_factory=list)

    def schema_of(self, channel: Channel) -> Schema | None:
        return self.schemas.get(channel.schema_id)

    def iter_messages(self):
        """Yield ``(channel_id, sequence, log_time, publish_time, data)`` in file order."""
        items = []
        for cid, msgs in self.messages.items():
            for buf, offs, base in msgs.segments:
                for o in offs.tolist():
                    items.append(((o, 0) if base is None else (base, o), cid, buf, o))
        items.sort(key=lambda x: x[0])
        for _, cid, buf, o in items:
            yield (cid, *_message_at(buf, o))


def _message_at(buf: np.ndarray, o: int):
    """(sequence, log_time, publish_time, data) of the Message record at ``buf[o]``."""
    mv = memoryview(buf)
    n = U64.unpack_from(mv, o + 1)[0]
    _, seq, lt, pt = struct.unpack_from("<HIQQ", mv, o + 9)
    return seq, lt, pt, bytes(mv[o + 9 + MESSAGE_HEAD : o + 9 + n])


def byte_rows(buf: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """(n, size) uint8 bytes of ``buf`` at ``starts``: a zero-copy strided view when the
    starts are evenly spaced (one channel, or channels interleaved in a fixed pattern),
    else a gathered copy."""
    n = len(starts)
    if n == 0:
        return np.zeros((0, size), np.uint8)
    s0 = int(starts[0])
    if n == 1 or (np.all(np.diff(starts) == starts[1] - s0) and starts[1] > s0):
        stride = int(starts[1] - s0) if n > 1 else size
        if s0 + (n - 1) * stride + size <= len(buf):
            return np.lib.stride_tricks.as_strided(buf[s0:], (n, size), (stride, 1),
                                                   writeable=False)
    return buf[starts[:, None] + np.arange(size)]


def gather(buf: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """(n, size) uint8 contiguous copy of the bytes of ``buf`` at ``starts``."""
    return np.ascontiguousarray(byte_rows(buf, starts, size))
