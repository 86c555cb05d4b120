"""A validating MCAP scanner: records, chunks and CRCs read with ``struct`` and NumPy.

This is the reading half of the MCAP container format (https://mcap.dev/spec), written for
speed and for clear errors; the ``mcap`` package is the reference the tests compare it with.

* The whole file is checked first: magic bytes, the Footer, the DataEnd CRC of the data
  section and the summary CRC of the summary section (a zero CRC means "not computed", as the
  spec says, and is skipped).
* Chunks are decompressed with ``zstandard`` or ``lz4`` (the libraries the ``mcap`` package
  uses) and checked against their ``uncompressed_crc``.
* Inside a chunk the MessageIndex records that follow it give every message offset at once
  (gathered with NumPy); records they do not cover (schemas, channels, messages of an
  incomplete index) are scanned one by one. Chunks without an index are scanned one by one.
* Messages are kept as (buffer, record offset) pairs per channel, so a decoder can gather the
  payloads of a whole channel with NumPy (``logs/_codecs/_template.py``) or one at a time.

Every problem (bad magic, truncation, a record running past its container, a CRC mismatch,
an unknown compression, a message on an undefined channel) raises [`LogError`][mecanum_jax.logs.LogError] naming the
file and the byte offset.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from .._errors import LogError
from .._nd import unique
from ._records import (
    MAGIC,
    MESSAGE_HEAD,
    OP_ATTACHMENT,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_SCHEMA,
    OP_STATISTICS,
    U64,
    Attachment,
    Channel,
    Fields,
    McapFile,
    Messages,
    Schema,
    Short,
    gather,
)

THREADS_FROM_BYTES = 4 << 20  # compressed chunks; below, one thread decompresses faster


class _Scanner:
    def __init__(self, path: str, data: bytes, validate_crcs: bool, allow_truncated: bool):
        self.path, self.data = path, data
        self.mv = memoryview(data)
        self.arr = np.frombuffer(data, np.uint8)
        self.validate = validate_crcs
        self.allow_truncated = allow_truncated
        self.out = McapFile(path=path)
        self.pending = None  # (file offset, decompressed body) of the last chunk
        self.pending_index = []  # MessageIndex entries that followed it
        self.top = {}  # channel id -> record offsets of messages outside chunks
        self.bodies = {}  # chunk file offset -> decompressed records

    def fail(self, problem: str):
        raise LogError(self.path, problem)

    # -- whole-file checks --------------------------------------------------------------
    def check_frame(self) -> int | None:
        """Check magic and footer; return the data section end limit, None if truncated."""
        d = self.data
        if len(d) < len(MAGIC) or d[: len(MAGIC)] != MAGIC:
            if d[:16] == b"SQLite format 3\x00":
                self.fail("this is a SQLite (.db3) rosbag2 file, not MCAP; convert it with "
                          "`ros2 bag convert` to storage_id mcap")
            self.fail("not an MCAP file (bad magic bytes at the start)")
        tail = len(d) - len(MAGIC) - 29
        if len(d) < 2 * len(MAGIC) + 29 + 1 or d[-len(MAGIC):] != MAGIC or d[tail] != OP_FOOTER:
            if self.allow_truncated:
                self.out.warnings.append(
                    f"file is truncated (no footer; {len(d)} bytes): read up to its last whole record")
                return None
            self.fail(f"truncated MCAP file: no footer at the end ({len(d)} bytes); pass "
                      "allow_truncated=True (CLI: --allow-truncated) to read what is complete")
        if U64.unpack_from(self.mv, tail + 1)[0] != 20:
            self.fail("corrupt MCAP footer (bad record length)")
        summary_start, _, summary_crc = struct.unpack_from("<QQI", self.mv, tail + 9)
        if summary_start > tail or (summary_start and summary_start < len(MAGIC)):
            self.fail(f"corrupt MCAP footer: summary_start {summary_start} outside the file")
        self.out.indexed = summary_start != 0
        if self.validate and summary_crc and summary_start:
            if zlib.crc32(self.mv[summary_start : tail + 9 + 16]) != summary_crc:
                self.fail("CRC mismatch in the summary section: the file is corrupted")
        return tail

    # -- records --------------------------------------------------------------------------
    def records(self, mv: memoryview, pos: int, end: int, where: str):
        """Yield (opcode, content_start, content_end) of the records in mv[pos:end]."""
        while pos < end:
            if pos + 9 > end:
                raise _Truncated(pos, where)
            op = mv[pos]
            n = U64.unpack_from(mv, pos + 1)[0]
            if pos + 9 + n > end:
                raise _Truncated(pos, where)
            yield op, pos, pos + 9, pos + 9 + n
            pos += 9 + n

    def scan(self) -> McapFile:
        limit = self.check_frame()
        truncated = limit is None
        end = len(self.data) if truncated else limit
        data_end_at = None
        recs, cut = [], None
        try:
            for op, start, c0, c1 in self.records(self.mv, len(MAGIC), end, "file"):
                if op in (OP_DATA_END, OP_FOOTER):
                    data_end_at = start if op == OP_DATA_END else None
                    if op == OP_DATA_END:
                        recs.append((op, start, c0, c1))
                    break
                recs.append((op, start, c0, c1))
        except _Truncated as e:
            cut = e
        try:
            self.bodies = self.decompress_all([r for r in recs if r[0] == OP_CHUNK])
            for op, start, c0, c1 in recs:
                if op == OP_DATA_END:
                    self.data_end(c0, c1)
                else:
                    self.top_record(op, start, c0, c1)
            if cut is not None and not truncated:
                self.fail(f"corrupt MCAP: record at byte {cut.pos} runs past the end of the "
                          f"{cut.where}")
            self.flush_chunk()
            self.flush_top()
            if data_end_at is not None and not truncated:
                self.summary(data_end_at, limit)
        except Short:
            self.fail("corrupt MCAP: a record's fields run past its end")
        except UnicodeDecodeError:
            self.fail("corrupt MCAP: a string field is not valid UTF-8")
        if not truncated and data_end_at is None:
            self.fail("corrupt MCAP: no DataEnd record before the footer")
        if self.out.messages and not truncated:
            if not self.out.indexed:
                self.out.warnings.append("unindexed MCAP (no summary section): read by a full "
                                         "scan")
            if not self.out.chunked:
                self.out.warnings.append("unchunked MCAP: messages carry no chunk CRCs")
        return self.out

    def decompress_all(self, chunk_recs) -> dict[int, bytes]:
        """Decompress and CRC-check every chunk, in threads (zstd, lz4, zlib release the GIL)
        when there is enough to share out: a small file is quicker without starting them."""
        if len(chunk_recs) < 4 or sum(c1 - c0 for _, _, c0, c1 in chunk_recs) < THREADS_FROM_BYTES:
            return dict(self.decompress(r) for r in chunk_recs)
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 1)) as pool:
            return dict(pool.map(self.decompress, chunk_recs))

    def data_end(self, c0, c1):
        crc = Fields(self.mv, c0, c1).u32()
        if self.validate and crc and zlib.crc32(self.mv[:c0 - 9]) != crc:
            self.fail("CRC mismatch in the data section: the file is corrupted")

    def summary(self, data_end_at, limit):
        pos = data_end_at + 9 + U64.unpack_from(self.mv, data_end_at + 1)[0]
        try:
            for op, _, c0, c1 in self.records(self.mv, pos, limit, "summary"):
                f = Fields(self.mv, c0, c1)
                if op == OP_SCHEMA:
                    self.add_schema(f, c0)
                elif op == OP_CHANNEL:
                    self.add_channel(f, c0)
                elif op == OP_STATISTICS:
                    st = dict(message_count=f.u64(), schema_count=f.u16(), channel_count=f.u32(),
                              attachment_count=f.u32(), metadata_count=f.u32(),
                              chunk_count=f.u32(), message_start_time=f.u64(),
                              message_end_time=f.u64())
                    n = f.u32()
                    sub = Fields(self.mv, f.take(n), f.pos)
                    counts = {}
                    while sub.pos < sub.end:
                        cid = sub.u16()
                        counts[cid] = sub.u64()
                    st["channel_message_counts"] = counts
                    self.out.statistics = st
        except _Truncated as e:
            self.fail(f"corrupt MCAP: summary record at byte {e.pos} runs past the summary")

    def top_record(self, op, start, c0, c1):
        f = Fields(self.mv, c0, c1)
        if op == OP_HEADER:
            self.out.profile = f.string()
            self.out.library = f.string()
        elif op == OP_CHUNK:
            self.flush_chunk()
            self.out.chunked = True
            self.chunk(f, start)
        elif op == OP_MESSAGE_INDEX:
            if self.pending is None:
                return  # an index without its chunk: harmless, ignore
            cid = f.u16()
            n = f.u32()
            p = f.take(n)
            if n % 16:
                self.fail(f"corrupt MCAP: MessageIndex at byte {start} has a partial entry")
            entries = np.frombuffer(self.data, "<u8", n // 8, p).reshape(-1, 2)
            self.pending_index.append((cid, entries))
        else:
            self.flush_chunk()
            self.inner_record(op, f, start, self.mv, self.top)

    def decompress(self, rec) -> tuple[int, bytes]:
        _, start, c0, c1 = rec
        f = Fields(self.mv, c0, c1)
        f.u64(), f.u64()
        size = f.u64()
        crc = f.u32()
        compression = f.string()
        n = f.u64()
        raw = self.mv[f.take(n) : f.pos]
        try:
            if compression == "":
                body = bytes(raw)
            elif compression == "zstd":
                import zstandard

                body = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
            elif compression == "lz4":
                import lz4.frame

                body = lz4.frame.decompress(raw)
            else:
                self.fail(f"chunk at byte {start} uses unknown compression {compression!r}")
        except LogError:
            raise
        except Exception as e:  # zstd / lz4 raise their own error types
            self.fail(f"chunk at byte {start} does not decompress ({compression}): {e}")
        if len(body) != size:
            self.fail(f"chunk at byte {start} decompresses to {len(body)} bytes, not {size}")
        if self.validate and crc and zlib.crc32(body) != crc:
            self.fail(f"CRC mismatch in the chunk at byte {start}: the file is corrupted")
        return start, body

    def chunk(self, f: Fields, start: int):
        self.pending = (start, self.bodies[start])
        self.pending_index = []

    def flush_chunk(self):
        """Process the pending chunk with the MessageIndex records that followed it."""
        if self.pending is None:
            return
        start, body = self.pending
        self.pending = None
        arr = np.frombuffer(body, np.uint8)
        mv = memoryview(body)
        where = f"chunk at byte {start}"
        covered = self.indexed_messages(arr, start)
        regions, pos = [], 0
        if covered is not None:
            offs, lens = covered
            ends = offs + 9 + lens
            gaps = np.nonzero(offs[1:] != ends[:-1])[0]
            starts = np.concatenate([[0], ends[gaps], [ends[-1]]]) if len(offs) else np.array([0])
            stops = np.concatenate([[offs[0]], offs[gaps + 1], [len(body)]]) if len(offs) else np.array([len(body)])
            regions = [(int(a), int(b)) for a, b in zip(starts, stops, strict=True) if b > a]
        else:
            regions = [(pos, len(body))]
        found = {}
        try:
            for a, b in regions:
                for op, s, c0, c1 in self.records(mv, a, b, where):
                    self.inner_record(op, Fields(mv, c0, c1), s, mv, found, where)
        except _Truncated as e:
            self.fail(f"corrupt MCAP: record at byte {e.pos} of the {where} runs past its end")
        if covered is not None and len(covered[0]):
            more = [o for v in found.values() for o in v]
            offs = np.sort(np.concatenate([covered[0], np.array(more, np.int64)]))
        else:
            offs = np.array(sorted(o for v in found.values() for o in v), np.int64)
        cids = gather(arr, offs + 9, 2).view("<u2").ravel()
        for cid in unique(cids):
            self.add_messages(cid, arr, offs[cids == cid], start)

    def indexed_messages(self, arr, start):
        """Sorted (offsets, lengths) of the messages the chunk's MessageIndex lists, if usable."""
        if not self.pending_index:
            return None
        offs = np.concatenate([e[:, 1] for _, e in self.pending_index]).astype(np.int64)
        if len(offs) == 0:
            return None
        offs.sort()
        if offs[0] < 0 or offs[-1] + 9 + MESSAGE_HEAD > len(arr) or np.any(np.diff(offs) <= 0):
            self.out.warnings.append(f"bad MessageIndex after the chunk at byte {start}: scanned it")
            return None
        ops = arr[offs]
        lens = gather(arr, offs + 1, 8).view("<u8").ravel().astype(np.int64)
        ends = offs + 9 + lens
        if np.any(ops != OP_MESSAGE) or np.any(lens < MESSAGE_HEAD) or np.any(ends > len(arr)) \
                or np.any(ends[:-1] > offs[1:]):
            self.out.warnings.append(f"bad MessageIndex after the chunk at byte {start}: scanned it")
            return None
        return offs, lens

    def add_messages(self, cid, arr, offs, base):
        self.out.messages.setdefault(cid, Messages()).segments.append((arr, offs, base))

    def flush_top(self):
        for cid, offs in self.top.items():
            self.add_messages(cid, self.arr, np.array(offs, np.int64), None)
        self.top = {}

    def inner_record(self, op, f: Fields, start, mv, found, where="file"):
        if op == OP_SCHEMA:
            self.add_schema(f, start)
        elif op == OP_CHANNEL:
            self.add_channel(f, start)
        elif op == OP_MESSAGE:
            cid = f.u16()
            f.take(MESSAGE_HEAD - 2)
            found.setdefault(cid, []).append(start)
        elif op == OP_METADATA and where == "file":
            name = f.string()
            self.out.metadata.append((name, f.map()))
        elif op == OP_ATTACHMENT and where == "file":
            log_time, create_time = f.u64(), f.u64()
            name, media = f.string(), f.string()
            data = f.raw(f.u64())
            crc_at = f.pos
            crc = f.u32()
            if self.validate and crc and zlib.crc32(mv[start + 9 : crc_at]) != crc:
                self.fail(f"CRC mismatch in the attachment {name!r} at byte {start}")
            self.out.attachments.append(Attachment(log_time, create_time, name, media, data))

    def add_schema(self, f: Fields, start):
        sid = f.u16()
        s = Schema(sid, f.string(), f.string(), f.bytes32())
        if sid == 0:
            self.fail(f"Schema record at byte {start} uses the reserved id 0")
        old = self.out.schemas.setdefault(sid, s)
        if old != s:
            self.fail(f"two different Schema records share id {sid}")

    def add_channel(self, f: Fields, start):
        cid = f.u16()
        sid = f.u16()
        c = Channel(cid, f.string(), f.string(), sid, f.map())
        old = self.out.channels.setdefault(cid, c)
        if old != c:
            self.fail(f"two different Channel records share id {cid}")


class _Truncated(Exception):
    def __init__(self, pos, where):
        self.pos, self.where = pos, where


def scan(path: str | os.PathLike, *, validate_crcs: bool = True, allow_truncated: bool = False,
         data: bytes | None = None) -> McapFile:
    """Read and validate one MCAP file.

    Args:
        path: the file (also used in error messages when ``data`` is given).
        validate_crcs: check every non-zero CRC (data section, summary, chunks, attachments).
        allow_truncated: read a file without a footer up to its last whole record (with a
            warning) instead of raising.
        data: the file's bytes, if already in memory.

    Returns:
        An `McapFile`.

    Raises:
        LogError: the file is not MCAP, is truncated, corrupted, or inconsistent.
        OSError: the file cannot be read.
    """
    path = os.fspath(path)
    if data is None:
        with open(path, "rb") as fh:
            data = fh.read()
    sc = _Scanner(path, data, validate_crcs, allow_truncated)
    out = sc.scan()
    for cid in out.messages:
        if cid not in out.channels:
            raise LogError(path, f"messages on channel id {cid}, which no Channel record defines")
    for c in out.channels.values():
        if c.schema_id and c.schema_id not in out.schemas:
            raise LogError(path, f"channel {c.topic!r} refers to schema id {c.schema_id}, "
                                 "which no Schema record defines")
    return out
