"""The Rerun worker process of `rerun_proc`: `python -m gallop_viz.rerun_worker FD PID`, FD its end of
the socket pair, PID the solver's process.

Serves runs one after another until told to quit or the socket closes. Per run: `begin` (targets,
RunInfo) opens a `rr.RecordingStream` on the targets and a `RerunSink` on it; `frames` reads a
batch's arrays from the solver's memory (`process_vm_readv`), answers `free` (the solver may drop
them; `resend` instead if the kernel refuses the read: the bytes then come in a message) and logs
the batch (`RerunSink.log_batch`); `end` closes the recording and answers `done`. A failure is
reported once (`failed`), the run's later batches are dropped, and `end` still answers, with the
error.
"""

from __future__ import annotations

import os
import socket
import sys
import traceback
import uuid

import numpy as np

from .rerun_proc import LOG_NUMBERS, field_shapes, read_remote, receive, send


class _Run:
    def __init__(self, pid: int, targets, info) -> None:
        import rerun as rr

        from .rerun_sink import RerunSink

        self.pid, self.info = pid, info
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
            global _cma
            try:
                if not _cma:
                    raise PermissionError("forced inline")
                read_remote(self.pid, where, arrays)
            except OSError:  # not allowed here (ptrace rules, seccomp): ask for the bytes
                _cma = False
                send(sock, ("resend", seq))
                return
            send(sock, ("free", seq))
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


#: May this process read the solver's memory? False after a refusal (ptrace rules, seccomp), or
#: from the start with GALLOP_RERUN_INLINE=1 (tests of the fallback).
_cma = not os.environ.get("GALLOP_RERUN_INLINE")


class _Failed:
    """A run whose begin failed: drops its frames, ends with the error."""

    def __init__(self, error: str) -> None:
        self.error = error

    def frames(self, sock: socket.socket, seq: int, n: int, kept, sections, arrays) -> None:
        if isinstance(arrays[0], list):
            send(sock, ("free", seq))  # (a refused read is not retried: the bytes are not needed)

    def end(self, error: str | None) -> None:
        pass


def serve(sock: socket.socket, pid: int) -> None:
    run: _Run | _Failed | None = None
    while True:
        message = receive(sock)
        if message is None or message[0] == "quit":  # a run still open is closed with what it has
            if run is not None:
                try:
                    run.end("the solver's process went away" if message is None else "the solver's process quit")
                except Exception as exc:  # nobody is left to tell but stderr
                    sys.stderr.write(f"gallop: rerun worker: closing the recording failed: {exc}\n")
            return
        kind = message[0]
        try:
            if kind == "begin":
                run = None
                run = _Run(pid, *message[1:])
            elif kind == "frames" and run is not None:
                run.frames(sock, *message[1:])
            elif kind == "end":
                failed = run.error if run is not None else "no run was begun"
                if run is not None:
                    done, run = run, None
                    done.end(message[1])
                send(sock, ("done", failed))
        except Exception as exc:  # report once; the run's later batches are dropped, `end` answers
            text = f"{type(exc).__name__}: {exc}"
            if os.environ.get("GALLOP_RERUN_DEBUG"):  # the solver's side shows `text` as one line
                traceback.print_exc(file=sys.stderr)
            if kind == "end":
                send(sock, ("done", text))
            elif run is None:
                run = _Failed(text)
                send(sock, ("failed", text))
            elif run.error is None:
                run.error = text
                send(sock, ("failed", text))


def main() -> None:
    fd, pid = map(int, sys.argv[1:3])
    from . import rerun_sink  # noqa: F401 - the imports (~1 s) before the first run, not in it

    serve(socket.socket(fileno=fd), pid)


if __name__ == "__main__":
    main()
