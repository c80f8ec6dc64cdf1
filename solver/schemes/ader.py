"""ADER finite-volume schemes on the cable (thesis section 4.3, made to work with T*(t)).

State: cell averages of v and w on every span, cells [j ds, (j+1) ds], j = 0..M-1. The step is
`ader_core.step` (reconstruction, Cauchy-Kovalevskaya predictor that carries the time derivatives
of T* from the tension law, Godunov flux at Gauss times, characteristic span ends with v = 8 mu t).

Conversions at the interface (`base.CableScheme`):
- `init_state`: the cell averages of w = Y*_s are exact from node values of Y*,
  (Y_{j+1} - Y_j) / ds; those of v by the trapezoid rule (v = 0 in every shipped case).
- `w2_per_span`: int w^2 of the scheme's own reconstruction, cell by cell with m Gauss points - exact
  for polynomials of degree m - 1, so exact for the static w = 8 s - 4 (the steady state stays put).
- `nodes`: the mean of the two one-sided traces at inner nodes, the one-sided trace at the ends
  (v there is the boundary value 8 mu t).
"""

from __future__ import annotations

from math import comb

import numpy as np

from ..errors import InputError
from . import ader_core
from .base import CableScheme
from .reconstruct import coefficients, eno_starts, evaluate, fixed_starts


class Ader(CableScheme):
    """Base class: subclasses set `order` (m) and `shift` (r; None for ENO)."""

    order: int = 3
    shift: int | None = 1
    cfl_limit = 1.0
    supports_forcing = True
    #: True: T*(t) follows the tension law, and the predictor carries its time derivatives. False: the
    #: T* passed to `step` is a given constant (for linear tests of the scheme with span ends).
    tension_law: bool = True

    def __init__(self, n_spans: int, cells: int, mu: float) -> None:
        super().__init__(n_spans, cells, mu)
        m = self.order
        if cells < m:
            raise InputError(f"cells_per_span must be >= {m} for scheme {self.name}, got {cells}")
        self.v = np.zeros((n_spans, cells))
        self.w = np.zeros((n_spans, cells))
        self.t_star = 0.0
        self._starts = None if self.shift is None else fixed_starts(cells, m, self.shift, periodic=False)
        self._coef: tuple[np.ndarray, np.ndarray] | None = None
        self._xq = ader_core.gauss(m)[0] - 0.5  # Gauss points in the local coordinate

    # -- representation -------------------------------------------------------------------------
    def _coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        if self._coef is None:
            m = self.order
            if self._starts is None:
                cv = coefficients(self.v, eno_starts(self.v, m, periodic=False), m)
                cw = coefficients(self.w, eno_starts(self.w, m, periodic=False), m)
            else:
                cv = coefficients(self.v, self._starts, m)
                cw = coefficients(self.w, self._starts, m)
            self._coef = (cv, cw)
        return self._coef

    def init_state(self, Y0: np.ndarray, v0: np.ndarray) -> None:
        self.w[:] = np.diff(Y0, axis=1) / self.ds
        self.v[:] = 0.5 * (v0[:, 1:] + v0[:, :-1])
        self.t_star = 0.0
        self._coef = None

    def w2_per_span(self) -> np.ndarray:
        wq = evaluate(self._coefficients()[1], self._xq)
        return ader_core.cell_integral(wq, wq, self.ds)

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        cv, cw = self._coefficients()
        out = []
        for c in (cv, cw):
            right, left = evaluate(c, 0.5), evaluate(c, -0.5)
            nodes = np.empty((self.n_spans, self.cells + 1))
            nodes[:, 1:-1] = 0.5 * (right[:, :-1] + left[:, 1:])
            nodes[:, 0], nodes[:, -1] = left[:, 0], right[:, -1]
            out.append(nodes)
        out[0][:, [0, -1]] = np.reshape(self.vb_rate * self.t_star, (-1, 1))
        return out[0], out[1]

    # -- sources ----------------------------------------------------------------------------------
    def source_points(self) -> tuple[np.ndarray, np.ndarray]:
        """v of the reconstruction at the m Gauss points of every cell, flattened cell by cell; the
        cell averages of the pointwise source step are then exact to degree 2m - 1 (spatial order m)."""
        xq, wq = ader_core.gauss(self.order)
        vq = evaluate(self._coefficients()[0], xq - 0.5)  # (rows, cells, m)
        return vq.reshape(vq.shape[0], -1), np.tile(self.ds * wq, self.cells)

    def add_at_points(self, dv: np.ndarray) -> None:
        wq = ader_core.gauss(self.order)[1]
        self.v += dv.reshape(dv.shape[0], self.cells, self.order) @ wq
        self._coef = None

    # -- the step -------------------------------------------------------------------------------
    def _tension_rate(self, W: list[np.ndarray], k: int) -> float:
        """T^(k) = (1/(2N)) sum_n int sum_a C(k, a) w^(a) w^(k-a) ds (Leibniz rule on the tension law)."""
        vals = [evaluate(Wa, self._xq) for Wa in W[: k + 1]]
        total = 0.0
        for a in range(k // 2 + 1):
            weight = comb(k, a)
            if 2 * a != k:
                weight *= 2  # the terms a and k - a are equal
            total += weight * float(np.sum(ader_core.cell_integral(vals[a], vals[k - a], self.ds)))
        return total / (2.0 * self.tension_spans)

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        cv, cw = self._coefficients()
        rate = self.vb_rate
        vb0 = rate * t_star

        def vb(taus: np.ndarray) -> np.ndarray:
            if np.ndim(rate):  # one boundary rate per row (3-D runs): (rows, g)
                return vb0[:, None] + rate[:, None] * taus[None, :]
            return vb0 + rate * taus

        trate = self._tension_rate if self.tension_law else None
        ader_core.step(self.v, self.w, cv, cw, T, dt_star, self.ds, False, vb, trate)
        self.t_star = t_star + dt_star
        self._coef = None


def make(order: int, shift: int | None, name: str, summary: str) -> type[Ader]:
    """A registered ADER scheme class of order m = `order`, left shift `shift` (None: ENO)."""
    return type(
        f"Ader{order}{'Eno' if shift is None else f'R{shift}'}",
        (Ader,),
        {"order": order, "shift": shift, "name": name, "summary": summary},
    )


#: (name, order m, left shift r or None for ENO). Only stencils that are stable for every Courant
#: number in (0, 1] on both wave families are registered: the cable's c dt/ds moves with T*(t) and is
#: 0 when slack. m = 3 with r = 0 or 2 (thesis Tables 5.3, 5.5) fails that and lives only in the study.
SCHEMES: list[tuple[str, int, int | None]] = [
    ("ader2", 2, 1),
    ("ader2-r0", 2, 0),
    ("ader2-eno", 2, None),
    ("ader3", 3, 1),
    ("ader3-eno", 3, None),
    ("ader4", 4, 1),
    ("ader4-r2", 4, 2),
    ("ader5", 5, 2),
]


def registered() -> list[type[Ader]]:
    out = []
    for name, m, r in SCHEMES:
        kind = "ENO" if r is None else f"fixed stencil r={r}"
        out.append(make(m, r, name, f"ADER order {m}, {kind} (thesis 4.3), T*-carrying CK predictor"))
    return out
