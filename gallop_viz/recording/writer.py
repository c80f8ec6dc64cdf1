"""A small MCAP writer for gallop's recordings: many messages per call, records assembled compiled.

The Foxglove SDK's writer costs ~2.5 us per message from Python and the `mcap` package's ~10 us; a
gallop frame is two messages (geometry and scalars), and a fast solver makes a frame in ~25 us. Here
a batch of messages (one byte blob, their channels, times and ends) becomes message records inside
the open chunk in one compiled pass (`_put_messages`); everything else (header, schemas, channels,
metadata, chunk and index records, the summary section, the footer) is serialised by the `mcap`
package's own record classes, so the file is what any MCAP reader expects:

    magic, Header, Schema*, Channel*, Metadata*, (Chunk, MessageIndex*)*, Metadata*, DataEnd,
    summary: Schema*, Channel*, Statistics, ChunkIndex*, MetadataIndex*, SummaryOffset*; Footer, magic

Chunks carry the CRC of their records and the Footer that of the summary (`StreamReader(validate_crcs=
True)` checks the chunks'); DataEnd's data-section CRC is 0, "not computed" in the MCAP spec: it would
run over every chunk's bytes a second time (~1 us per frame). `flush()` closes the open chunk and hands
the file to the OS, so a killed process leaves every chunk flushed before it readable.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numba import njit

MAGIC = b"\x89MCAP0\r\n"
COMPRESSIONS = (None, "lz4", "zstd")
RECORD_HEAD = 1 + 8 + 2 + 4 + 8 + 8  # a message record: opcode, record length, channel, sequence, log/publish time
_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)


def _compressor(name: str | None):
    if name is None:
        return None
    if name == "lz4":
        import lz4.frame

        return lz4.frame.compress
    if name == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress
    raise ValueError(f"MCAP chunk compression must be one of {', '.join(map(str, COMPRESSIONS))}, got {name!r}")


class McapWriter:
    """Writes one MCAP file. `chunk_size`: a chunk is closed once its records reach this many bytes
    (and at every `flush`); `compression`: None, "lz4" or "zstd" per chunk."""

    def __init__(
        self, path: str | Path, profile: str = "", compression: str | None = None, chunk_size: int = 512 * 1024
    ) -> None:
        self._compress = _compressor(compression)
        self.compression = compression or ""
        self.chunk_size = chunk_size
        self._fh = open(path, "wb", buffering=0)  # unbuffered: each write reaches the OS at once
        self._pos = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        #: next sequence number of each channel (index = channel id), advanced by the record writers
        self.sequence = np.zeros(1, dtype=np.int64)
        self._metadata_indexes: list[MetadataIndex] = []
        self._chunks: list[tuple] = []  # what each chunk's ChunkIndex holds, built at close (`_chunk_index`)
        self._messages = 0
        self._t_range = [0, 0]
        self._buf = np.empty(chunk_size + (chunk_size >> 2), dtype=np.uint8)
        self._used = 0
        self._index: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (channels, times, offsets) per batch
        self._write(MAGIC)
        self._records(Header(profile=profile, library="gallop"))

    # -- low level ------------------------------------------------------------------------------
    def _write(self, data) -> None:
        self._fh.write(data)
        self._pos += len(data)

    def _records(self, *records) -> int:
        """Write records outside chunks; the file offset of the first."""
        builder = RecordBuilder()
        for r in records:
            r.write(builder)
        at = self._pos
        self._write(builder.end())
        return at

    # -- what a file declares -------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._records(schema)
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = Channel(
            id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata={}
        )
        self._channels.append(channel)
        self.sequence = np.concatenate([self.sequence, [0]])
        self._records(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._close_chunk()  # keeps the file in the order of the calls
        record = Metadata(name=name, metadata=dict(data))
        at = self._records(record)
        self._metadata_indexes.append(MetadataIndex(offset=at, length=self._pos - at, name=name))

    # -- messages -------------------------------------------------------------------------------
    def add_message(self, channel_id: int, log_time: int, data: bytes) -> None:
        blob = np.frombuffer(data, dtype=np.uint8)
        self.add_messages(np.array([channel_id]), np.array([log_time]), blob, np.array([0]), np.array([len(data)]))

    def add_messages(
        self, channels: np.ndarray, log_times: np.ndarray, blob: np.ndarray, starts: np.ndarray, ends: np.ndarray
    ) -> None:
        """Messages k = 0 .. n - 1 in this order: on channels[k] at log_times[k] [ns] (publish time
        the same), data blob[starts[k]:ends[k]] (blob: uint8)."""
        n = len(channels)
        if not n:
            return
        channels = np.asarray(channels, dtype=np.int64)
        starts, ends = np.asarray(starts, dtype=np.int64), np.asarray(ends, dtype=np.int64)
        buf, o = self.reserve(int((ends - starts).sum()) + n * RECORD_HEAD)
        offsets = np.empty(n, dtype=np.int64)
        end = _put_messages(
            buf, o, channels, self.sequence, np.asarray(log_times, dtype=np.int64), blob, starts, ends, offsets
        )
        self.commit(end, channels, log_times, offsets)

    def reserve(self, need: int) -> tuple[np.ndarray, int]:
        """(the open chunk's buffer, where the next record goes) with room for `need` bytes (the chunk
        is closed first when they would take it past chunk_size). Write there, then `commit`."""
        if self._used and self._used + need > self.chunk_size:
            self._close_chunk()
        if self._used + need > self._buf.size:
            self._buf = np.concatenate([self._buf[: self._used], np.empty(need + self.chunk_size, dtype=np.uint8)])
        return self._buf, self._used

    def commit(
        self, end: int, channels: np.ndarray, log_times: np.ndarray, offsets: np.ndarray, ordered: bool = False
    ) -> None:
        """The records written since `reserve` end at `end`: message k on channels[k] at log_times[k],
        its record at offsets[k] in the chunk (sequence numbers taken from and advanced in `sequence`).
        `ordered`: log_times do not decrease (their first and last are their range)."""
        n = len(channels)
        if not n:
            return
        log_times = np.asarray(log_times, dtype=np.int64)
        self._used = end
        self._index.append((np.asarray(channels, dtype=np.int64), log_times, np.asarray(offsets, dtype=np.int64)))
        lo, hi = (int(log_times[0]), int(log_times[-1])) if ordered else (int(log_times.min()), int(log_times.max()))
        self._count(n, lo, hi)

    def _count(self, n: int, lo: int, hi: int) -> None:
        """n more messages (n > 0), their log times within [lo, hi] [ns]: the statistics' count and range."""
        self._t_range = [lo, hi] if not self._messages else [min(lo, self._t_range[0]), max(hi, self._t_range[1])]
        self._messages += n

    def _close_chunk(self) -> None:
        """Write the open chunk and its message indexes (one system call)."""
        if not self._used:
            return
        records = memoryview(self._buf)[: self._used]
        parts = self._index
        if len(parts) == 1:
            channels, times, offsets = parts[0]
        else:
            channels, times, offsets = (np.concatenate(p) for p in zip(*parts, strict=True))
        data = records if self._compress is None else self._compress(records)
        comp = self.compression.encode()
        body = 8 + 8 + 8 + 4 + 4 + len(comp) + 8 + len(data)
        buf = np.empty(15 * self.sequence.size + 16 * channels.size, dtype=np.uint8)
        end, ids, starts, t0, t1 = _message_indexes(channels, times, offsets, self.sequence.size, buf)
        head = struct.pack("<BQQQQI", Opcode.CHUNK, body, t0, t1, self._used, zlib.crc32(records))
        head += struct.pack("<I", len(comp)) + comp + struct.pack("<Q", len(data))
        chunk_at, chunk_length = self._pos, len(head) + len(data)
        at = chunk_at + chunk_length + end
        index = memoryview(buf)[:end]
        self._pos += os.writev(self._fh.fileno(), [head, data, index])
        if self._pos != at:
            raise OSError(f"short write to {self._fh.name}: {self._pos - chunk_at} of {at - chunk_at} bytes")
        self._chunks.append((t0, t1, chunk_at, chunk_length, ids, starts, end, len(data), self._used))
        self._used = 0
        self._index = []

    def _chunk_index(self, t0, t1, chunk_at, chunk_length, ids, starts, index_length, size, used) -> bytes:
        """The ChunkIndex record of a chunk written at chunk_at (its message indexes after it at
        `starts`), packed here: the bytes `mcap.records.ChunkIndex.write` gives, at half its cost
        (a 1-hour run closes ~3600 chunks)."""
        base = chunk_at + chunk_length
        entries = [struct.pack("<HQ", c, base + s) for c, s in zip(ids.tolist(), starts.tolist(), strict=True)]
        comp = self.compression.encode()
        body = struct.pack("<QQQQI", t0, t1, chunk_at, chunk_length, 10 * len(entries)) + b"".join(entries)
        body += struct.pack("<QI", index_length, len(comp)) + comp + struct.pack("<QQ", size, used)
        return struct.pack("<BQ", Opcode.CHUNK_INDEX, len(body)) + body

    def flush(self) -> None:
        """Close the open chunk: everything written is then with the OS (the file is unbuffered; no fsync)."""
        self._close_chunk()

    @property
    def name(self) -> str:
        return self._fh.name

    def hand_over(self) -> tuple[int, int]:
        """Close the open chunk and lend the file to a writer of chunks elsewhere (`mcap_thread`): the
        file descriptor and the offset its next chunk goes to. Nothing may be written here until
        `take_back`; the channels' `sequence` is that writer's to advance meanwhile."""
        self._close_chunk()
        return self._fh.fileno(), self._pos

    def take_back(self, pos: int, chunks: list[tuple], messages: int, t_range: tuple[int, int],
                  records: np.ndarray, index: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:  # fmt: skip
        """The file back from `hand_over`'s borrower, which wrote chunks up to offset `pos` (`chunks`:
        each one's ChunkIndex fields, as `_close_chunk` keeps them) holding `messages` messages in
        `t_range` [ns], and left a chunk open: its message `records` and their (channels, log times,
        offsets), as if they had been written here."""
        self._pos = pos
        self._chunks.extend(chunks)
        if messages:
            self._count(messages, *t_range)
        if records.size:
            self.reserve(records.size)
            self._buf[: records.size] = records
            self._used = records.size
            self._index = [index]

    def close(self) -> None:
        """Write the last chunk, the summary section and the footer; close the file."""
        if self._fh.closed:
            return
        try:
            self._close_chunk()
            self._records(DataEnd(data_section_crc=0))
            self._summary()
        finally:
            self._fh.close()

    def _summary(self) -> None:
        start = self._pos
        builder = RecordBuilder()
        offsets = []
        stats = Statistics(
            message_count=self._messages,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunks),
            message_start_time=self._t_range[0],
            message_end_time=self._t_range[1],
            channel_message_counts={c.id: int(self.sequence[c.id]) for c in self._channels if self.sequence[c.id]},
        )
        chunk_indexes = [_Packed(b"".join(self._chunk_index(*c) for c in self._chunks))] if self._chunks else []
        groups = (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, chunk_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        for opcode, records in groups:
            if not records:
                continue
            at = builder.count
            for r in records:
                r.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=start + at, group_length=builder.count - at))
        offset_start = start + builder.count
        for o in offsets:
            o.write(builder)
        summary = builder.end()
        footer_fields = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, start, offset_start)
        crc = zlib.crc32(footer_fields, zlib.crc32(summary))
        builder = RecordBuilder()
        Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc).write(builder)
        self._fh.write(summary + builder.end() + MAGIC)


class _Packed:
    """Records already packed, written to a RecordBuilder as they are."""

    def __init__(self, data: bytes) -> None:
        self.data = data

    def write(self, builder: RecordBuilder) -> None:
        builder.write(self.data)


@njit(cache=True, inline="always")
def _put_u(out, o, x, n):  # pragma: no cover - compiled
    """x as an n-byte little-endian unsigned integer at out[o]."""
    u = np.uint64(x)
    for i in range(n):
        out[o + i] = np.uint8((u >> np.uint64(8 * i)) & np.uint64(0xFF))


@njit(cache=True)
def put_head(d, channel, sequence, t, size):  # pragma: no cover - compiled
    """A message record's first RECORD_HEAD bytes at d[0:]: opcode, record length, channel id,
    sequence, log time and publish time (both t), for `size` bytes of data after them."""
    d[0] = 0x05
    _put_u(d, 1, 2 + 4 + 8 + 8 + size, 8)
    _put_u(d, 9, channel, 2)
    _put_u(d, 11, sequence, 4)
    _put_u(d, 15, t, 8)
    _put_u(d, 23, t, 8)


@njit(cache=True)
def _message_indexes(channels, times, offsets, n_ids, out):  # pragma: no cover - compiled
    """The chunk's MessageIndex records at out[0:], one per channel with messages, by channel id, each
    listing (log time, offset) of its messages in record order. Returns (end, the channel ids, each
    record's offset in out, the earliest and latest log time)."""
    count = np.zeros(n_ids, dtype=np.int64)
    t0, t1 = times[0], times[0]
    for k in range(channels.shape[0]):
        count[channels[k]] += 1
        t0 = min(t0, times[k])
        t1 = max(t1, times[k])
    used = 0
    for c in range(n_ids):
        if count[c] > 0:
            used += 1
    ids = np.empty(used, dtype=np.int64)
    starts = np.empty(used, dtype=np.int64)
    o = 0
    j = 0
    for c in range(n_ids):
        if count[c] == 0:
            continue
        ids[j], starts[j] = c, o
        j += 1
        n_bytes = 16 * count[c]
        out[o] = _MESSAGE_INDEX
        _put_u(out, o + 1, 2 + 4 + n_bytes, 8)
        _put_u(out, o + 9, c, 2)
        _put_u(out, o + 11, n_bytes, 4)
        o += 15
        for k in range(channels.shape[0]):
            if channels[k] == c:
                _put_u(out, o, times[k], 8)
                _put_u(out, o + 8, offsets[k], 8)
                o += 16
    return o, ids, starts, t0, t1


@njit(cache=True)
def _put_messages(out, o, channels, sequence, times, blob, starts, ends, offsets):  # pragma: no cover - compiled
    """Message records at out[o:], message k's record starting at offsets[k] (sequence numbers from
    sequence[channel], advanced); the end offset. (Writes go through views, whose indices are known
    >= 0: the copies compile to block moves.)"""
    for k in range(channels.shape[0]):
        offsets[k] = o
        src = blob[starts[k] : ends[k]]
        size = src.shape[0]
        d = out[o : o + RECORD_HEAD + size]
        c = channels[k]
        put_head(d, c, sequence[c], times[k], size)
        sequence[c] += 1
        body = d[RECORD_HEAD:]
        for i in range(size):
            body[i] = src[i]
        o += RECORD_HEAD + size
    return o
