"""Forced ADER-3 runs a block of frames in one compiled call: the steps and the frames between them.

`advance_frames` is, frame after frame, what `compiled_loop.frames` does in Python between two of its
yields for a forced ader3 run with the sources in the predictor: `ader3_source_nb.advance` over the
frame's steps, `ader_nb.nodes` of the final coefficients (the span-end v of the boundary rate as
`Ader.nodes` sets it) and `frame_nb.frame_arrays` into the frame's row of a `FrameBlock`. The same
functions on the same numbers, so the frames and statistics are bit for bit those of the per-frame
loop (tests/test_frame_blocks.py); what goes is the Python between frames (~40 us a frame here: two
calls of 20-odd arguments, allocations, the node values), which was a third of a sweep case's time.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.run.frame_nb import frame_arrays
from solver.schemes.ader3_source_nb import advance
from solver.schemes.ader_nb import nodes
from solver.schemes.upwind_nb import OK


@njit(cache=True)
def advance_frames(v, w, cv, cw, C, T, n0, ks, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, ft, N, aero, prm, acc,
                   pR, pL, fhead, ftail, units, cable, ends, swing, pull, scal,
                   Ts, firsts):  # fmt: skip  # pragma: no cover
    """Frames after ks[0], ks[0] + ks[1], ... steps from step n0 (state v, w; T the tension at n0):
    per frame f the steps by `ader3_source_nb.advance` (acc = [work, loss] accumulated), then the frame
    into cable[f], ends[f], swing[f], pull[f] [N] and its numbers into scal[f] (`frames.SCALARS`), all
    at the frame's step. Ts gets the tension of every step (the steps of frame f after those of the
    frames before it), firsts[f, k] the index within frame f's steps of the first step with support
    k + 1 pulling upwards (-1: none). fhead, ftail, units: the constant arguments of
    `frame_nb.frame_arrays` (`Simulation._frame_constants`). Returns (frames done, status,
    steps done in the frame that stopped): a stop (UNSTABLE, NONFINITE) leaves the state as
    `ader3_source_nb.advance` does and the frames before it built; cv, cw the coefficients of the final
    state when status is OK."""
    Nf, forced, ds_f, sigma, lengths, s, L, xs, ys, a, tower_x, frate, mu = fhead
    Y0, Z0, fz0, fy0 = ftail
    rows, nc = v.shape
    vn = np.empty((rows, nc + 1))
    wn = np.empty((rows, nc + 1))
    fl = np.empty(max(n_pull - 1, 0), dtype=np.int64)
    n = n0
    o = 0
    for f in range(ks.size):
        k = ks[f]
        fl[:] = -1
        done, status = advance(v, w, cv, cw, C, T, n, k, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, ft, N, aero,
                               prm, Ts[o:], fl, acc)  # fmt: skip
        firsts[f, :] = fl
        if status != OK:
            return f, status, done
        o += k
        n += k
        T = Ts[o - 1]
        t_scheme = (n - 1) * dt + dt  # Ader.t_star after the steps, as advance_forced sets it
        nodes(cv, pR, pL, vn)
        nodes(cw, pR, pL, wn)
        for i in range(rows):
            vb = rate[i] * t_scheme
            vn[i, 0] = vb
            vn[i, nc] = vb
        t_star = n * dt
        frame_arrays(vn, wn, Nf, forced, ds_f, T, sigma, lengths, s, L, xs, ys, a, tower_x, frate, mu, t_star, acc[0],
                     Y0, Z0, fz0, fy0, cable[f], ends[f], swing[f], pull[f], scal[f], n, acc[1], units)  # fmt: skip
    return ks.size, OK, 0
