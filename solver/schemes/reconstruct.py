"""Polynomial reconstruction from cell averages (thesis section 4.3.2, eq 4.35).

For cell i the polynomial p_i of degree m - 1 has the cell averages of the m cells of its stencil
S_r(i) = {I_{i-r}, ..., I_i, ..., I_{i+m-r-1}} (eq 4.35; r is the left shift). Polynomials are
stored as monomial coefficients in the local coordinate x = (s - s_i) / ds, x in [-1/2, 1/2]:
p_i(s) = sum_d a[..., i, d] x^d. Arrays of cell averages have the cells on the last axis.

- Fixed stencil: r is the same for every cell.
- ENO (Harten, Engquist, Osher, Chakravarthy 1987; thesis section 4.3.2): the stencil grows one
  cell at a time, to the side whose undivided difference of the averages is smaller in magnitude
  (the undivided differences of the averages are those of the primitive, one order up).
- Bounded grids (a span, s in [0, 1]): a stencil that would leave the grid is shifted inside it, so
  every cell keeps degree m - 1 (one-sided stencils at the span ends).
- Periodic grids (the thesis's linear test): indices wrap.
"""

from __future__ import annotations

from functools import cache

import numpy as np


@cache
def stencil_matrices(m: int) -> np.ndarray:
    """C[r, d, o]: coefficient a_d = sum_o C[r, d, o] ubar_{i - r + o} of the degree m-1 polynomial
    whose averages over cells i - r + o (o = 0..m-1) are ubar. Exact for polynomials of degree < m."""
    out = np.empty((m, m, m))
    d = np.arange(m)
    for r in range(m):
        off = np.arange(m) - r  # cell offsets relative to cell i
        # average of x^d over [o - 1/2, o + 1/2]
        V = ((off[:, None] + 0.5) ** (d + 1) - (off[:, None] - 0.5) ** (d + 1)) / (d + 1)
        out[r] = np.linalg.inv(V)
    return out


def fixed_starts(n_cells: int, m: int, r: int, periodic: bool) -> np.ndarray:
    """First cell of each cell's stencil (may be negative on a periodic grid)."""
    i = np.arange(n_cells)
    if periodic:
        return i - r
    if n_cells < m:
        raise ValueError(f"a reconstruction of order {m} needs at least {m} cells, got {n_cells}")
    return np.clip(i - r, 0, n_cells - m)


def eno_starts(ubar: np.ndarray, m: int, periodic: bool) -> np.ndarray:
    """ENO stencil starts, shape of ubar: grow each stencil to the smoother side (smaller |undivided
    difference|), keeping it inside the grid when not periodic."""
    n = ubar.shape[-1]
    start = np.broadcast_to(np.arange(n), ubar.shape).copy()
    diff = ubar
    for level in range(1, m):
        if periodic:
            diff = np.roll(diff, -1, axis=-1) - diff  # diff[j]: level-th difference over cells j..j+level
            left = np.take_along_axis(diff, (start - 1) % n, axis=-1)
            right = np.take_along_axis(diff, start % n, axis=-1)
            go_left = np.abs(left) < np.abs(right)
        else:
            diff = diff[..., 1:] - diff[..., :-1]  # length n - level
            size = diff.shape[-1]
            left = np.take_along_axis(diff, np.clip(start - 1, 0, size - 1), axis=-1)
            right = np.take_along_axis(diff, np.clip(start, 0, size - 1), axis=-1)
            can_left = start >= 1
            can_right = start + level <= n - 1
            go_left = can_left & (~can_right | (np.abs(left) < np.abs(right)))
        start -= go_left
    return start


def coefficients(ubar: np.ndarray, starts: np.ndarray, m: int) -> np.ndarray:
    """Monomial coefficients a[..., i, d] of every cell's polynomial from the stencil starts
    (shape (n,) for a fixed stencil, or the shape of ubar for ENO)."""
    n = ubar.shape[-1]
    i = np.arange(n)
    r = i - starts  # left shift of each cell, 0..m-1
    idx = (starts[..., None] + np.arange(m)) % n  # (..., n, m)
    C = stencil_matrices(m)[r]  # (..., n, m, m)
    if starts.ndim == 1:
        vals = ubar[..., idx]  # (..., n, m)
    else:
        vals = np.take_along_axis(ubar[..., None, :], idx, axis=-1)
    return np.einsum("...ido,...io->...id", C, vals)


def per_row(ds: float | np.ndarray, ndim: int) -> float | np.ndarray:
    """A cell size per row (shape (rows,)) shaped to broadcast against arrays of ndim dimensions whose
    first axis is the row; a scalar stays a scalar."""
    if np.ndim(ds) == 0:
        return ds
    return np.reshape(ds, (-1,) + (1,) * (ndim - 1))


def derivative(a: np.ndarray, ds: float | np.ndarray) -> np.ndarray:
    """Coefficients of d/ds of the polynomials a (same degree slot count, top slot zero); ds a scalar
    or one cell size per row (a's first axis)."""
    out = np.zeros_like(a)
    m = a.shape[-1]
    out[..., :-1] = a[..., 1:] * (np.arange(1, m) / per_row(ds, a.ndim))
    return out


def evaluate(a: np.ndarray, x: np.ndarray | float) -> np.ndarray:
    """p(x) for local coordinates x (scalar, or 1-D: a new last axis)."""
    x = np.asarray(x, dtype=float)
    powers = x[..., None] ** np.arange(a.shape[-1])  # (..., m)
    if x.ndim == 0:
        return a @ powers
    return a @ powers.T
