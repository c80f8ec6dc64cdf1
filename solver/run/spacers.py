"""Interphase spacers (issue 20, part 4): rigid links between two conductors at a point of a span.

A spacer holds the distance between its two attachment points, in the plane across the line (y and z), at its static
length (the distance of the two points in the line's static state, under the mean wind if there is one). The
conductors run in lockstep (`solver.run.step_loop.frames(..., coupled=True)`) and after every step each link acts as
a constraint by one impulse along it (e, the unit vector from a to b): J = mu (u - u'), on a +J e and on b -J e,
which turns the ends' relative velocity along the link u = (V_b - V_a) . e into u' = -BAUMGARTE (L - L0) / dt, so
the link stops stretching and the stretch the step left is taken back over the next steps (Baumgarte's
stabilisation). mu = m_a m_b / (m_a + m_b) is the reduced mass of the cable at the two ends: the mass of the cell
holding each point (ADER: the link acts on that cell's average, at its centre) or of the nearest node's share
(upwind). The impulse is added to the velocity of the scheme's source points there: in the scheme's scaled variables
sum_q dv_q w_q = J / (m rho y_scale omega_ref L) (w_q the points' weights of integral ds). An impulse that stops a
relative velocity takes the energy mu (u^2 - u'^2) / 2 out of the motion (an inelastic link: the spacer's own
damping), which joins the run's damping loss so that its energy balance keeps its meaning; the link's force is J /
dt (tension +).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.errors import InputError
from solver.model.cable import reconstruct_Y
from solver.model.statics import static_Y

#: The share of a link's stretch taken back in one step.
BAUMGARTE = 0.2


@dataclass
class _End:
    """One end of a link: the simulation (one conductor's tension section) and its span row, the position s in
    [0, 1] along it, the conductor's attachment offset (y, z) [m]."""

    sim: object
    row: int
    s: float
    offset: np.ndarray

    def __post_init__(self) -> None:
        sc = self.sim.scheme
        v, wq = sc.source_points()
        cells, P = sc.cells, v.shape[1]
        if P == cells + 1:  # nodes (upwind): the nearest inner node
            j = min(max(round(self.s * cells), 1), cells - 1)
            points, self.s = np.array([j]), j / cells
        elif P % cells == 0:  # Gauss points, P // cells a cell (ADER): those of the cell holding the point
            m, j = P // cells, min(int(self.s * cells), cells - 1)
            points, self.s = np.arange(j * m, (j + 1) * m), (j + 0.5) / cells
        else:
            raise InputError(f"scheme {sc.name} gives no source points a spacer can act at")
        self.points = points
        N = self.sim.scenario.line.n_spans  # a 3-D run's rows: N vertical, then N across the line
        self.rows = [self.row] + ([N + self.row] if self._three_d else [])
        wq = np.broadcast_to(wq, v.shape)
        st = self.sim.statics
        rho = float(sc.rho[self.row])
        weights = wq[self.row, points]
        self._mean = weights / weights.sum()  # the velocity there: the points' mean, as the impulse spreads
        self._per_impulse = 1.0 / (st.params.m * rho * st.y_scale_m * st.omega_ref * st.L * weights.sum())
        self.cell_mass_kg = st.params.m * rho * st.L * float(sc.ds_rows[self.row])  # the cable in the point's cell

    @property
    def _three_d(self) -> bool:
        return self.sim.forcing is not None

    def state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (y, z) [m], velocity (y, z) [m/s]) of the cable at the point (offset included) at t_s [s]."""
        sc, st = self.sim.scheme, self.sim.statics
        t_star = st.t_star(t_s)  # the conductor's own clock
        w = sc.nodes()[1]
        v = sc.source_points()[0]
        rates = np.broadcast_to(np.asarray(sc._rates(), dtype=float).reshape(-1), (v.shape[0],))
        cells = w.shape[1] - 1
        x = self.s * cells
        j = min(int(x), cells - 1)
        f = x - j
        out_p, out_v = np.zeros(2), np.zeros(2)
        for k, r in zip((1, 0), self.rows, strict=False):  # z from the span's row, y from its across row
            Y = reconstruct_Y(w[r], float(sc.ds_rows[r]))[0]  # as the frames draw it, between nodes linearly
            out_p[k] = st.y_scale_m * ((1 - f) * Y[j] + f * Y[j + 1])
            out_v[k] = st.y_scale_m * st.omega_ref * (float(v[r, self.points] @ self._mean) - rates[r] * t_star)
        return out_p + self.offset, out_v

    def rest(self) -> np.ndarray:
        """The point's position (y, z) [m] in the line's static state (under the mean wind, if any)."""
        st = self.sim.statics
        lam = float(st.lengths[self.row])
        if self.sim.forcing is not None:
            Y, Z = self.sim.forcing.equilibrium(np.array([self.s]), lam)
            return self.offset + st.y_scale_m * np.array([float(Z[0]), float(Y[0])])
        return self.offset + st.y_scale_m * np.array([0.0, lam * lam * float(static_Y(np.array([self.s]))[0])])

    def push(self, impulse_Ns: np.ndarray) -> None:
        """Add an impulse (y, z) [N s] at the point."""
        sc = self.sim.scheme
        v, _ = sc.source_points()
        dv = np.zeros_like(v)
        for k, r in zip((1, 0), self.rows, strict=False):
            dv[r, self.points] = impulse_Ns[k] * self._per_impulse
        sc.add_at_points(dv)


class SpacerLinks:
    """The spacers of a line (`Scenario.spacers`) acting on its simulations (`LineSimulation.sims`, conductor by
    conductor and section by section): `act(dt_s, t_s)` after each step; `force_N` (each link's force over the last
    step), `stretch_m` (its length less its length at the start, before its last impulse), `loss_J` (the energy the
    links took out of the motion so far)."""

    def __init__(self, scenario, sims: list, n_sections: int, first_span: np.ndarray) -> None:
        names = [c.name for c in scenario.conductors]
        self.ends: list[tuple[_End, _End]] = []
        self.mass: list[float] = []
        for sp in scenario.spacers:
            n = sp.span - 1
            sec = int(np.searchsorted(first_span, n, side="right")) - 1
            pair = []
            for name in (sp.a, sp.b):
                ci = names.index(name)
                sim = sims[ci * n_sections + sec]
                cond = scenario.conductors[ci]
                length = float(sim.scenario.line.span_lengths_m[n - first_span[sec]])
                offset = np.array([cond.attach_y_m, cond.attach_z_m])
                pair.append(_End(sim, n - int(first_span[sec]), sp.position_m / length, offset))
            a, b = pair
            self.ends.append((a, b))
            self.mass.append(a.cell_mass_kg * b.cell_mass_kg / (a.cell_mass_kg + b.cell_mass_kg))
        self.L0 = [float(np.linalg.norm(b.rest() - a.rest())) for a, b in self.ends]  # the static length
        self.force_N = np.zeros(len(self.ends))
        self.stretch_m = np.zeros(len(self.ends))
        self.loss_J = 0.0

    def act(self, dt_s: float, t_s: float) -> None:
        """Each link's impulse after a step of dt_s [s] ending at t_s [s]."""
        for i, (a, b) in enumerate(self.ends):
            (pa, va), (pb, vb) = a.state(t_s), b.state(t_s)
            d = pb - pa
            length = float(np.linalg.norm(d))
            e = d / length
            u = float((vb - va) @ e)
            self.stretch_m[i] = length - self.L0[i]
            target = -BAUMGARTE * self.stretch_m[i] / dt_s
            J = self.mass[i] * (u - target)
            self.force_N[i] = J / dt_s
            self.loss_J += 0.5 * self.mass[i] * (u * u - target * target)
            a.push(J * e)
            b.push(-J * e)
