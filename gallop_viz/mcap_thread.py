"""The MCAP sink's chunk thread: frame records, chunk CRCs and writes beside the solver.

The solver's thread holds the GIL all the time it computes, so a Python writer thread only waits
(bench/RESULTS.md, session 5). This thread runs one compiled function (`serve`, `nogil`) from start
to stop that never needs the GIL: it takes each batch of frames the sink posts (`ChunkThread.post`:
the addresses of the batch's arrays, read where they are), writes their message records into the
open chunk (`mcap_records._write`, the same bytes as the synchronous path), and closes chunks as
`McapWriter._close_chunk` does: the records' CRC-32 (`crc32`, compiled), their message indexes and
one `write(2)` a chunk, called straight from the compiled code. The chunks it wrote go back to the
`McapWriter` (`ChunkThread.stop`), which writes the rest of the file as before, so the file is byte
for byte what the synchronous path writes (tests/test_mcap_thread.py).

Hand-over between the threads is through int64 counters in `ctl` with a full memory fence around
every publication (`fence`): the sink posts command k in slot k % SLOTS, raises POSTED and writes a
byte to a pipe that the idle thread sleeps on (poll(2)); the thread raises DONE after it is through
with a command, and the sink reuses a slot (and lets go of the arrays it points into) only after
that. (Waking the thread for every batch measured 1-3 % faster than letting it look every 2 ms.)
"""

from __future__ import annotations

import os
import threading
import time

import numba
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from .mcap_records import _write
from .mcap_writer import RECORD_HEAD, McapWriter, _message_indexes, _put_u

#: ctl's entries: commands posted (sink) and done (thread); the first non-finite frame's index in the
#: run (-1: none); the file offset; chunks written and taken by the sink; messages written and their
#: time range; a write error (1: a write failed or fell short); records in the open chunk.
POSTED, DONE, BAD, POS, CHUNKS, DRAINED, MESSAGES, T_LO, T_HI, ERROR, NREC = range(11)
#: commands
FRAMES, FLUSH, STOP = 1, 2, 3
#: commands in flight at most; bytes of frames a command carries at most (a batch is cut to fit)
SLOTS = 8
SLOT_BYTES = 1 << 20
#: the idle thread sleeps in poll(2) on a pipe the sink writes a byte to after each command, and
#: looks at the commands at least this often [ms] (a safety net: no wake-up can be lost anyway)
TICK_MS = 50
#: chunk table rows the sink has not taken yet, at most (it takes them when half are used, and at stop)
TABLE_ROWS = 4096
#: a Chunk record's bytes before its records (no compression): opcode, length, start and end time,
#: uncompressed size, CRC, compression "" and records' length
CHUNK_HEAD = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8
#: dims entries
N_SPANS, N_PTS, N_STR, N_SEC, EVERY, CHUNK_SIZE, GEO_ID, SC_ID, PER_FRAME, N_IDS = range(10)
#: a command: kind, frames, the first's index, then the addresses of the frames' arrays (`post`)
KIND, COUNT, FIRST, ARRAYS = 0, 1, 2, 3

_libc_write = types.ExternalFunction("write", types.intp(types.int32, types.voidptr, types.uintp))
_libc_read = types.ExternalFunction("read", types.intp(types.int32, types.voidptr, types.uintp))
_libc_poll = types.ExternalFunction("poll", types.int32(types.voidptr, types.uint64, types.int32))
_usleep = types.ExternalFunction("usleep", types.int32(types.uint32))


@intrinsic
def fence(typingctx):
    """A sequentially consistent memory fence (LLVM `fence seq_cst`): no load or store moves across it."""

    def codegen(context, builder, signature, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen


@intrinsic
def _f64s(typingctx, address):
    """The float64 pointer at an integer address (to view the sink's arrays with numba.carray)."""
    if not isinstance(address, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return types.CPointer(types.float64)(address), codegen


def crc_tables() -> np.ndarray:
    """(8, 256) uint32 tables of CRC-32 (zlib's: reflected 0xEDB88320) for slicing by 8."""
    t = np.zeros((8, 256), dtype=np.uint32)
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        t[0, i] = c
    for k in range(1, 8):
        t[k] = (t[k - 1] >> 8) ^ t[0, t[k - 1] & 0xFF]
    return t


@njit(cache=True, nogil=True)
def crc32(data, t):  # pragma: no cover - compiled
    """zlib.crc32(data) of uint8 data, 8 bytes a step (t: `crc_tables()`)."""
    c = np.uint32(0xFFFFFFFF)
    n = data.shape[0]
    i = 0
    while i + 8 <= n:
        lo = c ^ (
            np.uint32(data[i])
            | (np.uint32(data[i + 1]) << np.uint32(8))
            | (np.uint32(data[i + 2]) << np.uint32(16))
            | (np.uint32(data[i + 3]) << np.uint32(24))
        )
        c = (
            t[7, lo & np.uint32(0xFF)]
            ^ t[6, (lo >> np.uint32(8)) & np.uint32(0xFF)]
            ^ t[5, (lo >> np.uint32(16)) & np.uint32(0xFF)]
            ^ t[4, lo >> np.uint32(24)]
            ^ t[3, data[i + 4]]
            ^ t[2, data[i + 5]]
            ^ t[1, data[i + 6]]
            ^ t[0, data[i + 7]]
        )
        i += 8
    while i < n:
        c = t[0, (c ^ np.uint32(data[i])) & np.uint32(0xFF)] ^ (c >> np.uint32(8))
        i += 1
    return c ^ np.uint32(0xFFFFFFFF)


@njit(cache=True, nogil=True)
def _write_all(fd, out, start, end):  # pragma: no cover - compiled
    """write(2) out[start:end] to fd, again after a short write; False when a write fails."""
    base = out.ctypes.data
    while start < end:
        got = _libc_write(fd, base + start, end - start)
        if got <= 0:
            return False
        start += got
    return True


@njit(cache=True, nogil=True)
def _close(fd, ctl, out, used, recs, table, n_ids, tables):  # pragma: no cover - compiled
    """Write the open chunk (records at out[CHUNK_HEAD:used], their channels, times and offsets in
    recs[:, :ctl[NREC]]) and its message indexes, as `McapWriter._close_chunk`; its ChunkIndex
    fields go to the next row of `table`. Returns the records' start (the chunk is empty)."""
    nrec = ctl[NREC]
    if used == CHUNK_HEAD:
        return used
    while ctl[CHUNKS] - ctl[DRAINED] >= table.shape[0]:  # the sink has not taken the rows yet
        _usleep(100)
        fence()
    size = used - CHUNK_HEAD
    channels, times, offsets = np.empty(nrec, np.int64), np.empty(nrec, np.int64), np.empty(nrec, np.int64)
    for k in range(nrec):
        channels[k], times[k], offsets[k] = recs[0, k], recs[1, k], recs[2, k] - CHUNK_HEAD
    index = out[used:]
    index_end, ids, starts, t0, t1 = _message_indexes(channels, times, offsets, n_ids, index)
    out[0] = 0x06
    _put_u(out, 1, 8 + 8 + 8 + 4 + 4 + 8 + size, 8)
    _put_u(out, 9, t0, 8)
    _put_u(out, 17, t1, 8)
    _put_u(out, 25, size, 8)
    _put_u(out, 33, crc32(out[CHUNK_HEAD:used], tables), 4)
    _put_u(out, 37, 0, 4)
    _put_u(out, 41, size, 8)
    if not _write_all(fd, out, 0, used + index_end):
        ctl[ERROR] = 1
        return CHUNK_HEAD
    row = table[ctl[CHUNKS] % table.shape[0]]
    row[0], row[1], row[2], row[3], row[4], row[5], row[6] = t0, t1, ctl[POS], used, index_end, size, size
    row[7] = ids.shape[0]
    for j in range(ids.shape[0]):
        row[8 + 2 * j], row[9 + 2 * j] = ids[j], starts[j]
    ctl[POS] += used + index_end
    fence()
    ctl[CHUNKS] += 1
    ctl[NREC] = 0
    return CHUNK_HEAD


@njit(cache=True, nogil=True)
def _views(cmd, dims):  # pragma: no cover - compiled
    """The arrays of a FRAMES command's b frames (the sink's own memory, `ChunkThread.post`) and their
    log times and geometry flags, as `McapSink._write_pending` hands them to `mcap_records._write`."""
    b, first, a = cmd[COUNT], cmd[FIRST], ARRAYS
    n_spans, n_pts, n_str, n_sec = dims[N_SPANS], dims[N_PTS], dims[N_STR], dims[N_SEC]
    values = numba.carray(_f64s(cmd[a]), (b, 11))
    cable = numba.carray(_f64s(cmd[a + 1]), (b, n_spans, n_pts, 3))
    pivots = numba.carray(_f64s(cmd[a + 2]), (b, n_str, 3))
    ends = numba.carray(_f64s(cmd[a + 3]), (b, n_str, 3))
    swing = numba.carray(_f64s(cmd[a + 4]), (b, n_str))
    pull = numba.carray(_f64s(cmd[a + 5]), (b, n_str))
    sections = numba.carray(_f64s(cmd[a + 6]), (b, 2, n_sec))
    ns = np.empty(b, dtype=np.int64)
    geo = np.empty(b, dtype=np.bool_)
    for f in range(b):
        ns[f] = np.int64(np.rint(values[f, 2] * 1e9))  # fmt.t_ns_array
        geo[f] = (first + f) % dims[EVERY] == 0
    return values, cable, pivots, ends, swing, pull, sections, ns, geo


@njit(cache=True, nogil=True)
def _account(ctl, rec, n, bad, first, recs):  # pragma: no cover - compiled
    """After `_write` wrote n records (rec) of a batch: their index entries to recs, the message count
    and time range (`McapWriter.commit(ordered=True)`) and a non-finite frame (ctl[BAD])."""
    nrec = ctl[NREC]
    for k in range(n):
        recs[0, nrec + k], recs[1, nrec + k], recs[2, nrec + k] = rec[0, k], rec[1, k], rec[2, k]
    ctl[NREC] = nrec + n
    if n:
        lo, hi = rec[1, 0], rec[1, n - 1]  # the frames come in time order
        if ctl[MESSAGES] == 0:
            ctl[T_LO], ctl[T_HI] = lo, hi
        else:
            ctl[T_LO], ctl[T_HI] = min(lo, ctl[T_LO]), max(hi, ctl[T_HI])
        ctl[MESSAGES] += n
    if bad >= 0:
        fence()
        ctl[BAD] = first + bad


@njit(cache=True, nogil=True)
def serve(fd, wake, ctl, cmds, dims, out, recs, table, consts, bounds, sequence, tables):  # pragma: no cover
    """The thread's whole life: run the posted commands in order until STOP (see the module
    docstring), in poll(2) on the pipe `wake` for TICK_MS at a time while there are none. FRAMES: a
    batch's records into the open chunk, which is written first when the batch would take it past the
    chunk size (`McapWriter.reserve`); FLUSH: write the open chunk; STOP: leave the open chunk in `out`
    for the McapWriter (or write it first: STOP with a count of 1). After a non-finite frame or a failed
    write, batches are skipped."""
    done = ctl[DONE]
    used = CHUNK_HEAD
    ticks = np.empty(64, dtype=np.uint8)
    pfd = np.zeros(2, dtype=np.int32)
    while True:
        fence()
        if ctl[POSTED] == done:
            pfd[0], pfd[1] = wake, 1  # struct pollfd {fd, events = POLLIN, revents = 0}
            if _libc_poll(pfd.ctypes.data, 1, TICK_MS) > 0:
                _libc_read(wake, ticks.ctypes.data, 64)
            continue
        fence()
        cmd = cmds[done % cmds.shape[0]]
        kind = cmd[KIND]
        if kind == FRAMES and ctl[BAD] < 0 and ctl[ERROR] == 0:
            b, first = cmd[COUNT], cmd[FIRST]
            if used > CHUNK_HEAD and used - CHUNK_HEAD + b * dims[PER_FRAME] > dims[CHUNK_SIZE]:
                used = _close(fd, ctl, out, used, recs, table, dims[N_IDS], tables)
            if ctl[ERROR] == 0:  # the records, as McapSink._write_pending writes them
                values, cable, pivots, ends, swing, pull, sections, ns, geo = _views(cmd, dims)
                rec = np.empty((3, 2 * b), dtype=np.int64)
                used, n, bad = _write(
                    out, used, geo, ns, values, cable, pivots, ends, swing, pull, sections, consts, bounds,
                    dims[GEO_ID], dims[SC_ID], sequence, rec,
                )  # fmt: skip
                _account(ctl, rec, n, bad, first, recs)
        elif (kind == FLUSH or (kind == STOP and cmd[COUNT] == 1)) and ctl[ERROR] == 0:
            used = _close(fd, ctl, out, used, recs, table, dims[N_IDS], tables)
        done += 1
        fence()
        ctl[DONE] = done
        if kind == STOP:
            return used


@njit(cache=True)
def _publish(ctl, i, value):  # pragma: no cover - compiled
    """ctl[i] = value once every store before it is visible (fences on both sides)."""
    fence()
    ctl[i] = value
    fence()


class ChunkThread:
    """Runs `serve` on a thread for one McapWriter from now until `stop`: the writer's open chunk is
    written first, and the writer must not be used until `stop` hands the file back.
    shape: (spans, points a span, strings, tension sections) of every frame; ids: the (geometry,
    scalars) channels; per_frame: the bytes a frame's records take at most; b_max: frames a batch
    at most; consts, bounds: `GeometryEncoder.layout` of the frames."""

    def __init__(
        self, writer: McapWriter, shape: tuple[int, int, int, int], geometry_every: int, ids: tuple[int, int],
        per_frame: int, b_max: int, consts: np.ndarray, bounds: np.ndarray,
    ) -> None:  # fmt: skip
        fd, pos = writer.hand_over()
        self.writer = writer
        self._chunks: list[tuple] = []  # the ChunkIndex fields of the chunks written, for the writer
        dims = [*shape, geometry_every, writer.chunk_size, *ids, per_frame, writer.sequence.size]
        self.dims = np.array(dims, dtype=np.int64)  # in the order of N_SPANS ... N_IDS
        self.ctl = np.zeros(16, dtype=np.int64)
        self.ctl[BAD] = -1
        self.ctl[POS] = pos
        self.cmds = np.zeros((SLOTS, ARRAYS + 7), dtype=np.int64)
        self._arrays: list[tuple | None] = [None] * SLOTS  # what each command's addresses point into
        need = b_max * per_frame
        max_recs = (writer.chunk_size + need) // RECORD_HEAD + 2 * b_max + 1
        self.out = np.empty(CHUNK_HEAD + writer.chunk_size + need + 15 * writer.sequence.size + 16 * max_recs, np.uint8)
        self.recs = np.empty((3, max_recs), dtype=np.int64)
        self.table = np.zeros((TABLE_ROWS, 8 + 2 * writer.sequence.size), dtype=np.int64)
        self.posted = 0
        self._end = CHUNK_HEAD
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        args = (fd, self._wake_r, self.ctl, self.cmds, self.dims, self.out, self.recs, self.table)
        args += (consts, bounds, writer.sequence, _TABLES)
        if not serve.signatures:  # compiled or loaded from numba's cache here, once, not on the thread
            serve.compile(tuple(numba.typeof(a) for a in args))
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=args, name="gallop-mcap", daemon=True)
        self._thread.start()

    def _run(self, *args) -> None:
        try:
            self._end = int(serve(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the sink's thread by `_check`
            self._error = exc

    def _check(self) -> None:
        if self._error is not None:
            raise RuntimeError(f"the MCAP chunk thread failed: {self._error!r}") from self._error

    # -- the sink's side ------------------------------------------------------------------------
    def _slot(self) -> int:
        """The slot of the next command, once the thread is through with the one before in it."""
        while self.posted - int(self.ctl[DONE]) >= SLOTS:
            self._check()
            if not self._thread.is_alive():
                raise RuntimeError("the MCAP chunk thread stopped")
            self._wake()
            time.sleep(50e-6)
        return self.posted % SLOTS

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"\x01")
        except BlockingIOError:  # the pipe is full of wake-ups the thread has not read: it is awake
            pass

    def _post(self, slot: int, kind: int, b: int = 0, first: int = 0) -> None:
        self.cmds[slot, :ARRAYS] = (kind, b, first)
        self.posted += 1
        _publish(self.ctl, POSTED, self.posted)
        self._wake()
        if self.ctl[CHUNKS] - self.ctl[DRAINED] > TABLE_ROWS // 2:
            self._drain()

    def post(self, first: int, arrays: tuple[np.ndarray, ...]) -> None:
        """Frames first, first + 1, ... as their arrays: values (B, 11) (`mcap_sink._values`), cable,
        pivots, ends, swing, pull and sections (B, 2, n_sections). The thread reads them where they are
        (float64, C order; kept alive here until it is through): they must not change meanwhile,
        as a frame's arrays never do once the solver handed it out."""
        if self.ctl[ERROR]:
            raise OSError(f"writing {self.writer.name} failed")
        slot = self._slot()
        arrays = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
        self._arrays[slot] = arrays
        self.cmds[slot, ARRAYS:] = [a.ctypes.data for a in arrays]
        self._post(slot, FRAMES, len(arrays[0]), first)

    def flush(self) -> None:
        self._post(self._slot(), FLUSH)

    @property
    def done(self) -> int:
        """Commands done."""
        return int(self.ctl[DONE])

    @property
    def bad(self) -> int:
        """The first non-finite frame's index in the run (-1: none so far)."""
        return int(self.ctl[BAD])

    def _drain(self) -> None:
        """Take the chunk table's new rows into the writer's chunk list."""
        chunks, drained = int(self.ctl[CHUNKS]), int(self.ctl[DRAINED])
        for k in range(drained, chunks):
            r = self.table[k % TABLE_ROWS].tolist()
            n = r[7]
            ids, starts = np.array(r[8 : 8 + 2 * n : 2]), np.array(r[9 : 9 + 2 * n : 2])
            self._chunks.append((r[0], r[1], r[2], r[3], ids, starts, r[4], r[5], r[6]))
        if chunks > drained:
            _publish(self.ctl, DRAINED, chunks)

    def stop(self, close: bool = False) -> None:
        """Run what is posted, stop the thread and hand the file back to the writer, with the open
        chunk's records (as if the writer had written them itself); `close`: write that chunk first
        (when no message is to follow in it)."""
        self._post(self._slot(), STOP, int(close))
        self._thread.join()
        self._arrays = [None] * SLOTS
        os.close(self._wake_r)
        os.close(self._wake_w)
        self._check()
        self._drain()
        ctl = self.ctl
        if ctl[ERROR]:
            raise OSError(f"writing {self.writer.name} failed")
        nrec, recs = int(ctl[NREC]), self.recs
        index = (recs[0, :nrec].copy(), recs[1, :nrec].copy(), recs[2, :nrec] - CHUNK_HEAD)
        t_range = (int(ctl[T_LO]), int(ctl[T_HI]))
        records = self.out[CHUNK_HEAD : self._end]
        self.writer.take_back(int(ctl[POS]), self._chunks, int(ctl[MESSAGES]), t_range, records, index)


_TABLES = crc_tables()
