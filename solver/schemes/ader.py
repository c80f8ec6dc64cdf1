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

from math import comb, factorial

import numpy as np

from solver.errors import InputError
from solver.model.cable import end_slopes as model_end_slopes
from solver.model.cable import strip_nodes, strip_weights
from solver.schemes import ader_core, ader_source, kernels
from solver.schemes.base import CableScheme
from solver.schemes.reconstruct import coefficients, eno_starts, evaluate, fixed_starts, stencil_matrices


class Ader(CableScheme):
    """Base class: subclasses set `order` (m) and `shift` (r; None for ENO)."""

    order: int = 3
    shift: int | None = 1
    cfl_limit = 1.0
    supports_forcing = True
    #: A mass per span (`set_rho`): the numpy step and the general compiled kernels `ader_nb`, `ader_source_nb`
    #: carry it; the fast linear-map kernels (`ader3_nb`, `ader_lin_nb`, `ader3_source_nb`) do not, so a scheme
    #: with rho != 1 steps by the general ones.
    supports_rho = True
    #: Forced runs: sources in the space-time predictor (`ader_source`, order m); "strang" for the
    #: splitting of `solver.model.forcing` (second order in time), kept for comparison.
    source_method = "predictor"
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
        self.kernels = kernels.choice()
        if self.kernels == "numba":
            from solver.schemes import ader_nb

            self._nb = ader_nb
            self._tabs_dt: tuple[float, tuple] | None = None
            self._PQ = self._xq[..., None] ** np.arange(self.order)
            #: powers of the local coordinate at the right (+1/2) and left (-1/2) faces (`nodes`)
            self._node_powers = (np.asarray(0.5) ** np.arange(self.order), np.asarray(-0.5) ** np.arange(self.order))
        #: Fixed stencils with numba kernels step by the linear-map kernels (`ader3_nb` for m = 3, r = 1,
        #: `ader_lin_nb` for the others: 6-22x the general `ader_nb` kernel, which ENO runs; see `compiled`).
        #: Set it False to run the general kernel instead (the tests compare the two).
        self.fast = self.kernels == "numba" and self.shift is not None

    # -- representation -------------------------------------------------------------------------
    def _coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        if self._coef is None:
            m = self.order
            if self.kernels == "numba":
                self._coef = self._nb_coefficients()
                return self._coef
            if self._starts is None:
                cv = coefficients(self.v, eno_starts(self.v, m, periodic=False), m)
                cw = coefficients(self.w, eno_starts(self.w, m, periodic=False), m)
            else:
                cv = coefficients(self.v, self._starts, m)
                cw = coefficients(self.w, self._starts, m)
            self._coef = (cv, cw)
        return self._coef

    def init_state(self, Y0: np.ndarray, v0: np.ndarray) -> None:
        self.w[:] = np.diff(Y0, axis=1) / self.ds_col
        self.v[:] = 0.5 * (v0[:, 1:] + v0[:, :-1])
        self.t_star = 0.0
        self._coef = self._step_built = None

    def w2_per_span(self) -> np.ndarray:
        if self.kernels == "numba":
            wq = ader_core.gauss(self.order)[1]
            out = np.empty(self.v.shape[0])
            return self._nb.w2_per_span(self._coefficients()[1], self._PQ, wq, self.ds_rows, out)
        wq = evaluate(self._coefficients()[1], self._xq)
        return ader_core.cell_integral(wq, wq, self.ds_rows)

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        cv, cw = self._coefficients()
        if self.kernels == "numba":
            pR, pL = self._node_powers
            shape = (cv.shape[0], self.cells + 1)
            v = self._nb.nodes(cv, pR, pL, np.empty(shape))
            w = self._nb.nodes(cw, pR, pL, np.empty(shape))
            vb = self._rates() * self.t_star
            v[:, 0] = vb
            v[:, -1] = vb
            return v, w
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
        return vq.reshape(vq.shape[0], -1), np.tile(self.ds_col * wq, self.cells)

    def add_at_points(self, dv: np.ndarray) -> None:
        wq = ader_core.gauss(self.order)[1]
        self.v += dv.reshape(dv.shape[0], self.cells, self.order) @ wq
        self._coef = self._step_built = None

    def _add_to_v(self, dv: np.ndarray) -> None:
        self.v += dv[:, None]
        self._coef = self._step_built = None

    def _rho_changed(self) -> None:
        self._step_built = None
        if self.kernels == "numba":
            self._tabs_dt = None  # the compiled step's tables carry 1 / rho

    def _forced_step(self, forcing, dt_star: float) -> tuple | None:
        """The compiled forced step for the per-step loop (`compiled`'s), kept while nothing but its own steps
        changed the state and dt, the forcing and the boundary rates are the same."""
        held = getattr(self, "_step_built", None)
        if held is None or held[0] != dt_star or held[1] is not forcing or held[2] is not self.vb_rate:
            held = self._step_built = (dt_star, forcing, self.vb_rate, self.compiled(forcing, dt_star, 0.0))
        return held[3]

    @property
    def rho_one(self) -> bool:
        return bool(np.all(self.rho == 1.0))

    @property
    def _fast_now(self) -> bool:
        """The linear-map kernels, which know no rho: only while every row has the reference mass."""
        return self.fast and self.rho_one

    # -- the step -------------------------------------------------------------------------------
    def _tension_rate(self, W: list[np.ndarray], k: int) -> float:
        """T^(k) = (1/(2N)) sum_n int sum_a C(k, a) w^(a) w^(k-a) ds (Leibniz rule on the tension law)."""
        vals = [evaluate(Wa, self._xq) for Wa in W[: k + 1]]
        total = 0.0
        for a in range(k // 2 + 1):
            weight = comb(k, a)
            if 2 * a != k:
                weight *= 2  # the terms a and k - a are equal
            total += weight * float(np.sum(ader_core.cell_integral(vals[a], vals[k - a], self.ds_rows)))
        return total / (2.0 * self.tension_spans)

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        if self._fast_now and (self.order, self.shift) != (3, 1):
            from solver.schemes import ader_lin_nb

            ader_lin_nb.step(self.v, self.w, T, t_star, dt_star, self.ds_rows, self._rates(), self.tension_law,
                             float(self.tension_spans), self._tabs(dt_star), self.order, self.shift)  # fmt: skip
            self.t_star = t_star + dt_star
            self._coef = None
            return
        if self._fast_now:
            from solver.schemes import ader3_nb

            ader3_nb.step(self.v, self.w, T, t_star, dt_star, self.ds_rows, self._rates(), self.tension_law,
                          float(self.tension_spans), self._tabs(dt_star), stencil_matrices(3))  # fmt: skip
            self.t_star = t_star + dt_star
            self._coef = None
            return
        cv, cw = self._coefficients()
        if self.kernels == "numba":
            rates, tabs = self._rates(), self._tabs(dt_star)
            self._nb.step(self.v, self.w, cv, cw, T, t_star, dt_star, self.ds_rows, rates, self.tension_law,
                          self.tension_spans, tabs)  # fmt: skip
            self.t_star = t_star + dt_star
            self._coef = None
            return
        rate = self.vb_rate
        vb0 = rate * t_star

        def vb(taus: np.ndarray) -> np.ndarray:
            if np.ndim(rate):  # one boundary rate per row (3-D runs): (rows, g)
                return vb0[:, None] + rate[:, None] * taus[None, :]
            return vb0 + rate * taus

        trate = self._tension_rate if self.tension_law else None
        rho = None if self.rho_one else self.rho
        ader_core.step(self.v, self.w, cv, cw, T, dt_star, self.ds_rows, False, vb, trate, rho=rho)
        self.t_star = t_star + dt_star
        self._coef = None

    def step_forced(self, T: float, t_star: float, dt_star: float, forcing) -> tuple[float, float]:
        """One step with the wind and damping sources in the predictor (`ader_source`): with numba kernels the
        compiled run driver's step (`compiled`, built again after anything changed the state from outside - a
        spacer's or a source's kick, a shedding - since its state keeps sums and coefficients of (v, w)); else,
        or where there is none, the numpy step. The per-step loop takes this path (spacers couple conductors
        step by step): 2.7 ms a step numpy, about 0.25 ms compiled with its rebuild (thesis line, 40 cells)."""
        built = self._forced_step(forcing, dt_star) if self.kernels == "numba" else None
        if built is not None:
            step, _, state, prm = built
            ends = np.empty(self.v.shape[0]), np.empty(self.v.shape[0])
            _, work, loss = step(state, prm, T, t_star, dt_star, *ends)
            self.t_star = t_star + dt_star
            self._coef = None
            return work, loss
        cv, cw = self._coefficients()
        rate = np.asarray(self.vb_rate, dtype=float)
        vb0 = rate * t_star

        def vb(taus: np.ndarray) -> np.ndarray:
            return vb0[:, None] + rate[:, None] * taus[None, :]

        rho = None if self.rho_one else self.rho
        src = ader_source.SourcePredictor(forcing.point_source(t_star, rate), None if rho is None else 1.0 / rho)
        trate = self._tension_rate if self.tension_law else None
        ader_core.step(self.v, self.w, cv, cw, T, dt_star, self.ds_rows, False, vb, trate, src, rho=rho)
        self.t_star = t_star + dt_star
        self._coef = None
        return src.work, src.loss

    # -- compiled kernels (`ader_nb.py`) ------------------------------------------------------------
    def _stencil(self) -> tuple[np.ndarray, bool]:
        if self._starts is None:
            return np.zeros(self.cells, dtype=np.int64), True
        return self._starts.astype(np.int64), False

    def _nb_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        starts, eno = self._stencil()
        C = stencil_matrices(self.order)
        out = []
        for u in (self.v, self.w):
            out.append(self._nb.coefficients(u, starts, eno, C, np.empty(u.shape + (self.order,))))
        return out[0], out[1]

    def _tabs(self, dt: float) -> tuple:
        """The tables of the compiled step for time step dt, computed by the same numpy expressions
        as `ader_core` and `reconstruct` use."""
        if self._tabs_dt is not None and self._tabs_dt[0] == dt:
            return self._tabs_dt[1]
        m = self.order
        x, wq = ader_core.gauss(m)
        taus = x * dt
        k = np.arange(m)
        combs = np.array([[float(comb(a, b)) for b in range(m)] for a in range(m)])
        PQ = self._xq[..., None] ** np.arange(m)
        tpk = np.stack([taus**j for j in range(m)])
        fact = np.array([float(factorial(j)) for j in range(m)])
        tpow = taus[None, :] ** k[:, None] / np.array([factorial(int(j)) for j in k])[:, None]
        pR, pL = np.asarray(0.5) ** np.arange(m), np.asarray(-0.5) ** np.arange(m)
        rows = self.v.shape[0]  # 1 / rho and 1 / sqrt(rho) per row (`ader_nb.flux_update`)
        ir, rs = np.broadcast_to(1.0 / self.rho, (rows,)).copy(), np.broadcast_to(self.rho_rs, (rows,)).copy()
        tabs = (combs, PQ, wq.copy(), taus, tpk, fact, tpow, wq.copy(), pR, pL, ir, rs)
        self._tabs_dt = (dt, tabs)
        return tabs

    def end_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The support pull's end slopes over the strips next to the supports (`cable.end_slopes`) of the node
        values `nodes` gives (the reconstruction's traces), as the frames take them."""
        return model_end_slopes(self.nodes()[1])

    def strip_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(eR, eL) of a fixed stencil: `end_slopes` at s = 1 and s = 0 as weights on the last and the first P
        averages of a row (the compiled `ader_nb.run_ends`): the nodes 0..2K next to a support are means of the
        cells' one-sided traces, each a fixed combination of the m averages of its stencil. Computed once (the
        stencil is fixed): the per-step loop rebuilds the compiled step often (`_forced_step`)."""
        held = self.__dict__.get("_strip")
        if held is None:
            held = self._strip = self._strip_weights()
        return held[0].copy(), held[1].copy()

    def _strip_weights(self) -> tuple[np.ndarray, np.ndarray]:
        m, n = self.order, self.cells
        starts = self._starts
        C = stencil_matrices(m)
        pR, pL = 0.5 ** np.arange(m), (-0.5) ** np.arange(m)

        def trace(c: int, p: np.ndarray, out: np.ndarray, f: float) -> None:
            s = int(starts[c])
            out[s : s + m] += f * (C[c - s].T @ p)

        q = strip_weights(strip_nodes(n))
        left, right = np.zeros(n), np.zeros(n)
        for j, f in enumerate(q):  # node j from s = 0 and node n - j from s = 1
            for out, a, b in ((left, j - 1, j), (right, n - j - 1, n - j)):
                if a < 0:  # an end node: the one-sided trace of its cell
                    trace(b, pL, out, f)
                elif b > n - 1:
                    trace(a, pR, out, f)
                else:
                    trace(a, pR, out, 0.5 * f)
                    trace(b, pL, out, 0.5 * f)
        used = np.flatnonzero(left)[-1] + 1 if left.any() else 1
        used = max(used, n - np.flatnonzero(right)[0] if right.any() else 1)
        return right[n - used :].copy(), left[:used].copy()

    def after_run(self, t_star: float) -> None:
        self.t_star = t_star
        self._coef = None

    def compiled(self, forcing, dt_star: float, S0: float) -> tuple | None:
        """The run driver's functions (see `base.CableScheme.compiled`). Measured (bench/kernels_bench.py
        --ader-all, cell-updates/s at 2 x 100 and 100 x 100 cells, against the general `ader_nb` kernel):
        `ader3_nb` 20-22x (and 1.6-2.4x `ader_lin_nb` for m = 3), `ader_lin_nb` 6.3-17.6x; forced ader3 with
        the sources in the predictor, `ader3_source_nb` 8.3x `ader_source_nb` (bench/sweep_bench.py --step)."""
        if self.kernels != "numba":
            return None
        from solver.schemes import ader3_nb, ader3_source_nb, ader_lin_nb, ader_source_nb

        m, r, nb = self.order, self.shift, self._nb
        fast = self._fast_now
        tabs, rates, lam, ds = self._tabs(dt_star), self._rates(), float(self.tension_spans), self.ds_rows
        starts, eno = self._stencil()
        C = stencil_matrices(m)
        v, w = self.v, self.w
        cv, cw = (np.ascontiguousarray(c).copy() for c in self._coefficients())
        eR, eL = self.strip_weights() if r is not None else ader_lin_nb.tables(m, 0)[4:6]  # `ader_nb.run_ends`
        prm = (C, tabs, rates, starts, eno, eR, eL, ds, S0, lam)  # the common ADER prm (`ader_nb.run_step`)
        if forcing is None:
            if not self._own(Ader, "step"):
                return None
            if fast and (m, r) == (3, 1):
                sc = ader3_nb.scratch(*v.shape)
                ader3_nb.sums(v, w, C, sc[7], sc[0])
                return ader3_nb.run_step, nb.run_nodes, (v, w, cv, cw, *sc), prm
            if fast:
                state, (du, di) = ader_lin_nb.run_state(v, w, ds, m, r)
                return (
                    ader_lin_nb.run_step,
                    nb.run_nodes,
                    state,
                    prm + (ader_lin_nb.tables(m, r), r, du, di),
                )
            state = (v, w, cv, cw, *nb.scratch(v.shape[0], v.shape[1], m), np.empty(v.shape[0]))
            return nb.run_step, nb.run_nodes, state, prm
        predictor = self.source_method == "predictor"
        needs = ("step", "step_forced") if predictor else ("step", "source_points", "add_at_points")
        if self.source_method not in ("predictor", "strang") or not self._own(Ader, *needs):
            return None
        N, (aero, aprm) = forcing.n_spans, forcing._nb_args
        if v.shape[0] != 2 * N:
            raise ValueError(f"a forced run needs 2 N rows, got {v.shape[0]} for N = {N}")
        if fast and predictor and (m, r) == (3, 1):
            sc = ader3_source_nb.step_scratch(*v.shape)
            ader3_nb.sums(v, w, C, sc[7], sc[0])
            extra = (ader3_source_nb.tables(dt_star), N, aero, aprm)
            return ader3_source_nb.run_step, nb.run_nodes, (v, w, cv, cw, sc), prm + extra
        method = ader_source_nb.PREDICTOR if predictor else ader_source_nb.STRANG
        extra = (ader_source_nb.source_tables(m, dt_star), N, aero, aprm, method)
        state = ader_source_nb.run_state(v, w, cv, cw, N, m)
        return ader_source_nb.run_step, nb.run_nodes, state, prm + extra


def make(order: int, shift: int | None, name: str, summary: str) -> type[Ader]:
    """A registered ADER scheme class of order m = `order`, left shift `shift` (None: ENO)."""
    return type(
        f"Ader{order}{'Eno' if shift is None else f'R{shift}'}",
        (Ader,),
        {"order": order, "shift": shift, "name": name, "summary": summary, "slack_start": name in SLACK_STARTS},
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


#: The ADER schemes offered for a cable released slack (`CableScheme.slack_start`). The fixed stencils of
#: order 3 and more oscillate at the kink a snap sends in: the largest rise of E above E0 on the issue's
#: slack starts at 100 cells, CFL 0.9 cut to 0.3 at the slack (bench/slack_energy.py) is ader3 3.6 %,
#: ader4 and ader4-r2 22 %, ader5 67 % of the motion's energy; ader2, ader2-r0, ader2-eno, ader3-eno <= 0.4 %.
SLACK_STARTS = ("ader2", "ader2-r0", "ader2-eno", "ader3-eno")


def registered() -> list[type[Ader]]:
    out = []
    for name, m, r in SCHEMES:
        kind = "ENO" if r is None else f"fixed stencil r={r}"
        out.append(make(m, r, name, f"ADER order {m}, {kind} (thesis 4.3), T*-carrying CK predictor"))
    return out
