"""CRC-32 of MCAP chunks for the compiled chunk thread (`mcap_thread`): zlib's own `crc32`, called
from compiled code through its address (an LLVM intrinsic: ~3.7 GB/s here, 1.2 us a thesis frame),
or, where libz cannot be loaded, a compiled slicing-by-8 CRC (~1.7 GB/s). Both give `zlib.crc32`
(tests/test_mcap_thread.py)."""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


@intrinsic
def _call_crc(typingctx, fn, crc, address, n):
    """zlib's `uLong crc32(uLong crc, const Bytef *buf, uInt len)` at address fn, called."""
    if not all(isinstance(a, types.Integer) for a in (fn, crc, address, n)):
        return None

    def codegen(context, builder, signature, args):
        i8p, i32, i64 = ir.IntType(8).as_pointer(), ir.IntType(32), ir.IntType(64)
        f = builder.inttoptr(args[0], ir.FunctionType(i64, [i64, i8p, i32]).as_pointer())
        buf = builder.inttoptr(args[2], i8p)
        return builder.call(f, [args[1], buf, builder.trunc(args[3], i32)])

    return types.uint64(types.int64, types.uint64, types.int64, types.int64), codegen


def zlib_crc32_address() -> int:
    """The address of libz's crc32 (0 where libz cannot be loaded)."""
    try:
        lib = ctypes.CDLL(ctypes.util.find_library("z") or "libz.so.1")
        return ctypes.cast(lib.crc32, ctypes.c_void_p).value or 0
    except (OSError, AttributeError):
        return 0


@njit(cache=True, nogil=True)
def chunk_crc(data, zcrc, t):  # pragma: no cover - compiled
    """zlib.crc32(data) of uint8 data: by libz's crc32 at address zcrc (`zlib_crc32_address`), a GB at
    a time, or by `crc32` (t: `crc_tables()`) where zcrc is 0."""
    if zcrc == 0:
        return crc32(data, t)
    c = np.uint64(0)
    base, n, i = data.ctypes.data, data.shape[0], 0
    while i < n:
        step = min(n - i, 1 << 30)
        c = _call_crc(zcrc, c, base + i, step)
        i += step
    return np.uint32(c)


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
