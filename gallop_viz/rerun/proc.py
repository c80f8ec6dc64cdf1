"""Rerun in a process of its own beside the solver: `RerunProcessSink` hands each batch of frames to
a worker process (`rerun_worker`), which logs them with `RerunSink` into its own recording stream.

Why: in the solver's process the Rerun SDK costs ~10 ms a run whatever its length (the blueprint,
the static entities, the end's flush and disconnect) and ~10 us a frame of Python and Arrow building
on the solver's thread (bench/RESULTS.md). Here that thread only posts, per batch, where the
frames' arrays are; the worker, on the other core, reads them straight from the solver's memory
(`process_vm_readv`, Linux's cross-memory attach, as MPI libraries use it between processes) and
does the rest. Where the kernel does not allow that read (the worker finds out once, at its start:
`hello`), the arrays' bytes go through the socket instead ("inline"). The recording holds the same
data as `RerunSink` writes in the solver's process: the same code logs it (tests/test_rerun_proc.py
reads both back).

    sink = RerunProcessSink(rrd="run.rrd")                  # and/or grpc="rerun+http://127.0.0.1:9876/proxy"
    for _ in run_to_sinks(info, sim.frames(), [sink]): ...
    sink.wait()                                             # the .rrd is complete

`end` returns once every frame is handed over, without waiting for the worker to log the last
batches and close the recording (the Rerun SDK's flush, disconnect and footer, ~3 ms a file): that
goes on beside the caller, who may already start the next run. `wait()` returns once the file is
complete (and raises the worker's failure, if any); `gallop run` waits before it names the file,
and the process's exit waits for every worker. The frames of a batch stay referenced here (by the
run's `RunHandle`, however long the sink lives) until the worker says it has read them (`free`;
IN_FLIGHT batches at most, BATCH_BYTES each).

The worker is started once a process (`start_worker()`, which the `gallop` command calls first,
`launch.py`, so the worker's imports - rerun, pyarrow, ~1.5 s - overlap the solver's set-up) and
serves one run after another (RUNS_PER_WORKER). The messages: `rerun_ipc`.
"""

from __future__ import annotations

import atexit
import os
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from gallop_viz.rerun.ipc import FIELDS, field_shapes, receive, send
from gallop_viz.sinks.base import Sink
from solver import Frame, RunInfo, RunStats
from solver.errors import GallopError
from solver.run.frames import FrameBlock, row_runs, stacked_fields

#: Batches handed over and not yet read by the worker, at most (a run's).
IN_FLIGHT = 16
#: At most this much frame data in a batch [bytes]: IN_FLIGHT batches held here stay under 64 MB on
#: long lines (a 100-span line's frame is ~0.24 MB).
BATCH_BYTES = 4 << 20
#: Runs a worker serves before a fresh one takes over: the Rerun SDK keeps each recording's threads
#: and ~1.8 MB after it is closed (rerun-io/rerun#2116), 4 threads a run here.
RUNS_PER_WORKER = 16


class WorkerError(GallopError):
    """The Rerun worker process failed or died."""


def batch_frames(info: RunInfo, batch: int) -> int:
    """Frames in a batch: `batch`, fewer where that would pass BATCH_BYTES (at least one)."""
    per_frame = 8 * sum(int(np.prod(shape)) for shape in field_shapes(info, 1).values())
    return max(1, min(batch, BATCH_BYTES // per_frame))


# -- the worker process -----------------------------------------------------------------------------
class RunHandle:
    """One run handed to a worker: the frames of its batches the worker has not read yet (kept alive
    here), and once the worker has closed its recording `done`, with its failure if any."""

    def __init__(self, number: int) -> None:
        self.number = number
        self.held: dict[int, list[FrameBlock]] = {}  # batch number -> the blocks holding its frames
        self.done = False
        self.failure: str | None = None

    def check(self) -> None:
        """Raise the failure the worker reported for this run, if any (WorkerError)."""
        if self.failure is not None:
            raise WorkerError(f"the Rerun worker: {self.failure}")


#: The worker's niceness: where its threads and the solver's share a core, the solver goes first (the
#: worker still has any core of its own to itself; a worker that falls IN_FLIGHT batches behind makes
#: the solver wait). On 2 cores it halved the disturbed runs (bench/RESULTS.md, session 8).
WORKER_NICE = 10
#: The worker's first lines, run before any import of gallop_viz (numba, numpy: ~0.35 s): it lowers
#: its priority (WORKER_NICE; the Rerun SDK's threads inherit it), tries to read the int64 VALUE at
#: PROBE in this process (`process_vm_readv`; GALLOP_RERUN_INLINE=1 acts as a refusal, for the tests
#: of the bytes path) and says whether it may (`hello`, within ~30 ms), then imports the rest
#: (`rerun_worker.main`).
_BOOT = """
import ctypes, os, pickle, socket, sys
fd, pid, probe, value, nice = map(int, sys.argv[1:6])
os.nice(nice)
class IoVec(ctypes.Structure):
    _fields_ = [("base", ctypes.c_void_p), ("len", ctypes.c_size_t)]
got = ctypes.c_int64(0)
local, remote = IoVec(ctypes.addressof(got), 8), IoVec(probe, 8)
readv = getattr(ctypes.CDLL(None, use_errno=True), "process_vm_readv", None)  # Linux only
may = readv is not None and not os.environ.get("GALLOP_RERUN_INLINE")
if may:
    readv.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_ulong, ctypes.c_void_p, ctypes.c_ulong, ctypes.c_ulong]
    readv.restype = ctypes.c_ssize_t
    may = readv(pid, ctypes.addressof(local), 1, ctypes.addressof(remote), 1, 0) == 8 and got.value == value
sock = socket.socket(fileno=fd)
sock.send(pickle.dumps(("hello", may)))
from gallop_viz.rerun.worker import main
main(sock, pid)
"""


class RerunWorker:
    """A worker process serving runs one after another (see the module's docstring)."""

    def __init__(self) -> None:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        root = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
        #: 8 bytes the worker reads at its start, to learn whether it may read this process's memory
        self._probe = np.array([secrets.randbits(63)], dtype=np.int64)
        argv = [theirs.fileno(), os.getpid(), self._probe.ctypes.data, int(self._probe[0]), WORKER_NICE]
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _BOOT, *map(str, argv)],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            env=env,
        )
        theirs.close()
        self.sock = ours
        self.busy = False  # a run is open (begun, not ended)
        self.runs = 0  # runs begun
        #: May the worker read this process's memory (its `hello`)? None until it has said.
        self.cma: bool | None = None
        self._handles: dict[int, RunHandle] = {}  # runs not done yet

    def open_run(self) -> RunHandle:
        handle = self._handles[self.runs] = RunHandle(self.runs)
        self.runs += 1
        self.busy = True
        return handle

    def post(self, message: tuple) -> None:
        try:
            send(self.sock, message)
        except OSError:
            raise self.died() from None

    def pump(self, wait: bool = False) -> None:
        """Take the worker's replies so far; `wait`: block until there is at least one."""
        while True:
            try:
                message = receive(self.sock, wait)
            except BlockingIOError:
                return
            except OSError:
                message = None
            if message is None:
                self._handles.clear()  # nothing will be read any more
                raise self.died()
            self._take(message)
            wait = False

    def may_read(self) -> bool:
        """The worker's `hello`: may it read this process's memory (waits for it the first time)?"""
        while self.cma is None:
            self.pump(wait=True)
        return self.cma

    def _take(self, message: tuple) -> None:
        kind = message[0]
        if kind == "hello":
            self.cma = bool(message[1])
            return
        handle = self._handles.get(message[1])
        if handle is None:
            return
        if kind == "free":
            handle.held.pop(message[2], None)
        elif kind == "failed":
            handle.failure = handle.failure or message[2]
        elif kind == "done":
            handle.failure = handle.failure or message[2]
            handle.done = True
            handle.held.clear()
            del self._handles[handle.number]

    def wait(self, handle: RunHandle) -> None:
        """Until the worker has closed `handle`'s recording (WorkerError if it died first)."""
        while not handle.done:
            self.pump(wait=True)

    def retire(self) -> None:
        """Ask the worker to quit once its work is done, without waiting (the exit waits)."""
        if self.proc.poll() is None:
            try:
                send(self.sock, ("quit",))
            except OSError:
                pass

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self, timeout: float = 10.0) -> None:
        """Ask the worker to quit once its work is done, and wait for it (killed after `timeout` s)."""
        self.retire()
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._handles.clear()
        self.sock.close()

    def died(self) -> WorkerError:
        try:  # its socket closes a moment before its exit status is there
            code = self.proc.wait(0.5)
        except subprocess.TimeoutExpired:
            code = None
        why = f"exit code {code}" if code is not None else "it closed its socket"
        return WorkerError(f"the Rerun worker process stopped ({why})")


_worker: RerunWorker | None = None
_spare: RerunWorker | None = None  # the next worker, started a run before it takes over
_started: list[RerunWorker] = []


def start_worker() -> RerunWorker:
    """The process's Rerun worker, started on first use, and again if it died, is busy with another
    run or has served RUNS_PER_WORKER runs (then the old one quits once its work is done, and the
    spare started during its last run takes over)."""
    global _worker, _spare
    w = _worker
    if w is None or not w.alive() or w.busy or w.runs >= RUNS_PER_WORKER:
        if w is not None and not w.busy:
            w.retire()
        if _spare is not None and _spare.alive():
            _worker, _spare = _spare, None
        else:
            _worker = RerunWorker()
            _started.append(_worker)
    for old in [w for w in _started if w is not _worker and w is not _spare]:  # the retired ones
        try:
            old.pump()  # their last replies: their runs' frames may go
        except (WorkerError, OSError):
            pass
        if not old._handles and not old.alive():  # through with everything: let it go
            old.close()
            _started.remove(old)
    return _worker


@atexit.register
def _stop_workers() -> None:
    """At exit: each worker finishes what it was handed (closing its files) and quits; one that never
    served a run (the command stopped on bad input) is stopped at once, mid-import."""
    for w in _started:
        if w.runs == 0 and w.alive():
            w.proc.terminate()
        w.close()


def _segments(runs: list, name: str) -> list[tuple[int, int]]:
    """(address, bytes) of the rows of field `name` in each run of block rows (`block_runs`)."""
    out = []
    for block, r0, n in runs:
        base, row = block.row_address(name)
        out.append((base + r0 * row, n * row))
    return out


def _readable(block) -> bool:
    """Are the block's FIELDS float64 in C order (rows read as byte ranges)?"""
    return all(block.row_address(name) is not None for name in FIELDS)


def _arrays(items: list) -> list[np.ndarray]:
    """The FIELDS' arrays of a batch of frames or (block, row)s, stacked (C order, float64)."""
    frames = [Frame.of_row(*x) if isinstance(x, tuple) else x for x in items]
    return [np.ascontiguousarray(a, dtype=np.float64) for a in stacked_fields(frames, FIELDS)]


class RerunProcessSink(Sink):
    """`RerunSink` in the worker process, into a .rrd file (`rrd`) and/or a viewer's gRPC server
    (`grpc`, a `rerun+http://...` URL). `every` and `max_latency_s` as `RerunSink`'s; `batch`: frames
    handed over at once (64 and 256 measured no faster than 128, and the worker's memory grows with
    the number of chunks: bench/RESULTS.md, session 7). `end` returns once every frame is handed
    over; `wait()` once the worker has closed the recording (see the module's docstring)."""

    def __init__(
        self,
        rrd: str | Path | None = None,
        grpc: str | None = None,
        every: int = 1,
        batch: int = 128,
        max_latency_s: float = 0.1,
        worker: RerunWorker | None = None,
        announce: bool = False,
    ) -> None:
        if every < 1:
            raise ValueError("every must be >= 1")
        if rrd is None and grpc is None:
            raise ValueError("RerunProcessSink needs rrd= or grpc=")
        self.rrd = None if rrd is None else Path(rrd)
        self.targets = [("file", str(rrd))] * (rrd is not None) + [("grpc", grpc)] * (grpc is not None)
        self.announce = announce  # `wait` prints the .rrd's path, frames and size once it is closed
        self.every, self.batch, self.max_latency_s = every, batch, max_latency_s
        self.worker = worker
        self.logged = 0  # frames handed over to be logged
        self._pending: list[Frame | tuple[FrameBlock, int]] = []  # frames, or FrameBlock frames' rows
        self._seen = 0  # frames handed over before _pending[0]
        self._since = 0.0
        self._sent = 0
        self._cap = batch
        self._run: RunHandle | None = None
        self._open = False
        self._n_sec = 0
        self._whole = False  # frames kept whole (not FrameBlock rows): their batches go as bytes

    def begin(self, info: RunInfo) -> None:
        global _spare
        w = self.worker = self.worker if self.worker is not None else start_worker()
        if not w.alive():
            raise w.died()
        if w is _worker and w.runs == RUNS_PER_WORKER - 1 and _spare is None:
            _spare = RerunWorker()  # its imports (~1.5 s) during this run, the worker's last
            _started.append(_spare)
        self.info = info
        self._n_sec = len(info.sections)
        self._cap = batch_frames(info, self.batch)
        self._run = w.open_run()
        self._open = True
        w.post(("begin", self._run.number, self.targets, info))

    def write(self, frame: Frame) -> None:
        # a FrameBlock's row is kept as (block, row), and the frame goes at once (as in a run without
        # sinks: Python frees it while its memory is still in cache); other frames are kept whole
        pending = self._pending
        row = frame.block_row
        if row is None or self._n_sec:
            row, self._whole = frame, True
        pending.append(row)
        n = len(pending)
        if n == 1:
            self._since = time.monotonic()
        elif n >= self._cap or time.monotonic() - self._since >= self.max_latency_s:
            self._send()

    def _send(self, last: bool = False) -> None:
        """Hand the frames up to the newest kept one over (every `every`-th of the run; those after it
        wait: the trails see every frame, in order); `last`: up to the last frame, kept too."""
        pending, seen, every = self._pending, self._seen, self.every
        n = len(pending)
        upto = n if last else n - (seen + n - 1) % every  # just after the newest kept frame
        if upto <= 0:
            return
        items, self._pending = pending[:upto], pending[upto:]  # frames or their (block, row)
        kept = None  # all of them
        if every > 1:
            kept = list(range(-seen % every, upto, every))
            if last and (not kept or kept[-1] != upto - 1):
                kept.append(upto - 1)  # the last frame is always logged
        self._seen = seen + upto
        sections = np.array([f.section_tension_N for f in items], dtype=float) if self._n_sec else None
        w, run = self.worker, self._run
        self._room()
        seq, self._sent = self._sent, self._sent + 1
        runs = row_runs(items) if w.may_read() and not self._whole else []
        if runs and all(_readable(block) for block, _, _ in runs):
            # the worker reads the block rows where they are: the blocks stay here until it has
            run.held[seq] = [block for block, _, _ in runs]
            w.post(("frames", run.number, seq, upto, kept, sections, [_segments(runs, name) for name in FIELDS]))
        else:  # frames not in blocks, or a worker that may not read our memory: the bytes
            w.post(("frames", run.number, seq, upto, kept, sections, _arrays(items)))
        self.logged += upto if kept is None else len(kept)

    def _room(self) -> None:
        """Once half of IN_FLIGHT batches are unread, take the worker's replies so far (waiting while
        all IN_FLIGHT are): fewer calls than a look per batch. A failure it reported stops the run."""
        run, w = self._run, self.worker
        if len(run.held) >= IN_FLIGHT // 2:
            w.pump()
            while len(run.held) >= IN_FLIGHT:
                w.pump(wait=True)
        run.check()

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        """Hand the last frames over and tell the worker the run is over; the worker then logs what
        it still has and closes the recording while the caller goes on (`wait` waits for that). A
        failure the worker reported already is raised here (WorkerError)."""
        if not self._open:
            return
        self._open = False
        w, run = self.worker, self._run
        try:
            try:
                self._send(last=True)
            finally:
                w.post(("end", run.number, None if error is None else repr(error)))
        finally:
            w.busy = False
        run.check()

    def wait(self) -> None:
        """Return once the worker has closed the recording (the .rrd complete); WorkerError if it
        failed or died. With `announce`, names the file then."""
        run = self._run
        if run is None or run.done and run.failure is None and not self.announce:
            return
        self.worker.wait(run)
        run.check()
        if self.announce and self.rrd is not None:
            self.announce = False
            print(f"rrd          {self.rrd} ({self.logged} frames, {self.rrd.stat().st_size / 1e6:.2f} MB)")
