"""gallop's MCAP writer makes files that the `mcap` package reads as any MCAP file: the messages in
order on their channels, every chunk's CRC valid, an indexed summary (chunk and message indexes, a
statistics record, metadata indexes) whose CRC holds, and a file cut off mid-way readable up to its
last whole chunk."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, DataEnd, Footer, MessageIndex
from mcap.stream_reader import StreamReader

from gallop_viz.recording.writer import McapWriter


def write(path, compression, chunk_size=2000, n=300):
    """A file of n messages on two channels in batches of 50, with a flush after the first batch and
    metadata before and after; the messages (channel id, log time, data) in the order written."""
    w = McapWriter(path, profile="test", compression=compression, chunk_size=chunk_size)
    schema = w.add_schema("s", "jsonschema", b"{}")
    a, b = w.add_channel("/a", "json", schema), w.add_channel("/b", "json", schema)
    w.add_metadata("first", {"k": "v"})
    msgs = [(a if i % 3 else b, 1000 * i, b'{"i": %d}' % i + b" " * (i % 7)) for i in range(n)]
    blob = np.frombuffer(b"".join(m[2] for m in msgs), np.uint8)
    ends = np.cumsum([len(m[2]) for m in msgs])
    starts = ends - [len(m[2]) for m in msgs]
    for k in range(0, n, 50):
        sl = slice(k, k + 50)
        w.add_messages(
            np.array([m[0] for m in msgs[sl]]), np.array([m[1] for m in msgs[sl]]), blob, starts[sl], ends[sl]
        )
        if k == 0:
            w.flush()
    w.add_message(a, 10**12, b'{"last": true}')
    msgs.append((a, 10**12, b'{"last": true}'))
    w.add_metadata("second", {"x": "y"})
    w.close()
    return msgs


@pytest.mark.parametrize("compression", [None, "lz4", "zstd"])
def test_messages_indexes_and_crcs_read_back(tmp_path, compression):
    path = tmp_path / "w.mcap"
    msgs = write(path, compression)
    with open(path, "rb") as fh:  # sequentially, every CRC checked
        records = list(StreamReader(fh, validate_crcs=True, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert len(chunks) >= 5 and all(c.compression == (compression or "") for c in chunks)
    assert isinstance(records[-1], Footer) and any(isinstance(r, DataEnd) for r in records)
    assert sum(isinstance(r, MessageIndex) for r in records) == 2 * len(chunks) - 1  # the last has /a only
    with open(path, "rb") as fh:  # through the summary and its indexes, as viewers do
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(msgs) and summary.statistics.chunk_count == len(chunks)
        assert summary.statistics.channel_message_counts == {1: 200 + 1, 2: 100}
        assert len(summary.chunk_indexes) == len(chunks) and reader.get_header().profile == "test"
        got = [(ch.id, m.log_time, m.data) for _, ch, m in reader.iter_messages()]
        assert got == sorted(msgs, key=lambda m: m[1])
        only_b = [(ch.id, m.log_time, m.data) for _, ch, m in reader.iter_messages(topics=["/b"], starting_at=50_000)]
        assert only_b == [m for m in msgs if m[0] == 2 and m[1] >= 50_000]
        assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [("first", {"k": "v"}), ("second", {"x": "y"})]
        seqs = [m.sequence for _, ch, m in reader.iter_messages(topics=["/b"])]
        assert seqs == list(range(100))


def test_summary_crc_and_footer(tmp_path):
    path = tmp_path / "w.mcap"
    write(path, None)
    data = path.read_bytes()
    assert data[:8] == data[-8:] == b"\x89MCAP0\r\n"
    opcode, length, summary_start, offset_start, crc = struct.unpack("<BQQQI", data[-8 - 29 : -8])
    assert opcode == 0x02 and length == 20 and summary_start < offset_start < len(data)
    assert crc == zlib.crc32(data[summary_start : -8 - 4])


def test_a_file_cut_off_reads_up_to_its_last_whole_chunk(tmp_path):
    path = tmp_path / "w.mcap"
    msgs = write(path, "lz4")
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    got = []
    with open(cut, "rb") as fh, pytest.raises(Exception):  # noqa: B017 - the mcap package's end-of-file error
        for r in StreamReader(fh, validate_crcs=True).records:
            if hasattr(r, "log_time"):
                got.append(r.log_time)
    assert 50 <= len(got) < len(msgs) and got == [m[1] for m in msgs[: len(got)]]


def test_bad_compression_is_refused(tmp_path):
    with pytest.raises(ValueError, match="compression must be one of"):
        McapWriter(tmp_path / "x.mcap", compression="gzip")


def test_chunk_indexes_and_time_range_match_the_chunks(tmp_path):
    """Each ChunkIndex (built at close from what each chunk close kept) points at its chunk, with the
    chunk's time range, sizes and the offsets of its message indexes; the statistics' time range is
    that of all messages."""
    path = tmp_path / "w.mcap"
    msgs = write(path, None)
    data = path.read_bytes()
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert (summary.statistics.message_start_time, summary.statistics.message_end_time) == (0, 10**12)
    assert min(m[1] for m in msgs) == 0
    for ci in summary.chunk_indexes:
        opcode, _, t0, t1, size = struct.unpack_from("<BQQQQ", data, ci.chunk_start_offset)
        assert opcode == 0x06 and (t0, t1) == (ci.message_start_time, ci.message_end_time)
        assert size == ci.uncompressed_size == ci.compressed_size
        for channel, at in ci.message_index_offsets.items():
            op, _, ch = struct.unpack_from("<BQH", data, at)
            assert op == 0x07 and ch == channel
            assert ci.chunk_start_offset + ci.chunk_length <= at


@pytest.mark.parametrize("compression", [None, "zstd"])
def test_packed_chunk_indexes_are_the_mcap_packages_bytes(tmp_path, compression):
    """The writer packs its ChunkIndex records itself: the bytes `mcap.records.ChunkIndex.write` gives
    for the same fields."""
    w = McapWriter(tmp_path / "p.mcap", compression=compression, chunk_size=2000)
    schema = w.add_schema("s", "jsonschema", b"{}")
    a, b = w.add_channel("/a", "json", schema), w.add_channel("/b", "json", schema)
    for i in range(400):
        w.add_message(a if i % 3 else b, 1000 * i, b'{"i": %d}' % i)
    w.close()
    assert len(w._chunks) > 5 and any(len(c[4]) == 2 for c in w._chunks)
    for t0, t1, at, length, ids, starts, index_length, size, used in w._chunks:
        builder = RecordBuilder()
        ChunkIndex(
            message_start_time=t0,
            message_end_time=t1,
            chunk_start_offset=at,
            chunk_length=length,
            message_index_offsets={c: at + length + s for c, s in zip(ids.tolist(), starts.tolist(), strict=True)},
            message_index_length=index_length,
            compression=compression or "",
            compressed_size=size,
            uncompressed_size=used,
        ).write(builder)
        assert w._chunk_index(t0, t1, at, length, ids, starts, index_length, size, used) == builder.end()
