"""The thesis's ADER verification problem (section 5.1, Tables 5.1-5.8; MODEL.md section 6).

u_t + A u_s = 0 with constant T* = 4 (c = 2), u0 = (sin pi s, cos pi s) on the periodic domain [0, 2],
error at t_max = 2, where the exact solution (eq 4.5: q+ = v + c w moves left, q- = -v + c w right at
speed 2) equals u0 again. Grids ds = 0.2 ... 0.025 against dt = 0.08 ... 0.01: the diagonal has
c dt/ds = 0.8, the entries below it c dt/ds > 1.

How the error is measured here: on cell averages, against the exact cell averages of u(., t_max);
L-inf = max over cells and both components; L2 = root mean square over the domain and both components,
sqrt(sum_i ds (e_v,i^2 + e_w,i^2) / (2 * 2)). Stability: for a fixed stencil the scheme is linear, and
a grid entry is called unstable when the spectral radius of its one-step matrix exceeds 1 + 1e-10
(von Neumann on that grid); for every scheme, also when the run grows the solution (max |u| above 10)
or leaves the floating-point range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.schemes import ader_core
from solver.schemes.reconstruct import coefficients, eno_starts, fixed_starts

T_STAR = 4.0
LENGTH = 2.0
T_MAX = 2.0
DS = (0.2, 0.1, 0.05, 0.025)
DT = (0.08, 0.04, 0.02, 0.01)

#: The study's schemes (order m, left shift r or None for ENO): the thesis's seven (Tables 5.1-5.7),
#: then orders 4 and 5 as registered.
STUDY: list[tuple[int, int | None]] = [
    (2, 0),
    (2, 1),
    (3, 0),
    (3, 1),
    (3, 2),
    (2, None),
    (3, None),
    (4, 1),
    (4, 2),
    (5, 2),
]

#: Thesis Table 5.8 (CFL 0.8): (m, r or None) -> (L2 errors, L2 orders, L-inf errors, L-inf orders) for
#: ds = 0.2 ... 0.025, as printed. The printed orders are not log2 of the printed errors (for m = 2, r = 1:
#: log2(1.516e-1 / 4.819e-2) = 1.65, printed 1.87); both are shown.
THESIS_TABLE_5_8: dict[tuple[int, int | None], tuple[tuple[float, ...], ...]] = {
    (2, 1): (
        (1.516e-1, 4.819e-2, 1.299e-2, 3.363e-3),
        (1.87, 1.85, 1.93),
        (2.047e-1, 5.236e-2, 1.311e-2, 3.397e-3),
        (1.95, 1.95, 2.00),
    ),
    (3, 1): (
        (1.577e-2, 3.266e-3, 5.229e-4, 7.339e-5),
        (2.41, 3.12, 3.56),
        (1.957e-2, 3.100e-3, 6.857e-4, 1.023e-4),
        (3.16, 3.26, 3.35),
    ),
    (2, None): (
        (1.208e-1, 3.415e-2, 8.899e-3, 2.287e-3),
        (1.77, 1.92, 1.94),
        (1.265e-1, 3.197e-2, 7.703e-3, 2.062e-3),
        (1.98, 2.08, 1.87),
    ),
    (3, None): (
        (1.577e-2, 3.290e-3, 5.229e-4, 7.335e-5),
        (2.40, 3.15, 3.56),
        (1.957e-2, 3.115e-3, 6.858e-4, 1.021e-4),
        (3.14, 2.27, 3.39),
    ),
}


def label(m: int, r: int | None) -> str:
    return f"m={m} ENO" if r is None else f"m={m} r={r}"


@dataclass(frozen=True)
class Entry:
    """One grid of one scheme: errors, or unstable (then the errors are None)."""

    ds: float
    dt: float
    cfl: float
    linf: float | None
    l2: float | None
    rho: float | None  # spectral radius of the one-step matrix (fixed stencils), else None

    @property
    def unstable(self) -> bool:
        return self.linf is None


def exact_averages(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell averages of (sin pi s, cos pi s) on n cells of [0, 2]."""
    ds = LENGTH / n
    a = np.arange(n) * ds
    b = a + ds
    v = (np.cos(np.pi * a) - np.cos(np.pi * b)) / (np.pi * ds)
    w = (np.sin(np.pi * b) - np.sin(np.pi * a)) / (np.pi * ds)
    return v, w


def one_step(v: np.ndarray, w: np.ndarray, m: int, r: int | None, dt: float, ds: float) -> None:
    """One periodic ADER step (rows x cells arrays, in place) with constant T* = 4."""
    n = v.shape[-1]
    if r is None:
        cv = coefficients(v, eno_starts(v, m, periodic=True), m)
        cw = coefficients(w, eno_starts(w, m, periodic=True), m)
    else:
        starts = fixed_starts(n, m, r, periodic=True)
        cv, cw = coefficients(v, starts, m), coefficients(w, starts, m)
    ader_core.step(v, w, cv, cw, T_STAR, dt, ds, periodic=True)


def spectral_radius(m: int, r: int, n: int, dt: float) -> float:
    """Spectral radius of the (linear) one-step matrix on n periodic cells."""
    ds = LENGTH / n
    eye = np.eye(2 * n)
    v, w = eye[:, :n].copy(), eye[:, n:].copy()  # every unit vector as one row
    one_step(v, w, m, r, dt, ds)
    G = np.concatenate([v, w], axis=1).T
    return float(np.max(np.abs(np.linalg.eigvals(G))))


def run_entry(m: int, r: int | None, ds: float, dt: float) -> Entry:
    n = round(LENGTH / ds)
    cfl = math.sqrt(T_STAR) * dt / ds
    rho = spectral_radius(m, r, n, dt) if r is not None else None
    v0, w0 = exact_averages(n)
    v, w = v0[None, :].copy(), w0[None, :].copy()
    steps = round(T_MAX / dt)
    grew = False
    with np.errstate(all="ignore"):
        for _ in range(steps):
            one_step(v, w, m, r, dt, ds)
            if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))) or max(np.abs(v).max(), np.abs(w).max()) > 10:
                grew = True
                break
    if grew or (rho is not None and rho > 1.0 + 1e-10):
        return Entry(ds, dt, cfl, None, None, rho)
    ev, ew = v[0] - v0, w[0] - w0
    linf = float(max(np.abs(ev).max(), np.abs(ew).max()))
    l2 = float(math.sqrt(np.sum(ds * (ev**2 + ew**2)) / (2.0 * LENGTH)))
    return Entry(ds, dt, cfl, linf, l2, rho)


def table(m: int, r: int | None, ds_list=DS, dt_list=DT) -> list[list[Entry]]:
    """Rows ds, columns dt, as in the thesis's Tables 5.1-5.7."""
    return [[run_entry(m, r, ds, dt) for dt in dt_list] for ds in ds_list]


def diagonal(tab: list[list[Entry]]) -> list[Entry]:
    """The CFL-0.8 entries (ds_k, dt_k)."""
    return [tab[k][k] for k in range(min(len(tab), len(tab[0])))]


def orders(errors: list[float | None]) -> list[float | None]:
    """Observed orders log2(e_k / e_{k+1}) between successive grids (halved ds and dt)."""
    out: list[float | None] = []
    for a, b in zip(errors[:-1], errors[1:], strict=True):
        out.append(math.log2(a / b) if (a and b) else None)
    return out
