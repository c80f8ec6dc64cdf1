"""What the solver's side (`rerun_proc`) and the Rerun worker process (`rerun_worker`) share: the
messages on their socket pair, the arrays a batch carries and the cross-memory attach that reads them.

Messages are pickled tuples on a Unix SOCK_SEQPACKET socket pair; each names its run (a number the
solver's side gives, counting from 0 per worker) so replies find their run however late they come:

    solver -> worker   ("begin", run, targets, RunInfo)
                       ("frames", run, seq, n, kept, sections, arrays)  arrays: FIELDS' arrays, or
                                                                       each one's (address, bytes)
                       ("end", run, error or None)   ("quit",)
    worker -> solver   ("hello", may_read)  once, first: may it read the solver's memory?
                       ("free", run, seq)   a batch read: its frames may go
                       ("failed", run, text)   ("done", run, text or None): the recording closed
"""

from __future__ import annotations

import ctypes
import os
import pickle
import socket
import struct

import numpy as np

from solver import RunInfo
from solver.run.frames import SCALARS

#: The frames' arrays a batch carries (float64, C order), by Frame field name (`scalars`: the
#: numbers of solver.run.frames.SCALARS).
FIELDS = ("cable_xyz", "string_pivot_xyz", "string_end_xyz", "string_swing_deg", "scalars")
#: The columns of `scalars` that `RerunSink.log_batch` takes as its `nums`: time [s], step, slack,
#: tension [N], energy [J].
LOG_NUMBERS = [SCALARS.index(name) for name in ("t_s", "step", "slack", "tension_N", "energy_J")]
#: The longest message sent in one piece [bytes] (a receive buffer this size is allocated per call).
PIECE = 1 << 16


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
    """libc's process_vm_readv (Linux), or None where there is none (then every read is refused)."""
    f = getattr(ctypes.CDLL(None, use_errno=True), "process_vm_readv", None)
    if f is None:
        return None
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
    if _READV is None:
        raise OSError("process_vm_readv is not available here")
    got = _READV(pid, lv, len(local), rv, len(segments), 0) if total else 0
    if got != total:
        err = ctypes.get_errno()
        raise OSError(err, f"process_vm_readv read {got} of {total} bytes: {os.strerror(err)}")


_READV = _libc_readv()
