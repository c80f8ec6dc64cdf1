"""Ice shedding during a run (issue 20, part 5; docs/ice_shedding.md section 7): a `Simulation`'s [[ice_shedding]].

At the first step at or after an event's t_s (step n_e = ceil(t_s / dt)) the run's loops - the compiled driver
(`compiled_loop.batches`: its call stops at n_e) and the per-step loop (`step_loop.frames`) - call `apply` between
two steps: the frame of step n_e (if one is due) shows the state just before. `apply`

- sets the shed spans' mass ratios rho (`CableScheme.set_rho`; a 3-D run's across rows repeat them). In still air
  the boundary rates b = 8 mu (vertical) and 0 (across) do not depend on rho, so the state (v, w) carries over
  untouched; in wind b = 8 mu - f_z0 / rho (across -f_y0 / rho, `shedding.row_rates`) and v shifts by
  (b' - b) t so that the velocity carries over (`shedding.jump(...).dv`, `CableScheme.shift_v`); the new rates
  become the scheme's `vb_rate`, which the forcing's kick and source take from then on. The aerodynamic force
  stays the iced section's (the shed span's smaller diameter and its own coefficients are not modelled);
- books the energy the ice takes away (`shedding.jump(...).energy_shed`, its kinetic and potential energy) with
  the damping loss (`Simulation.loss_star`), so the frames' balance E - E0 - work in + damping loss stays
  continuous across the shedding while the frames' energy E carries rho (`frame_nb`, `Simulation.frame`);
- re-chooses the time step: the lighter span is faster (`CableScheme.ds_min` includes sqrt(rho)) and the energy
  bound on the tension takes the new rho (`cable.tension_bound_star`); the step is divided by the integer that
  keeps c dt/ds at the bound where it was at the start (`step_choice.rechoose`). A coupled run (spacers) keeps
  one step sequence and does not cut: its per-step stability check still stops it with a one-line error.

Rebuilding the compiled step (`CableScheme.compiled`, which reads rho when built) and the frame constants is the
caller's (`compiled_loop`), as after any step change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.errors import InputError
from solver.model import cable as model
from solver.model import shedding
from solver.run import step_choice
from solver.scenario.shedding_list import ice_mass_kg_per_m, mass_ratios


@dataclass(frozen=True)
class SheddingInfo:
    """An [[ice_shedding]] of the run, as the summary reports it: the conductor ("" on a line of one), the line's
    span numbers (from 1), t_s [s], the fraction of the ice and its mass per length shed [kg/m]; `rows`: the rows
    of the frames' cable_xyz that shed (from 0); `sections`: the entries of the frames' section_tension_N of the
    shed spans' tension sections (empty: the run's one tension, `Frame.tension_N`), with each one's static
    tension before and after the shedding [N] (`shedding.shed_static_state`: the uniform tension the running
    model settles on; in wind the static state under the mean wind, `shedding.static_loads`)."""

    conductor: str
    spans: tuple[int, ...]
    t_s: float
    fraction: float
    shed_kg_per_m: float
    rows: tuple[int, ...]
    sections: tuple[int, ...]
    static_tension_before_N: tuple[float, ...]
    static_tension_N: tuple[float, ...]


class Sheddings:
    """The sheddings of one `Simulation` (its scenario's `ice_shedding`, spans of its section), in time order."""

    def __init__(self, sim) -> None:
        self.sim = sim
        sc = sim.scenario
        self.events = sorted(sc.ice_shedding, key=lambda e: e.t_s)
        if self.events and not sim.scheme.supports_rho:
            raise InputError(f"scheme {sc.numerics.scheme} does not carry a mass per span: no [[ice_shedding]]")
        self.rho_after = [mass_ratios(sc, self.events[: i + 1]) for i in range(len(self.events))]
        self.done = 0
        #: (t* applied, energy the ice took [scaled]) of each shedding applied so far
        self.applied: list[tuple[float, float]] = []
        self.cfl_target = sim.cfl_max  # c dt/ds at the tension bound that the start chose

    def __bool__(self) -> bool:
        return bool(self.events)

    def step_of(self, i: int) -> int:
        """The first step at or after event i's t_s at the run's current step."""
        sim = self.sim
        return max(0, math.ceil(sim.statics.t_star(self.events[i].t_s) / sim.dt_star - 1e-9))

    def due(self, n: int) -> bool:
        return self.done < len(self.events) and self.step_of(self.done) <= n

    def cut(self, ks: list[int], n: int) -> list[int]:
        """The compiled driver's frame schedule ks from step n (`compiled_loop.schedule`) stopped at the next
        shedding's step: the entries up to it, and a last entry -k (k steps, no frame) to reach it."""
        if self.done >= len(self.events):
            return ks
        room = self.step_of(self.done) - n
        if room <= 0:
            return ks
        out, total = [], 0
        for k in ks:
            steps = abs(k)
            if total + steps > room:
                if room > total:
                    out.append(total - room)
                return out
            out.append(k)
            total += steps
        return out

    def apply(self, n: int, T: float, may_cut: bool = True) -> int:
        """Shed every event due at step n (T* the tension there); returns the step index of that time at the
        (possibly re-chosen) step."""
        sim = self.sim
        scheme, st = sim.scheme, sim.statics
        N = sim.scenario.line.n_spans
        t = n * sim.dt_star
        while self.due(n):
            rho_old, rho_new = scheme.rho[:N].copy(), self.rho_after[self.done]
            b = np.broadcast_to(np.asarray(scheme.vb_rate, dtype=float), (scheme.n_spans,))
            b_new = b if sim.forcing is None else shedding.row_rates(sim.forcing, rho_new)
            jump = shedding.jump(t, b, b_new, rho_old, rho_new, self.kinetic_potential(t))
            sim.loss_star += jump.energy_shed  # E drops by it: the balance E - work + loss stays continuous
            scheme.set_rho(np.tile(rho_new, scheme.n_spans // N))
            if sim.forcing is not None:  # in wind b = 8 mu - f_z0 / rho (across -f_y0 / rho): v keeps Y*_t
                scheme.shift_v(jump.dv)
                scheme.vb_rate = b_new
            sim.__dict__.pop("_frame_consts", None)  # the frames' rho (`Simulation._frame_constants`)
            self.applied.append((t, jump.energy_shed))
            e = self.events[self.done]
            sim.stats.sheddings.append((e.conductor, e.t_s, st.seconds(t), jump.energy_shed * st.energy_scale_J))
            self.done += 1
        E = self.energy(t, T)
        lengths = None if st.equal_spans else sim.lengths
        bound = model.tension_bound_star(E, T, N, st.mu, st.S0, lengths, rho=scheme.rho[:N])
        sim.tension_bound_star = max(sim.tension_bound_star, bound)
        m = max(1, math.ceil(sim.cfl_max / self.cfl_target - 1e-9))
        if m > 1 and may_cut:
            n = step_choice.rechoose(sim, n, m, "ice shedding: a lighter span is faster")
        return n

    def kinetic_potential(self, t: float) -> np.ndarray:
        """Per span int ((1/2)(Y*_t^2 + Z*_t^2) + 8 mu Y*) ds of the current state (the frames' quadrature:
        the nodes, trapezoid rule, Y* drift-corrected), without rho."""
        sim = self.sim
        scheme, N = sim.scheme, sim.scenario.line.n_spans
        v, w = (np.asarray(a, dtype=float) for a in scheme.nodes())
        h = scheme.ds_rows
        Y, _ = model.reconstruct_Y(w, h[:, None])
        vel = v - np.broadcast_to(np.asarray(scheme.vb_rate, dtype=float), (scheme.n_spans,))[:, None] * t
        kin = 0.5 * vel * vel
        dens = kin[:N] + (kin[N:] if scheme.n_spans > N else 0.0) + 8.0 * sim.statics.mu * Y[:N]
        return h[:N] * (dens.sum(axis=1) - 0.5 * (dens[:, 0] + dens[:, -1]))

    def energy(self, t: float, T: float) -> float:
        """The energy with the current rho (docs/ice_shedding.md section 4)."""
        sim = self.sim
        if sim.forcing is not None:
            return sim._energy_3d(t, T)[0]
        v, w = sim.scheme.nodes()
        Y, _ = model.reconstruct_Y(w, sim.dsr)
        return model.energy_star(v, Y, T, sim.statics.mu, t, sim.dsr, sim.Lambda, sim.scheme.rho)

    def infos(self) -> tuple[SheddingInfo, ...]:
        """The run's SheddingInfo of a Simulation alone (its spans are the line's)."""
        return tuple(self.info(i, 0, 0, ()) for i in range(len(self.events)))

    def info(self, i: int, first_span: int, first_row: int, sections: tuple[int, ...]) -> SheddingInfo:
        """Event i as a SheddingInfo on a line whose spans before this section are `first_span` and whose frames'
        rows of this conductor start at `first_row`."""
        e, sim = self.events[i], self.sim
        return SheddingInfo(
            e.conductor, tuple(first_span + s for s in e.spans), e.t_s, e.fraction,
            e.fraction * ice_mass_kg_per_m(sim.scenario), tuple(first_row + first_span + s - 1 for s in e.spans),
            sections, (self.static_tension_N(i - 1),), (self.static_tension_N(i),),
        )  # fmt: skip

    def static_tension_N(self, i: int) -> float:
        """The section's static tension once events 0..i have shed (i = -1: as strung)."""
        sim, st = self.sim, self.sim.statics
        f = sim.forcing
        if f is None or f.U == 0.0:
            return (
                st.static_tension_N if i < 0 else float(shedding.shed_static_state(st, self.rho_after[i]).tension_N[0])
            )
        rho = np.ones(sim.scenario.line.n_spans) if i < 0 else self.rho_after[i]  # under the mean wind
        qz, qy = shedding.static_loads(st.mu, rho, f.fz0, f.fy0)
        return float(shedding.static_tension_star(st.S0, qz * qz + qy * qy, st.lengths) * st.T_ref)


def line_infos(line) -> tuple[SheddingInfo, ...]:
    """The SheddingInfo of a `LineSimulation` (one Simulation per conductor and section): each [[ice_shedding]] of
    the line once, with its rows in the joined frames and the tension sections it touches."""
    S, n_total = line.n_sections, int(line.first_span[-1])
    names = [c.name for c in line.scenario.conductors]
    out = []
    for e in line.scenario.ice_shedding:
        j = names.index(e.conductor) if names else 0
        parts = []
        for k in range(S):
            sim = line.sims[j * S + k]
            first = int(line.first_span[k])
            local = tuple(s - first for s in e.spans if 0 < s - first <= sim.scenario.line.n_spans)
            if not local:
                continue
            ev = sim.sheddings.events
            i = next(i for i, x in enumerate(ev) if (x.t_s, x.fraction, x.spans) == (e.t_s, e.fraction, local))
            parts.append(sim.sheddings.info(i, first, j * n_total, (j * S + k,)))
        out.append(
            SheddingInfo(
                e.conductor,
                tuple(e.spans),
                e.t_s,
                e.fraction,
                parts[0].shed_kg_per_m,
                tuple(r for p in parts for r in p.rows),
                tuple(s for p in parts for s in p.sections),
                tuple(x for p in parts for x in p.static_tension_before_N),
                tuple(x for p in parts for x in p.static_tension_N),
            )  # fmt: skip
        )
    return tuple(out)
