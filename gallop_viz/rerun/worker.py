"""The Rerun worker process of `rerun_proc`, started as `python -c rerun_proc._BOOT FD PID PROBE VALUE NICE`
(FD its end of the socket pair, PID the solver's process, PROBE the address there of an int64 holding
VALUE, NICE its niceness): the boot lines say whether it may read the solver's memory (`hello`), then `main` imports
Rerun and serves runs one after another until told to quit or the socket closes.

Per run: `begin` (targets, RunInfo) opens a `rr.RecordingStream` on the targets and a `RerunSink` on
it; `frames` reads a batch's arrays from the solver's memory, answers `free` (the solver may drop
them) and logs the batch (`RerunSink.log_batch`); `end` closes the recording and answers `done`. A
failure is reported once (`failed`), the run's later batches are dropped, and `end` still answers,
with the error. The messages: `rerun_ipc`.
"""

from __future__ import annotations

import os
import socket
import sys
import traceback
import uuid

import numpy as np

from gallop_viz.rerun.ipc import LOG_NUMBERS, field_shapes, read_remote, receive, send


class _Run:
    def __init__(self, pid: int, number: int, targets, info) -> None:
        import rerun as rr

        from gallop_viz.rerun.sink import RerunSink

        self.pid, self.number, self.info = pid, number, info
        self.rec = rr.RecordingStream("gallop", recording_id=str(uuid.uuid4()))
        self.rec.set_sinks(*[rr.FileSink(where) if kind == "file" else rr.GrpcSink(where) for kind, where in targets])
        self.sink = RerunSink(self.rec)
        self.sink.begin(info)
        self.error: str | None = None

    def frames(self, sock: socket.socket, seq: int, n: int, kept, sections, arrays) -> None:
        """A batch of n frames: `kept` the indices of those to log (None: all), `sections` (n, sections)
        each one's section tensions [N] (None on a line of one section), `arrays` the FIELDS' arrays
        or, for each, its (address, bytes) segments in the solver's process."""
        if isinstance(arrays[0], list):  # each array's (address, bytes) segments in the solver's process
            where = arrays
            arrays = [np.empty(shape) for shape in field_shapes(self.info, n).values()]
            try:
                read_remote(self.pid, where, arrays)
            finally:
                send(sock, ("free", self.number, seq))  # (a failed read is not retried: the run fails)
        if self.error is not None:
            return
        cable, pivots, ends, swing, scalars = arrays
        kept = np.arange(n) if kept is None else np.asarray(kept, dtype=np.int64)
        if not len(kept):
            return
        strings = (pivots[kept], ends[kept], swing[kept]) if pivots.shape[1] else None
        if sections is not None:
            sections = np.ascontiguousarray(sections[kept].T)
        self.sink.log_batch(cable, kept, scalars[np.ix_(kept, LOG_NUMBERS)], strings, sections)

    def end(self, error: str | None) -> None:
        self.sink.end(None, RuntimeError(error) if error else None)


class _Failed:
    """A run whose begin failed: its frames are dropped (`serve`), it ends with the error."""

    def __init__(self, number: int, error: str) -> None:
        self.number, self.error = number, error

    def end(self, error: str | None) -> None:
        pass


def _close(run, why: str) -> None:
    """Close a run the solver's side will not end (it went away, quit, or began another)."""
    try:
        run.end(why)
    except Exception as exc:  # nobody is left to tell but stderr
        sys.stderr.write(f"gallop: rerun worker: closing the recording failed: {exc}\n")


def serve(sock: socket.socket, pid: int) -> None:
    run: _Run | _Failed | None = None
    while True:
        message = receive(sock)
        if message is None or message[0] == "quit":  # a run still open is closed with what it has
            if run is not None:
                _close(run, "the solver's process went away" if message is None else "the solver's process quit")
            return
        kind, number = message[0], message[1]
        try:
            if kind == "begin":
                if run is not None:
                    _close(run, "the solver's side began another run")
                run = None
                run = _Run(pid, number, *message[2:])
            elif kind == "frames" and isinstance(run, _Run) and run.number == number:
                run.frames(sock, *message[2:])
            elif kind == "frames" and isinstance(message[6][0], list):  # not logged (no such run, or
                send(sock, ("free", number, message[2]))  # its begin failed): the rows may go
            elif kind == "end":
                failed = "no run was begun"
                if run is not None and run.number == number:
                    done, run = run, None
                    failed = done.error
                    done.end(message[2])
                send(sock, ("done", number, failed))
        except Exception as exc:  # report once; the run's later batches are dropped, `end` answers
            text = f"{type(exc).__name__}: {exc}"
            if os.environ.get("GALLOP_RERUN_DEBUG"):  # the solver's side shows `text` as one line
                traceback.print_exc(file=sys.stderr)
            if kind == "end":
                send(sock, ("done", number, text))
            elif run is None:
                run = _Failed(number, text)
                send(sock, ("failed", number, text))
            elif run.error is None:
                run.error = text
                send(sock, ("failed", number, text))


def main(sock: socket.socket, pid: int) -> None:
    """After `rerun_proc._BOOT` has said `hello`: the imports (~1 s) before the first run, then serve."""
    from gallop_viz.rerun import sink as rerun_sink  # noqa: F401

    serve(sock, pid)
