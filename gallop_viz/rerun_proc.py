"""Rerun in a process of its own beside the solver: `RerunProcessSink` hands each batch of frames to
a worker process (`rerun_worker`), which logs them with `RerunSink` into its own recording stream.

Why: in the solver's process the Rerun SDK costs ~10 ms a run whatever its length (the blueprint,
the static entities, the end's flush and disconnect) and ~10 us a frame of Python and Arrow building
on the solver's thread (bench/RESULTS.md). Here that thread only posts, per batch, where the
frames' arrays are; the worker, on the other core, reads them straight from the solver's memory
(`process_vm_readv`, Linux's cross-memory attach, as MPI libraries use it between processes) and
does the rest. Where the kernel does not allow that read, the arrays' bytes go through the socket
instead ("inline"). The recording holds the same data as `RerunSink` writes in the solver's process:
the same code logs it (tests/test_rerun_proc.py reads both back).

    sink = RerunProcessSink(rrd="run.rrd")                  # and/or grpc="rerun+http://127.0.0.1:9876/proxy"

The worker is started once a process (`start_worker()`, which the `gallop` command calls first,
`launch.py`, so the worker's imports - rerun, pyarrow, ~1.5 s - overlap the solver's set-up) and
serves one run after another (RUNS_PER_WORKER). Messages are pickles on a Unix SOCK_SEQPACKET
socket pair. The frames of a batch stay referenced here until the worker says it has read them
(`free`; IN_FLIGHT batches at most, BATCH_BYTES each). `end` returns once the worker has closed the
recording: the .rrd file is complete.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import pickle
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from solver import Frame, RunInfo, RunStats
from solver.errors import GallopError
from solver.frames import SCALARS, block_runs, stacked_fields

from .sinks import Sink

#: The frames' arrays a batch carries (float64, C order), by Frame field name (`scalars`: the
#: numbers of solver.frames.SCALARS).
FIELDS = ("cable_xyz", "string_pivot_xyz", "string_end_xyz", "string_swing_deg", "scalars")
#: The columns of `scalars` that `RerunSink.log_batch` takes as its `nums`: time [s], step, slack,
#: tension [N], energy [J].
LOG_NUMBERS = [SCALARS.index(name) for name in ("t_s", "step", "slack", "tension_N", "energy_J")]
#: Batches handed over and not yet read by the worker, at most.
IN_FLIGHT = 16
#: At most this much frame data in a batch [bytes]: IN_FLIGHT batches held here stay under 64 MB on
#: long lines (a 100-span line's frame is ~0.24 MB).
BATCH_BYTES = 4 << 20
#: Runs a worker serves before a fresh one takes over: the Rerun SDK keeps each recording's threads
#: and ~1.8 MB after it is closed (rerun-io/rerun#2116), 4 threads a run here.
RUNS_PER_WORKER = 16
#: The longest message sent in one piece [bytes] (a receive buffer this size is allocated per call).
PIECE = 1 << 16


class WorkerError(GallopError):
    """The Rerun worker process failed or died."""


def batch_frames(info: RunInfo, batch: int) -> int:
    """Frames in a batch: `batch`, fewer where that would pass BATCH_BYTES (at least one)."""
    per_frame = 8 * sum(int(np.prod(shape)) for shape in field_shapes(info, 1).values())
    return max(1, min(batch, BATCH_BYTES // per_frame))


def field_shapes(info: RunInfo, n: int) -> dict[str, tuple[int, ...]]:
    """The shapes of a batch of n frames' arrays (FIELDS)."""
    k = len(info.geometry.string_towers) if info.n_spans > 1 else 0
    return {
        "cable_xyz": (n, info.n_spans, info.cells_per_span + 1, 3),
        "string_pivot_xyz": (n, k, 3),
        "string_end_xyz": (n, k, 3),
        "string_swing_deg": (n, k),
        "scalars": (n, len(SCALARS)),
    }


# -- messages -------------------------------------------------------------------------------------
def send(sock: socket.socket, message: tuple) -> None:
    """A pickled message; one longer than PIECE goes as a header with its length, then pieces (a
    pickle never starts with a zero byte)."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    if len(data) <= PIECE:
        sock.send(data)
        return
    sock.send(b"\0" + struct.pack("<Q", len(data)))
    for at in range(0, len(data), PIECE):
        sock.send(data[at : at + PIECE])


def receive(sock: socket.socket, wait: bool = True) -> tuple | None:
    """One message; None once the other end is gone. `wait` False: BlockingIOError if there is none."""
    data = sock.recv(PIECE, 0 if wait else socket.MSG_DONTWAIT)
    if not data:
        return None
    if data[0] == 0:  # a long message: its pieces follow
        (size,) = struct.unpack("<Q", data[1:9])
        parts, got = [], 0
        while got < size:
            part = sock.recv(PIECE)
            if not part:
                return None
            parts.append(part)
            got += len(part)
        data = b"".join(parts)
    return pickle.loads(data)


# -- cross-memory attach ----------------------------------------------------------------------------
class _IoVec(ctypes.Structure):
    _fields_ = [("base", ctypes.c_void_p), ("len", ctypes.c_size_t)]


def _libc_readv():
    libc = ctypes.CDLL(None, use_errno=True)
    f = libc.process_vm_readv
    f.argtypes = [ctypes.c_int, ctypes.POINTER(_IoVec), ctypes.c_ulong, ctypes.POINTER(_IoVec), ctypes.c_ulong]
    f.argtypes += [ctypes.c_ulong]
    f.restype = ctypes.c_ssize_t
    return f


def read_remote(pid: int, remote: list[list[tuple[int, int]]], local: list[np.ndarray]) -> None:
    """Fill each array of `local` from its list of (address, bytes) segments in process `pid`, in
    order (one `process_vm_readv`). OSError naming the errno if the kernel refuses or reads short."""
    segments = [seg for segs in remote for seg in segs]
    lv, rv = (_IoVec * max(1, len(local)))(), (_IoVec * max(1, len(segments)))()
    for j, out in enumerate(local):
        lv[j].base, lv[j].len = out.ctypes.data, out.nbytes
    total = 0
    for j, (addr, size) in enumerate(segments):
        rv[j].base, rv[j].len = addr, size
        total += size
    if total != sum(out.nbytes for out in local):
        raise ValueError(f"{total} bytes to read into {sum(out.nbytes for out in local)}")
    got = _READV(pid, lv, len(local), rv, len(segments), 0) if total else 0
    if got != total:
        err = ctypes.get_errno()
        raise OSError(err, f"process_vm_readv read {got} of {total} bytes: {os.strerror(err)}")


_READV = _libc_readv()


# -- the worker process -----------------------------------------------------------------------------
class RerunWorker:
    """A worker process serving runs one after another (see the module's docstring)."""

    def __init__(self) -> None:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        root = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gallop_viz.rerun_worker", str(theirs.fileno()), str(os.getpid())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            env=env,
        )
        theirs.close()
        self.sock = ours
        self.busy = False  # a run is open
        self.runs = 0  # runs served
        #: The worker reads the frames from this process's memory; False once it found it may not
        #: (it then asks for each batch's bytes: `resend`).
        self.cma = True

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
        self.sock.close()

    def died(self) -> WorkerError:
        code = self.proc.poll()
        why = f"exit code {code}" if code is not None else "it closed its socket"
        return WorkerError(f"the Rerun worker process stopped ({why})")


_worker: RerunWorker | None = None
_started: list[RerunWorker] = []


def start_worker() -> RerunWorker:
    """The process's Rerun worker, started on first use, and again if it died, is busy with another
    run or has served RUNS_PER_WORKER runs (then the old one quits once idle)."""
    global _worker
    w = _worker
    if w is None or not w.alive() or w.busy or w.runs >= RUNS_PER_WORKER:
        if w is not None and not w.busy:
            w.retire()
        _worker = RerunWorker()
        _started.append(_worker)
    return _worker


@atexit.register
def _stop_workers() -> None:
    """At exit: each worker finishes what it was handed (closing its file) and quits; one that never
    served a run (the command stopped on bad input) is stopped at once, mid-import."""
    for w in _started:
        if w.runs == 0 and not w.busy and w.alive():
            w.proc.terminate()
        w.close()


def _segments(runs: list, name: str) -> list[tuple[int, int]]:
    """(address, bytes) of the rows of field `name` in each run of block rows (`block_runs`)."""
    out = []
    for block, r0, n in runs:
        a = getattr(block, name)
        row = a.strides[0]
        out.append((a.__array_interface__["data"][0] + r0 * row, n * row))
    return out


def _readable(block) -> bool:
    """Are the block's FIELDS float64 in C order (rows read as byte ranges)?"""
    return all((a := getattr(block, name)).dtype == np.float64 and a.flags.c_contiguous for name in FIELDS)


def _arrays(frames: list[Frame]) -> list[np.ndarray]:
    return [np.ascontiguousarray(a, dtype=np.float64) for a in stacked_fields(frames, FIELDS)]


class RerunProcessSink(Sink):
    """`RerunSink` in the worker process, into a .rrd file (`rrd`) and/or a viewer's gRPC server
    (`grpc`, a `rerun+http://...` URL). `every` and `max_latency_s` as `RerunSink`'s; `batch`: frames
    handed over at once (128: the end waits for the last one; 64 and 256 measured no faster, and the
    worker's memory grows with the number of chunks: bench/RESULTS.md, session 7)."""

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
        self.announce = announce  # print the .rrd's path, frames and size once it is closed
        self.every, self.batch, self.max_latency_s = every, batch, max_latency_s
        self.worker = worker
        self.logged = 0  # frames handed over to be logged
        self._pending: list[Frame] = []
        self._seen = 0  # frames handed over before _pending[0]
        self._since = 0.0
        self._held: dict[int, tuple] = {}  # batch number -> (kept, sections, frames), until the worker has read them
        self._sent = 0
        self._cap = batch
        self._open = False

    def begin(self, info: RunInfo) -> None:
        w = self.worker = self.worker if self.worker is not None else start_worker()
        if not w.alive():
            raise w.died()
        self.info = info
        self._n_sec = len(info.sections)
        self._cap = batch_frames(info, self.batch)
        self._post(("begin", self.targets, info))
        w.busy = self._open = True

    def write(self, frame: Frame) -> None:
        pending = self._pending
        pending.append(frame)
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
        frames, self._pending = pending[:upto], pending[upto:]
        kept = None  # all of them
        if every > 1:
            kept = list(range(-seen % every, upto, every))
            if last and (not kept or kept[-1] != upto - 1):
                kept.append(upto - 1)  # the last frame is always logged
        self._seen = seen + upto
        sections = np.array([f.section_tension_N for f in frames], dtype=float) if self._n_sec else None
        self._room()
        seq, self._sent = self._sent, self._sent + 1
        runs = block_runs(frames) if self.worker.cma else []
        if runs and all(_readable(block) for block, _, _ in runs):
            # the worker reads the block rows where they are: keep the frames until it has
            self._held[seq] = (kept, sections, frames)
            self._post(("frames", seq, upto, kept, sections, [_segments(runs, name) for name in FIELDS]))
        else:  # frames not in blocks, or a worker that may not read our memory: the bytes
            self._post(("frames", seq, upto, kept, sections, _arrays(frames)))
        self.logged += upto if kept is None else len(kept)

    def _post(self, message: tuple) -> None:
        try:
            send(self.worker.sock, message)
        except OSError:
            raise self.worker.died() from None

    def _get(self, wait: bool = True) -> tuple:
        """The worker's next reply (BlockingIOError if `wait` is False and there is none)."""
        try:
            message = receive(self.worker.sock, wait)
        except BlockingIOError:
            raise
        except OSError:
            message = None
        if message is None:
            raise self.worker.died()
        return message

    def _room(self) -> None:
        """Once half of IN_FLIGHT batches are unread, read the worker's replies so far (waiting for
        one while all IN_FLIGHT are): fewer calls than a look per batch."""
        while len(self._held) >= IN_FLIGHT // 2:
            try:
                message = self._get(wait=len(self._held) >= IN_FLIGHT)
            except BlockingIOError:
                return
            self._reply(message)

    def _reply(self, message: tuple) -> None:
        if message[0] == "free":
            self._held.pop(message[1], None)
        elif message[0] == "resend" and message[1] in self._held:
            # the worker may not read our memory: the bytes of every batch it has not read, in order
            # (it answers `resend` to the others too; those are done already)
            self.worker.cma = False
            for seq, (kept, sections, frames) in sorted(self._held.items()):
                self._post(("frames", seq, len(frames), kept, sections, _arrays(frames)))
            self._held.clear()
        elif message[0] == "failed":
            raise WorkerError(f"the Rerun worker: {message[1]}")

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        """Hand the last frames over and wait until the worker has closed the recording; a failure
        the worker reported is raised once it has (WorkerError)."""
        if not self._open:
            return
        self._open = False
        w, failure = self.worker, None
        try:
            try:
                self._send(last=True)
                while self._held:  # every batch read (or its bytes resent) before the end
                    self._reply(self._get())
            except WorkerError as exc:
                if not w.alive():
                    raise
                failure, self._held = exc, {}  # the worker drops the rest; it still closes the file
            self._post(("end", None if error is None else repr(error)))
            while True:
                message = self._get()
                if message[0] == "done":
                    break
                if message[0] == "failed":
                    failure = failure or WorkerError(f"the Rerun worker: {message[1]}")
                else:
                    self._reply(message)
            if failure is None and message[1]:
                failure = WorkerError(f"the Rerun worker: {message[1]}")
            if failure is not None:
                raise failure
            if self.announce and self.rrd is not None:
                print(f"rrd          {self.rrd} ({self.logged} frames, {self.rrd.stat().st_size / 1e6:.2f} MB)")
        finally:
            w.busy = False
            w.runs += 1
            self._held.clear()
            if w is _worker and w.runs >= RUNS_PER_WORKER:
                start_worker()  # the next worker imports now, not in the next run
