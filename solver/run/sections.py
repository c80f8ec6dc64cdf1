"""A line of several tension sections (docs/sections.md): one `Simulation` per section, in lockstep.

Strain (dead-end) towers hold the cable directly, so the sections share no tension and no motion:
each is the reduced model of its own spans with its own horizontal tension and scales (T_ref,
omega_ref differ). They run with one time step in seconds - the smallest that every section's
stability allows - and the same output steps, and their frames are joined into one frame of the
whole line (x measured from the first tower). `Simulation(scenario)` builds this class for a scenario
with more than one section, so every caller (CLI, sweeps, recordings) handles both alike.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from solver.errors import SimulationError
from solver.run import shedding_run, step_loop
from solver.run.batch import FrameBatch, batched
from solver.run.clearance import pair_clearance
from solver.run.frames import (
    ConductorInfo,
    ConductorPlace,
    Frame,
    LineGeometry,
    RunInfo,
    SectionInfo,
    SpacerInfo,
    section_name,
)
from solver.run.simulation import DEFAULT_EVERY_S, RunStats, Simulation
from solver.run.spacers import SpacerLinks
from solver.scenario import Scenario


class LineSimulation:
    """One run of a line of several tension sections. Same interface as `Simulation`: `info()`,
    `frames()` (once), `stats` (in the first section's scaled units, like its RunInfo), `geometry`."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        alone = scenario.conductor_scenarios  # each conductor alone: the same spans and sections
        self.n_sections = len(alone[0].sections)
        subs = [a.section_scenario(k) for a in alone for k in range(self.n_sections)]  # conductor by conductor
        probes = [Simulation(s) for s in subs]
        self.dt_s = min(p.dt_s for p in probes)
        first = probes[0]
        t_end_s = first.statics.seconds(first.t_end_star)
        self.n_steps = max(1, math.ceil(t_end_s / self.dt_s - 1e-9))
        out = scenario.output
        if out.every_steps is not None:
            self.every_steps = out.every_steps
        else:
            every_s = out.every_s if out.every_s is not None else DEFAULT_EVERY_S
            self.every_steps = max(1, round(every_s / self.dt_s))
        self.sims = []
        for s, p in zip(subs, probes, strict=True):
            dt_star = p.statics.t_star(self.dt_s)
            ov = {"dt_star": dt_star, "t_end_star": self.n_steps * dt_star, "every_steps": self.every_steps}
            self.sims.append(Simulation(s.with_overrides(**ov)))
        # a section released slack cuts its step at once (`step_choice`): its frames keep the line's times
        t_end = self.dt_s * self.n_steps
        assert all(abs(s.dt_s * s.n_steps - t_end) <= 1e-9 * t_end for s in self.sims)
        self.statics = self.sims[0].statics
        self.dt_star = self.sims[0].dt_star
        own = self.sims[: self.n_sections]  # the first conductor's sections
        spans = np.concatenate([s.scenario.line.span_lengths_m for s in own])
        strain = np.zeros(spans.size + 1, dtype=bool)
        self.first_span = np.cumsum([0] + [s.scenario.line.n_spans for s in own])
        strain[self.first_span] = True
        places = tuple(
            ConductorPlace(c.name, c.attach_y_m, c.attach_z_m, c.scenario.line.string_length,
                           c.scenario.section.iced_diameter_m, c.earth_wire)
            for c in scenario.conductors
        )  # fmt: skip
        self.geometry = LineGeometry.from_spans(
            spans, scenario.line.string_length, strain, scenario.attachment_height_m, places
        )
        x0 = self.geometry.tower_top[self.first_span[:-1], 0]
        offsets = [(0.0, 0.0)] if not places else [(c.attach_y_m, c.attach_z_m) for c in places]
        #: each simulation's shift from its own frame (x from its first tower, z from its attachments) to the line's
        self.shift = [np.array([x, y, z]) for y, z in offsets for x in x0]
        self.stats = RunStats()
        self.links = None
        if scenario.spacers:
            self.links = SpacerLinks(scenario, self.sims, self.n_sections, self.first_span)

    def _spacer_infos(self) -> tuple[SpacerInfo, ...]:
        if self.links is None:
            return ()
        return tuple(
            SpacerInfo(sp.a, sp.b, sp.span, sp.position_m, length)
            for sp, length in zip(self.scenario.spacers, self.links.L0, strict=True)
        )

    def _conductor_name(self, i: int) -> str:
        return self.scenario.conductors[i // self.n_sections].name if self.scenario.conductors else ""

    def _section_number(self, i: int) -> int:
        """Simulation i's section number along its conductor (from 1; 0 on a line of one section)."""
        return (i % self.n_sections) + 1 if self.n_sections > 1 else 0

    # -- header ---------------------------------------------------------------------------------
    def info(self) -> RunInfo:
        infos = [s.info() for s in self.sims]
        S = self.n_sections
        sections = tuple(
            SectionInfo(
                first_span=int(self.first_span[k % S]),
                n_spans=i.n_spans,
                spans_m=tuple(float(x) for x in s.scenario.line.span_lengths_m),
                ruling_span_m=i.span_m,
                sag_m=i.sag_m,
                static_tension_N=i.static_tension_N,
                T_ref_N=i.T_ref_N,
                omega_ref=i.omega_ref,
                dt_star=i.dt_star,
                static_tension_wind_N=i.static_tension_wind_N,
                conductor=self._conductor_name(k),
                number=self._section_number(k),
            )
            for k, (i, s) in enumerate(zip(infos, self.sims, strict=True))
        )
        conductors = tuple(
            ConductorInfo(
                name=c.name, attach_y_m=c.attach_y_m, attach_z_m=c.attach_z_m, earth_wire=c.earth_wire,
                mass_kg_per_m=c.scenario.line.m, EA_N=c.scenario.line.EA, diameter_m=c.scenario.section.iced_diameter_m,
                sag_m=infos[j * S].sag_m,
                static_tension_N=max(i.static_tension_N for i in infos[j * S : (j + 1) * S]),
                static_tension_wind_N=max(i.static_tension_wind_N for i in infos[j * S : (j + 1) * S]),
                first_section=j * S, n_sections=S, conductor=c.scenario.section.conductor,
                swing_deg=_swing_deg(infos[j * S]),
            )
            for j, c in enumerate(self.scenario.conductors)
        )  # fmt: skip
        head = infos[0]
        return replace(
            head,
            scenario_name=self.scenario.name,
            description=self.scenario.description,
            scenario_source=self.scenario.source,
            n_spans=int(self.geometry.n_spans),
            static_energy_J=sum(i.static_energy_J for i in infos),
            initial_energy_J=sum(i.initial_energy_J for i in infos),
            tension_bound_N=max(i.tension_bound_N for i in infos),
            **max(  # the section whose statics are furthest from its elastic catenary
                ({k: getattr(i, k) for k in ("catenary_tension_N", "catenary_strain", "statics_error")} for i in infos),
                key=lambda d: abs(d["statics_error"]),
            ),
            cfl_max=max(i.cfl_max for i in infos),
            span_sags_m=tuple(x for i in infos for x in i.span_sags_m),
            geometry=self.geometry,
            sections=sections,
            conductors=conductors,
            spacers=self._spacer_infos(),
            sheddings=shedding_run.line_infos(self),
            twist=any(s.twist is not None for s in self.sims),
            **{
                key: tuple(map(tuple, self._towers([np.array(getattr(i, key)) for i in infos]).tolist()))
                for key in ("static_tower_load_N", "static_tower_load_wind_N")
                if all(getattr(i, key) for i in infos)
            },
        )

    # -- frames ---------------------------------------------------------------------------------
    def _join(self, parts: list[Frame]) -> Frame:
        head = parts[0]
        T_N = np.array([f.tension_N for f in parts])
        T_star = np.array([f.tension_star for f in parts])
        k = int(np.argmax(T_N))
        shift = self.shift
        cable = np.concatenate([f.cable_xyz + d for f, d in zip(parts, shift, strict=True)])
        pivots = np.concatenate([f.string_pivot_xyz + d for f, d in zip(parts, shift, strict=True)])
        ends = np.concatenate([f.string_end_xyz + d for f, d in zip(parts, shift, strict=True)])
        energy = sum(f.energy_J for f in parts)
        loss, links = sum(f.damping_loss_J for f in parts), None
        if self.links is not None:  # the energy the links took out of the motion joins the damping loss
            loss += self.links.loss_J
            links = self.links.force_N.copy()
        return Frame(
            step=head.step,
            t_s=head.t_s,
            t_star=head.t_star,
            tension_N=float(T_N[k]),
            tension_star=float(T_star[k]),
            energy_J=energy,
            energy_star=energy / self.statics.energy_scale_J,
            slack=bool(any(f.slack for f in parts)),
            cable_xyz=cable,
            string_pivot_xyz=pivots,
            string_end_xyz=ends,
            string_swing_deg=np.concatenate([f.string_swing_deg for f in parts]),
            support_pull_N=np.concatenate([f.support_pull_N for f in parts]),
            y_drift_star=max(f.y_drift_star for f in parts),
            work_in_J=sum(f.work_in_J for f in parts),
            damping_loss_J=loss,
            section_tension_N=T_N,
            section_tension_star=T_star,
            tower_load_N=self._towers([f.tower_load_N for f in parts]),
            spacer_force_N=links,
            twist_deg=_twist(parts),
        )

    def _towers(self, parts: list[np.ndarray]) -> np.ndarray:
        """The sections' tower loads joined along the line (a strain tower between two sections carries the end
        of each: its longitudinal load is the difference of their tensions), summed over the conductors."""
        S, total = self.n_sections, None
        for c in range(len(parts) // S):
            out = parts[c * S].copy()
            for p in parts[c * S + 1 : (c + 1) * S]:
                out[-1] += p[0]
                out = np.concatenate([out, p[1:]])
            total = out if total is None else total + out
        return total

    def batches(self, size: int = 256) -> Iterator[FrameBatch]:
        """The joined frames in batches of at most `size` (`solver.run.batch`); on a line of several conductors
        with the distance of every pair of them (`clearance_m`, taken a batch at once)."""
        for batch in batched(self._frames(), size):
            if self.geometry.conductors:
                batch = replace(batch, clearance_m=pair_clearance(batch.cable_xyz, self.geometry)[0])
            yield batch

    def frames(self) -> Iterator[Frame]:
        """The frames of `batches`."""
        for batch in self.batches():
            yield from batch.frames()

    def _frames(self) -> Iterator[Frame]:
        """The joined frames of every section; `stats` is merged when the run ends (also by an error or
        an early close), as the sections' own stats are complete then."""
        try:
            if self.links is None:
                for parts in zip(*[s.frames() for s in self.sims], strict=True):  # the same steps: else a bug
                    yield self._join(list(parts))
            else:
                yield from self._coupled_frames()
        finally:
            self._merge_stats()

    def _coupled_frames(self) -> Iterator[Frame]:
        """The frames of conductors joined by spacers: every simulation's per-step loop in lockstep, the spacers'
        impulses after each step (`solver.run.spacers`)."""
        gens = [step_loop.frames(s, coupled=True) for s in self.sims]
        steps = 0
        for items in zip(*gens, strict=True):
            if all(x is step_loop.STEPPED for x in items):
                steps += 1
                self.links.act(self.dt_s, steps * self.dt_s)
                continue
            if any(x is step_loop.STEPPED for x in items):
                raise SimulationError("the conductors joined by spacers went out of step (a bug)")
            yield self._join(list(items))

    def _merge_stats(self) -> None:
        """stats of the whole line in the first section's units: tensions as T / T_ref of section 1,
        times as t* of section 1; unloaded supports as tower indices of the whole line."""
        st0 = self.statics
        out = RunStats()
        subs = [s.stats for s in self.sims]
        out.steps = subs[0].steps
        out.t_star = subs[0].t_star
        peaks, lows = [], []
        intervals: list[list[float]] = []
        for k, (sim, st) in enumerate(zip(self.sims, subs, strict=True)):
            T_ref, scale = sim.statics.T_ref, st0.omega_ref / sim.statics.omega_ref
            if st.tension_max_star > -math.inf:
                peaks.append(st.tension_max_star * T_ref)
                lows.append(st.tension_min_star * T_ref)
            intervals += [[a * scale, b * scale] for a, b in st.slack_intervals_star]
            first = int(self.first_span[k % self.n_sections])
            out.unloaded_events += [(t * scale, first + j) for t, j in st.unloaded_events]
            label = section_name(self._conductor_name(k), self._section_number(k))
            out.step_changes += [(t * scale, dt * scale, f"{label}: {why}") for t, dt, why in st.step_changes]
            out.sheddings += st.sheddings
            # coupled loops interleave, so each one's clock runs through the others' steps: their longest is the run's
            out.solver_wall_s = (
                max(out.solver_wall_s, st.solver_wall_s) if self.links else out.solver_wall_s + st.solver_wall_s
            )
        if peaks:
            out.tension_max_star = max(peaks) / st0.T_ref
            out.tension_min_star = min(lows) / st0.T_ref
        out.section_tension_max_N = peaks
        out.section_tension_min_N = lows
        out.slack_intervals_star = _union(intervals)
        out.unloaded_events.sort()
        out.step_changes.sort()
        for name in ("steps", "t_star", "tension_min_star", "tension_max_star", "slack_intervals_star",
                     "unloaded_events", "step_changes", "solver_wall_s", "section_tension_max_N",
                     "section_tension_min_N", "sheddings"):  # fmt: skip
            setattr(self.stats, name, getattr(out, name))  # in place: sinks hold this object


def _swing_deg(info: RunInfo) -> float:
    """The sag plane's swing under the mean wind [deg]: atan(transverse / vertical) of the static load on the first
    tower (0 without wind)."""
    if not info.static_tower_load_wind_N:
        return 0.0
    vertical, _, transverse = info.static_tower_load_wind_N[0]
    return math.degrees(math.atan2(transverse, vertical))


def _union(intervals: list[list[float]]) -> list[list[float]]:
    """Merge overlapping [a, b] intervals (slack anywhere on the line)."""
    out: list[list[float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def simulate(scenario: Scenario) -> Simulation | LineSimulation:
    """The run of a scenario: a `Simulation` for one tension section, a `LineSimulation` (one Simulation
    per section, in lockstep) for several. Iterate its `batches()` or `frames()` once."""
    return LineSimulation(scenario) if scenario.more_sections or scenario.conductors else Simulation(scenario)


def _twist(parts: list[Frame]) -> np.ndarray | None:
    """(largest |twist| of any part, the first part's mid-span twist of its span 1) [deg]; None without twist."""
    twists = [f.twist_deg for f in parts if f.twist_deg is not None]
    if not twists:
        return None
    return np.array([max(float(t[0]) for t in twists), float(twists[0][1])])
