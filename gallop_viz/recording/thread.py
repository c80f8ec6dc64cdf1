"""The MCAP sink's chunk thread: frame records, chunk CRCs and writes beside the solver.

The solver's thread holds the GIL all the time it computes, so a Python writer thread only waits
(bench/RESULTS.md, session 5). This thread runs one compiled function (`serve`, `nogil`) from start
to stop that never needs the GIL. It reads the frames where the solver wrote them: the sink posts a
*segment* (`ChunkThread.segment`) whenever a frame is not the next row of the FrameBlock before it
(a new block, about every 256 frames; or the sink's own staging rows), with the addresses of that
row's arrays, and publishes the count of frames ready every few frames (`ChunkThread.ready`). The
thread cuts the frames into the batches the synchronous path cuts (`McapSink.write`: `batch` frames,
or up to the frame `flush_every_s` of simulated time after the last flush, which then closes the
chunk), writes their message records into the open chunk (`mcap_records._write`, the same bytes), and
closes chunks as `McapWriter._close_chunk` does: the records' CRC-32 (`mcap_crc`), their
message indexes and one `write(2)` a chunk, called straight from the compiled code. The chunks it
wrote go back to the `McapWriter` (`ChunkThread.stop`), which writes the rest of the file as before,
so the file is byte for byte what the synchronous path writes (tests/test_mcap_thread.py).

Hand-over between the threads is through int64 counters in `ctl` with a full memory fence around
every publication (`fence`): segment k goes in slot k % SLOTS before POSTED counts it, READY counts
the frames whose rows are written, STOP asks the thread to write the rest and return. The thread
counts a segment DONE once it wrote a frame after it (so the last frame written and the first not
written are always in segments not done), and the sink lets go of a segment's rows and reuses its
slot only after that. While frames come, the thread looks for them every TICK_US; with none, less
and less often (at most every IDLE_MS), and then the next frames, segment or STOP wake it at once
(a byte on a pipe it polls).
"""

from __future__ import annotations

import os
import threading
import time

import numba
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from gallop_viz.recording.crc import chunk_crc, crc_tables, zlib_crc32_address
from gallop_viz.recording.records import _write
from gallop_viz.recording.writer import RECORD_HEAD, McapWriter, _message_indexes, _put_u
from solver.run.frames import BLOCK_FIELDS

#: ctl's entries: segments posted (sink) and done (thread); the first non-finite frame's index in the
#: run (-1: none); the file offset; chunks written and taken by the sink; messages written and their
#: time range; a write error (1: a write failed or fell short); records in the open chunk; frames
#: ready (sink); stop (sink: 1, leave the open chunk to the McapWriter; 2, write it first); how long
#: the thread sleeps now [us] (0: awake); 1 once it runs `serve`.
POSTED, DONE, BAD, POS, CHUNKS, DRAINED, MESSAGES, T_LO, T_HI, ERROR, NREC, READY, STOP, SLEEP, LIVE = range(15)
#: segments in flight at most; bytes of frames a batch carries at most (the sink cuts batches to fit)
SLOTS = 8
SLOT_BYTES = 1 << 20
#: while frames come, the thread looks for more every TICK_US [us]; with none, ever less often, up
#: to every IDLE_MS [ms] (and the sink wakes it when it has more)
TICK_US = 200
IDLE_MS = 20
#: chunk table rows the sink has not taken yet, at most (it takes them when half are used, and at stop)
TABLE_ROWS = 4096
#: a Chunk record's bytes before its records (no compression): opcode, length, start and end time,
#: uncompressed size, CRC, compression "" and records' length
CHUNK_HEAD = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8
#: dims entries (ZCRC: the address of libz's crc32, 0 where there is none)
N_SPANS, N_PTS, N_STR, N_SEC, EVERY, CHUNK_SIZE, GEO_ID, SC_ID, PER_FRAME, N_IDS, BATCH, ZCRC = range(12)
#: a segment: its first frame's index in the run, then the addresses of that frame's rows: values
#: (FrameBlock.scalars), cable, pivots, string ends, swing, pulls and section tensions (SEGMENT_FIELDS)
FIRST, ARRAYS = 0, 1
#: the FrameBlock fields of a segment's rows, in the order of its addresses (the sections come last)
SEGMENT_FIELDS = ("scalars", *BLOCK_FIELDS)
#: no segment after it: frames up to here may be in it
_OPEN = 1 << 62

_libc_write = types.ExternalFunction("write", types.intp(types.int32, types.voidptr, types.uintp))
_libc_read = types.ExternalFunction("read", types.intp(types.int32, types.voidptr, types.uintp))
_libc_ppoll = types.ExternalFunction("ppoll", types.int32(types.voidptr, types.uint64, types.voidptr, types.voidptr))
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
def _close(fd, ctl, out, used, recs, table, n_ids, tables, zcrc):  # pragma: no cover - compiled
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
    _put_u(out, 33, chunk_crc(out[CHUNK_HEAD:used], zcrc, tables), 4)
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
def _views(cmd, dims, lo, hi):  # pragma: no cover - compiled
    """The arrays of frames lo .. hi - 1 of the segment `cmd` (rows where the solver or the sink wrote
    them, `ChunkThread.segment`) and their log times and geometry flags, as `McapSink._write_pending`
    hands a batch to `mcap_records._write`."""
    b, r = hi - lo, lo - cmd[FIRST]
    n_spans, n_pts, n_str, n_sec = dims[N_SPANS], dims[N_PTS], dims[N_STR], dims[N_SEC]
    a = ARRAYS
    values = numba.carray(_f64s(cmd[a] + 8 * 11 * r), (b, 11))
    cable = numba.carray(_f64s(cmd[a + 1] + 8 * n_spans * n_pts * 3 * r), (b, n_spans, n_pts, 3))
    pivots = numba.carray(_f64s(cmd[a + 2] + 8 * n_str * 3 * r), (b, n_str, 3))
    ends = numba.carray(_f64s(cmd[a + 3] + 8 * n_str * 3 * r), (b, n_str, 3))
    swing = numba.carray(_f64s(cmd[a + 4] + 8 * n_str * r), (b, n_str))
    pull = numba.carray(_f64s(cmd[a + 5] + 8 * n_str * r), (b, n_str))
    sections = numba.carray(_f64s(cmd[a + 6] + 8 * 2 * n_sec * r), (b, 2, n_sec))
    ns = np.empty(b, dtype=np.int64)
    geo = np.empty(b, dtype=np.bool_)
    for f in range(b):
        ns[f] = np.int64(np.rint(values[f, 2] * 1e9))  # fmt.t_ns_array
        geo[f] = (lo + f) % dims[EVERY] == 0
    return values, cable, pivots, ends, swing, pull, sections, ns, geo


@njit(cache=True, nogil=True)
def _seg_end(cmds, s, posted):  # pragma: no cover - compiled
    """The index of the first frame after segment s (_OPEN while no segment follows it)."""
    return cmds[(s + 1) % cmds.shape[0], FIRST] if s + 1 < posted else _OPEN


@njit(cache=True, nogil=True)
def _t_s(cmds, s, i):  # pragma: no cover - compiled
    """The time [s] of frame i, in segment s (its values' third entry)."""
    cmd = cmds[s % cmds.shape[0]]
    return numba.carray(_f64s(cmd[ARRAYS] + 8 * 11 * (i - cmd[FIRST])), 11)[2]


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
def _batch(
    fd, ctl, cmds, posted, seg, lo, hi, dims, out, used, recs, table, consts, bounds, sequence, tables
):  # pragma: no cover - compiled
    """Frames lo .. hi - 1 (from segment seg on) as one batch of `McapSink._write_pending`: the open
    chunk written first when the batch would take it past the chunk size (`McapWriter.reserve`), then
    their records, a segment's part at a time (the same bytes as one pass), up to a non-finite frame
    (ctl[BAD]) or a failed write. Returns (the open chunk's end, the segment of frame hi - 1)."""
    if used > CHUNK_HEAD and used - CHUNK_HEAD + (hi - lo) * dims[PER_FRAME] > dims[CHUNK_SIZE]:
        used = _close(fd, ctl, out, used, recs, table, dims[N_IDS], tables, dims[ZCRC])
    i = lo
    while i < hi and ctl[ERROR] == 0 and ctl[BAD] < 0:
        while i >= _seg_end(cmds, seg, posted):
            seg += 1
        top = min(hi, _seg_end(cmds, seg, posted))
        values, cable, pivots, ends, swing, pull, sections, ns, geo = _views(cmds[seg % cmds.shape[0]], dims, i, top)
        rec = np.empty((3, 2 * (top - i)), dtype=np.int64)
        used, n, bad = _write(
            out, used, geo, ns, values, cable, pivots, ends, swing, pull, sections, consts, bounds,
            dims[GEO_ID], dims[SC_ID], sequence, rec,
        )  # fmt: skip
        _account(ctl, rec, n, bad, i, recs)
        i = top
    return used, seg


@njit(cache=True, nogil=True)
def serve(fd, wake, ctl, cmds, dims, flush_s, out, recs, table, consts, bounds, sequence, tables):  # pragma: no cover
    """The thread's whole life (see the module docstring): the frames ready, cut into the batches of
    `McapSink.write` - `dims[BATCH]` frames, or up to the frame flush_s[0] seconds after the last
    flush (the batch's records then close the chunk) - written as they are complete; at STOP, the
    rest as the last batch, and the open chunk left in `out` for the McapWriter (or written first:
    STOP = 2). After a non-finite frame or a failed write, nothing more is written. Returns the open
    chunk's end in `out`."""
    used = CHUNK_HEAD
    lo = scan = 0  # the next batch's first frame; the frames looked at for its end
    seg = sseg = done = 0  # the segments of frames lo and scan; segments done
    flushed = 0.0
    idle = seen = 0  # sleeps since frames last came; frames ready when the thread last looked
    ticks = np.empty(64, dtype=np.uint8)
    pfd = np.zeros(2, dtype=np.int32)
    wait = np.zeros(2, dtype=np.int64)  # struct timespec
    _publish(ctl, LIVE, 1)
    while True:
        fence()
        stop, posted, ready = ctl[STOP], ctl[POSTED], ctl[READY]
        fence()
        if ready != seen:
            idle, seen = 0, ready
        live = ctl[BAD] < 0 and ctl[ERROR] == 0
        hi, flush = -1, False
        while live and scan < ready:
            while scan >= _seg_end(cmds, sseg, posted):
                sseg += 1
            t = _t_s(cmds, sseg, scan)
            scan += 1
            if t - flushed >= flush_s[0]:
                hi, flush, flushed = scan, True, t
                break
            if scan - lo >= dims[BATCH]:
                hi = scan
                break
        if hi < 0 and stop and live and lo < ready:
            hi = ready
        if hi >= 0:
            used, seg = _batch(
                fd, ctl, cmds, posted, seg, lo, hi, dims, out, used, recs, table, consts, bounds, sequence, tables
            )
            if flush and ctl[ERROR] == 0:
                used = _close(fd, ctl, out, used, recs, table, dims[N_IDS], tables, dims[ZCRC])
            lo = hi
            while ctl[BAD] < 0 and done + 1 < posted and cmds[(done + 1) % cmds.shape[0], FIRST] < lo:
                done += 1  # a frame after segment `done` is written
            fence()
            ctl[DONE] = done
            idle = 0
            continue
        if stop:
            if stop == 2 and ctl[ERROR] == 0:
                used = _close(fd, ctl, out, used, recs, table, dims[N_IDS], tables, dims[ZCRC])
            fence()
            ctl[DONE] = posted
            return used
        us = min(TICK_US << min(idle, 10), IDLE_MS * 1000)
        wait[0], wait[1] = 0, us * 1000
        ctl[SLEEP] = us
        idle += 1
        pfd[0], pfd[1] = wake, 1  # struct pollfd {fd, events = POLLIN, revents = 0}
        if _libc_ppoll(pfd.ctypes.data, 1, wait.ctypes.data, 0) > 0:
            _libc_read(wake, ticks.ctypes.data, 64)
            idle = 0
        ctl[SLEEP] = 0


@njit(cache=True)
def _post(ctl, cmds, first, row, values, cable, pivots, ends, swing, pull, sections):  # pragma: no cover
    """Segment ctl[POSTED]: frames first, ... as rows `row`, ... of the arrays (`ChunkThread.segment`)."""
    cmd = cmds[ctl[POSTED] % cmds.shape[0]]
    cmd[FIRST] = first
    cmd[ARRAYS] = values.ctypes.data + row * values.strides[0]
    cmd[ARRAYS + 1] = cable.ctypes.data + row * cable.strides[0]
    cmd[ARRAYS + 2] = pivots.ctypes.data + row * pivots.strides[0]
    cmd[ARRAYS + 3] = ends.ctypes.data + row * ends.strides[0]
    cmd[ARRAYS + 4] = swing.ctypes.data + row * swing.strides[0]
    cmd[ARRAYS + 5] = pull.ctypes.data + row * pull.strides[0]
    cmd[ARRAYS + 6] = sections.ctypes.data
    fence()
    ctl[POSTED] += 1
    fence()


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
    (`McapSink.batch`); flush_every_s: simulated time between flushes (`McapSink.flush_every_s`);
    consts, bounds: `GeometryEncoder.layout` of the frames."""

    def __init__(
        self, writer: McapWriter, shape: tuple[int, int, int, int], geometry_every: int, ids: tuple[int, int],
        per_frame: int, b_max: int, flush_every_s: float, consts: np.ndarray, bounds: np.ndarray,
    ) -> None:  # fmt: skip
        fd, pos = writer.hand_over()
        self.writer = writer
        self._chunks: list[tuple] = []  # the ChunkIndex fields of the chunks written, for the writer
        dims = [*shape, geometry_every, writer.chunk_size, *ids, per_frame, writer.sequence.size, b_max, _ZCRC]
        self.dims = np.array(dims, dtype=np.int64)  # in the order of N_SPANS ... ZCRC
        self.ctl = np.zeros(16, dtype=np.int64)
        self.ctl[BAD] = -1
        self.ctl[POS] = pos
        self.cmds = np.zeros((SLOTS, ARRAYS + 7), dtype=np.int64)
        need = b_max * per_frame
        max_recs = (writer.chunk_size + need) // RECORD_HEAD + 2 * b_max + 1
        self.out = np.empty(CHUNK_HEAD + writer.chunk_size + need + 15 * writer.sequence.size + 16 * max_recs, np.uint8)
        self.recs = np.empty((3, max_recs), dtype=np.int64)
        self.table = np.zeros((TABLE_ROWS, 8 + 2 * writer.sequence.size), dtype=np.int64)
        self.posted = 0
        self._end = CHUNK_HEAD
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        args = (fd, self._wake_r, self.ctl, self.cmds, self.dims, np.array([flush_every_s]), self.out, self.recs)
        args += (self.table, consts, bounds, writer.sequence, _TABLES)
        if not serve.signatures:  # compiled or loaded from numba's cache here, once, not on the thread
            serve.compile(tuple(numba.typeof(a) for a in args))
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=args, name="gallop-mcap", daemon=True)
        self._thread.start()
        # the thread needs the GIL to enter `serve`, and the solver's thread may keep it for a switch
        # interval (5 ms) once it runs: it gives it up here until the thread is in
        while not self.ctl[LIVE] and self._thread.is_alive():
            time.sleep(20e-6)

    def _run(self, *args) -> None:
        try:
            self._end = int(serve(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the sink's thread by `check`
            self._error = exc

    def check(self) -> None:
        """Raise what stopped the thread: RuntimeError (it failed), OSError (a write failed)."""
        if self._error is not None:
            raise RuntimeError(f"the MCAP chunk thread failed: {self._error!r}") from self._error
        if self.ctl[ERROR]:
            raise OSError(f"writing {self.writer.name} failed")

    # -- the sink's side ------------------------------------------------------------------------
    @property
    def halted(self) -> bool:
        """The thread writes no more: a frame was not finite, or a write failed."""
        return bool(self.ctl[BAD] >= 0 or self.ctl[ERROR])

    def segment(self, first: int, row: int, arrays: tuple[np.ndarray, ...]) -> bool:
        """Frames first, first + 1, ... are rows row, row + 1, ... of `arrays` (a FrameBlock's
        SEGMENT_FIELDS, float64 in C order) until the next segment, their section tensions rows 0, 1,
        ... of arrays[6] (B, 2, sections). The rows must stay where they are, unchanged, until `done`
        passes this segment (`posted` - 1 now). Waits while SLOTS segments are in flight; False (nothing
        posted) when the thread halted."""
        while self.posted - int(self.ctl[DONE]) >= SLOTS:
            if self.halted or self._error is not None:
                return False
            if not self._thread.is_alive():
                raise RuntimeError("the MCAP chunk thread stopped")
            self._wake()
            time.sleep(50e-6)
        _post(self.ctl, self.cmds, first, row, *arrays)
        self.posted += 1
        self._rouse()
        if self.ctl[CHUNKS] - self.ctl[DRAINED] > TABLE_ROWS // 2:
            self._drain()
        return True

    def ready(self, frames: int) -> None:
        """The rows of the run's first `frames` frames are written (in segments posted before)."""
        _publish(self.ctl, READY, frames)
        self._rouse()

    def _rouse(self) -> None:
        """Wake the thread if it sleeps long (no frames came for a while); busy, it looks every TICK_US."""
        if self.ctl[SLEEP] > TICK_US:
            self._wake()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"\x01")
        except BlockingIOError:  # the pipe is full of wake-ups the thread has not read: it is awake
            pass

    @property
    def done(self) -> int:
        """Segments done: the thread reads no more of their rows."""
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

    def stop(self, frames: int, close: bool = False) -> None:
        """Write the run's first `frames` frames (all it has: `ready(frames)`), stop the thread and hand
        the file back to the writer, with the open chunk's records (as if the writer had written them
        itself); `close`: write that chunk first (when no message is to follow in it)."""
        self.ready(frames)
        _publish(self.ctl, STOP, 1 + int(close))
        self._wake()
        self._thread.join()
        os.close(self._wake_r)
        os.close(self._wake_w)
        self.check()
        self._drain()
        ctl = self.ctl
        nrec, recs = int(ctl[NREC]), self.recs
        index = (recs[0, :nrec].copy(), recs[1, :nrec].copy(), recs[2, :nrec] - CHUNK_HEAD)
        t_range = (int(ctl[T_LO]), int(ctl[T_HI]))
        records = self.out[CHUNK_HEAD : self._end]
        self.writer.take_back(int(ctl[POS]), self._chunks, int(ctl[MESSAGES]), t_range, records, index)


_TABLES = crc_tables()
_ZCRC = zlib_crc32_address()
