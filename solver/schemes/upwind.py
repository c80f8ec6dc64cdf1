"""The thesis's first-order upwind scheme on nodes (eqs 4.9, 4.10) with characteristic boundaries.

Interior nodes, with c = sqrt(T*+), nu = c dt / ds (eq 4.10 with the 1/c of 4.10b folded into
gamma / c = dt / ds, so the update stays regular when the cable is slack and c = 0):

    v_j += nu/2 (v_{j+1} - 2 v_j + v_{j-1}) + c nu/2 (w_{j+1} - w_{j-1})
    w_j += dt/(2 ds) (v_{j+1} - v_{j-1})   + nu/2   (w_{j+1} - 2 w_j + w_{j-1})

Span ends (eqs 4.46-4.62, one rule at every end): v = 8 mu t is prescribed, and the outgoing
characteristic variable (q+ = v + c w at s = 0, q- = -v + c w at s = 1) is updated by upwind
(eq 4.50: linear interpolation at the foot of the characteristic). Solving for w (eq 4.51) gives

    w_0^{n+1} = w_0 + nu (w_1 - w_0) + dt/ds (v_1 - v_0) - (v_b^{n+1} - v_b^n) / c

and the mirror image at s = 1. The last term carries the 1/c that the thesis's rule has: it is the
slope jump of the wave that the moving end emits, and it balances c^2 w_s = 8 mu at the wall.
It is exact for the steady state. As c -> 0 the continuous model has a boundary layer narrower
than any grid; the scheme replaces 1/c by c / max(c, c_reg)^2 with c_reg^2 = 2 mu ds, which is the
thesis's rule whenever the wall slope 8 mu / T* changes w by at most 4 across one cell (so
for T* >= 2% of the static tension at ds = 0.01, and never as ds -> 0), vanishes at c = 0 (slack:
free fall, w_t = v_s) and is continuous in between. In the same blend the end value of v that the step's
w update sees goes from b^n (taut) to b^{n+1/2} (slack: the free fall is then exact in time; with b^n the
ends lagged by dt/2 and made energy, 2.1 % of the motion's energy on thesis-6m at CFL 0.9, 0.27 % now:
bench/slack_energy.py). Stable for c dt / ds <= 1 (eq 4.11). A row of mass ratio rho (`set_rho`,
docs/ice_shedding.md) takes c = sqrt(T*+ / rho) in all of the above (the interior's c nu is then (T*/rho) dt/ds);
c_reg is unchanged.

The step takes the tension at mid-step, T*^n + dt/2 dT*/dt with dT*/dt = sum int w v_s / Lambda (MODEL.md
section 5; `tension_rate`), where the thesis takes T*^n: a tension that lags by dt/2 does work on the cable
that its elastic energy does not account for, and a tension collapsing towards slack made energy (thesis-15m
at CFL 0.9, 100 cells: 1.31 % of the motion's energy; 0.00 % at mid-step). The spatial scheme is the thesis's.
"""

from __future__ import annotations

import numpy as np

from solver.model.cable import end_slopes, end_value, upwind_end, w2_segments, wave_speed
from solver.schemes import kernels
from solver.schemes.base import CableScheme


def tension_rate(v: np.ndarray, w: np.ndarray, Lam: float) -> float:
    """dT*/dt = sum_rows int w v_s / Lambda (MODEL.md section 5), exact for the nodes' piecewise-linear v and w
    (`upwind_nb.tension_rate`)."""
    return float(0.5 * np.sum(np.diff(v, axis=1) * (w[:, :-1] + w[:, 1:])) / Lam)


class Upwind(CableScheme):
    name = "upwind"
    cfl_limit = 1.0
    summary = "thesis first-order upwind on nodes (eqs 4.9/4.10), characteristic span ends"
    supports_forcing = True
    supports_rho = True

    def __init__(self, n_spans: int, cells: int, mu: float) -> None:
        super().__init__(n_spans, cells, mu)
        shape = (n_spans, cells + 1)
        self.v = np.zeros(shape)
        self.w = np.zeros(shape)
        self.c_reg = np.sqrt(2.0 * mu * self.ds_rows)
        self.kernels = kernels.choice()
        if self.kernels == "numba":
            from solver.schemes import upwind_nb

            self._nb = upwind_nb
            self._w2 = np.empty(n_spans)

    def set_lengths(self, lengths: np.ndarray) -> None:
        super().set_lengths(lengths)
        self.c_reg = np.sqrt(2.0 * self.mu * self.ds_rows)

    def init_state(self, Y0: np.ndarray, v0: np.ndarray) -> None:
        # Node slopes from the node shape: centred differences inside, second-order one-sided at
        # the ends; exact for the quadratic static shape.
        for i, h in enumerate(self.ds_rows):
            self.w[i] = np.gradient(Y0[i], h, edge_order=2)
        self.v[:] = v0

    def w2_per_span(self) -> np.ndarray:
        if self.kernels == "numba":
            return self._nb.w2_per_span(self.w, self.ds_rows, self._w2).copy()
        return w2_segments(self.w, self.ds_col).sum(axis=1)

    def end_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The support pull's end slopes over the strips next to the supports (`cable.end_slopes`) of the
        nodes, the scheme's own piecewise-linear w."""
        return end_slopes(self.w)

    def compiled(self, forcing, dt_star: float, S0: float) -> tuple | None:
        """`upwind_nb.run_step` (free) or `run_step_forced` (Strang splitting; see `base.CableScheme.compiled`)."""
        nb = self._nb if self.kernels == "numba" else None
        cur = np.zeros(1, dtype=np.int64)  # which pair holds the state (`upwind_nb.run_step`)
        state = (self.v, self.w, np.empty_like(self.v), np.empty_like(self.w), self._w2, cur) if nb else ()
        self._run_state = state
        prm = (self.ds_rows, self._rates(), self.c_reg, S0, float(self.tension_spans), self.rho_rs.copy(),
               1.0 / self.rho) if nb else ()  # fmt: skip
        if forcing is None:
            return (nb.run_step, nb.run_nodes, state, prm) if self._own(Upwind, "step") else None
        if self.source_method != "strang" or not self._own(Upwind, "step", "source_points", "add_at_points"):
            return None
        N, (rows, n1) = forcing.n_spans, self.v.shape
        wp = np.repeat(self.ds_rows[:N, None], n1, axis=1)
        wp[:, [0, -1]] *= 0.5
        state += (np.empty((rows, n1)), wp, np.empty((12, N, n1)), np.empty(rows))
        return nb.run_step_forced, nb.run_nodes, state, prm + (N, *forcing._nb_args)

    def after_run(self, t_star: float) -> None:
        """The state into (v, w) if the driver's steps left it in the other pair."""
        state = self.__dict__.get("_run_state")
        if state and state[5][0] == 1:
            self.v[:], self.w[:] = state[2], state[3]
            state[5][0] = 0

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        return self.v, self.w

    def source_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The nodes, trapezoid weights. The span ends keep v = vb: the sources vanish there (the
        section is at rest), so adding them at the inner nodes only is the same."""
        wq = np.repeat(self.ds_col, self.cells + 1, axis=1)
        wq[:, [0, -1]] *= 0.5
        return self.v, wq

    def add_at_points(self, dv: np.ndarray) -> None:
        self.v[:, 1:-1] += dv[:, 1:-1]

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        if self.kernels == "numba":
            rates, lam = self._rates(), float(self.tension_spans)
            self._nb.step_rho(self.v, self.w, T, t_star, dt_star, self.ds_rows, rates, self.c_reg, lam, self.rho_rs)
            return
        v, w, ds, dt = self.v, self.w, self.ds_col, dt_star
        T = T + 0.5 * dt * tension_rate(v, w, self.tension_spans)  # the tension at mid-step
        c_row = wave_speed(T) * self.rho_rs  # each row's sqrt(T+ / rho) (docs/ice_shedding.md)
        c = c_row[:, None]
        nu = c * dt / ds
        r = dt / ds
        vn, wn = v.copy(), w.copy()
        vb_old = self.vb_rate * t_star
        vb_new = self.vb_rate * (t_star + dt)
        vn[:, 0] = vn[:, -1] = end_value(vb_old, vb_new, c_row, self.c_reg)  # b^n taut, b^{n+1/2} slack
        # interior nodes (eq 4.10)
        dv2 = vn[:, 2:] - 2.0 * vn[:, 1:-1] + vn[:, :-2]
        dw2 = wn[:, 2:] - 2.0 * wn[:, 1:-1] + wn[:, :-2]
        v[:, 1:-1] += 0.5 * nu * dv2 + 0.5 * c * nu * (wn[:, 2:] - wn[:, :-2])
        w[:, 1:-1] += 0.5 * r * (vn[:, 2:] - vn[:, :-2]) + 0.5 * nu * dw2
        # span ends (eqs 4.46-4.51, regularised 1/c)
        inv_c = c_row / np.maximum(c_row, self.c_reg) ** 2
        jump = (vb_new - vb_old) * inv_c
        nu, r = nu[:, 0], r[:, 0]
        w[:, 0] = upwind_end(wn[:, 0], wn[:, 1], vn[:, 0], vn[:, 1], nu, r, jump)
        w[:, -1] = upwind_end(wn[:, -1], wn[:, -2], -vn[:, -1], -vn[:, -2], nu, r, -jump)
        v[:, 0] = vb_new
        v[:, -1] = vb_new
