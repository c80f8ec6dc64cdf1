"""The end-of-run summary: a Sink that watches batches of frames (numpy over each batch) plus the
solver's step-resolved stats."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from gallop_viz.analysis.clearance import ClearanceLow
from gallop_viz.analysis.galloping import FOLD_FRAMES, GallopingSink
from gallop_viz.analysis.ground import GroundLow
from gallop_viz.analysis.shedding import SheddingJumps
from gallop_viz.analysis.spacers import SpacerPeaks
from gallop_viz.analysis.towers import TowerPeaks, tower_lines
from gallop_viz.analysis.twist import TwistHistory
from gallop_viz.sinks.base import FoldingSink
from gallop_viz.sinks.drawing import rest_shape_m
from solver import RunInfo, RunStats
from solver.run.batch import FrameBatch
from solver.run.frames import section_label

#: Relative difference of the reduced model's static tension from the elastic catenary's beyond which the
#: summary says the line is outside the model's range (issue 19: 1 %).
STATICS_TOLERANCE = 0.01
#: Largest rise of the energy balance E - W_in + D_loss above its start, as a share of the motion's energy
#: E0 - E_static, beyond which the summary says the scheme made energy and its numbers are not to be trusted
#: (issue 19: 1 %; the continuous model conserves the balance exactly).
ENERGY_RISE_TOLERANCE = 0.01
#: Step changes listed in full (`RunStats.step_changes`); more are counted.
STEP_LINES = 3


class SummarySink(FoldingSink):
    """Collects geometric extremes from the frames; tension extremes and slack come from the
    solver's per-step statistics. span_table_path: where a line of many spans writes every span's
    galloping numbers (the summary shows the largest few; `galloping.MAX_SPAN_LINES`); tower_table_path the
    same for every tower's static and peak loads (`towers.tower_lines`)."""

    span_table_path: str | Path | None = None
    tower_table_path: str | Path | None = None

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.z_static = rest_shape_m(info, info.cells_per_span + 1)[1]  # static shape of every row [m]
        self.z_min = math.inf
        self.z_max = -math.inf
        self.up = 0.0  # largest displacement above the static shape [m]
        self.down = 0.0
        self.swing = 0.0
        self.rise = 0.0  # largest height of the cable above the chord between its span's two clamps [m]
        #: A rise counts beyond the reduced model's own accuracy on positions: it is first order in eps, so
        #: vertical positions carry errors of relative size eps^2, eps^2 D in metres (7 mm on the thesis line).
        self.rise_tol_m = info.eps**2 * info.sag_m
        self.began = time.perf_counter()
        self.start(FOLD_FRAMES)
        self.galloping = GallopingSink()
        self.galloping.begin(info)
        self.towers = TowerPeaks()
        self.rise_J, self.rise_t_s = 0.0, 0.0  # largest rise of E - W_in + D_loss above its start, and when
        self.ground = GroundLow(info.geometry)  # the lowest point above the ground
        self.clearance = ClearanceLow(info)  # each pair of conductors' closest approach
        self.spacers = SpacerPeaks(info)
        self.sheddings = SheddingJumps(info)  # each [[ice_shedding]]'s jump
        self.twist = TwistHistory()  # the conductor's twist ([torsion] runs)

    def _take(self, batch: FrameBatch) -> None:
        z = batch.cable_xyz[..., 2]  # (B, N, P)
        self.z_min = min(self.z_min, float(z.min()))
        self.z_max = max(self.z_max, float(z.max()))
        d = z - self.z_static
        self.up = max(self.up, float(d.max()))
        self.down = max(self.down, float(-d.min()))
        chord = z[..., :1] + (z[..., -1:] - z[..., :1]) * np.linspace(0.0, 1.0, z.shape[-1])
        self.rise = max(self.rise, float((z - chord).max()))
        if batch.string_swing_deg.size:
            self.swing = max(self.swing, float(np.abs(batch.string_swing_deg).max()))
        self.ground.add(batch)
        self.clearance.add(batch)
        self.spacers.add(batch)
        self.sheddings.add(batch)
        self.twist.add(batch)
        balance = batch.energy_J - batch.work_in_J + batch.damping_loss_J
        f0 = self.first
        i = int(np.argmax(balance))
        rise = float(balance[i]) - (f0.energy_J - float(f0.work_in_J or 0.0) + float(f0.damping_loss_J or 0.0))
        if rise > self.rise_J:
            self.rise_J, self.rise_t_s = rise, float(batch.t_s[i])
        self.galloping.write_batch(batch)
        self.towers.add(batch)

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        self._fold()
        self.stats = stats
        self.error = error

    def energy_drift(self) -> tuple[float, float, float]:
        """(the energy balance's residual E_end - E_0 - W_in + D_loss [J] (W_in: work of the wind,
        D_loss: energy taken by damping; both 0 without them), the same relative to |E_0|, and as a
        fraction of the motion's energy E_0 - E_static - nan when the run starts at rest)."""
        d = self.last.energy_J - self.first.energy_J - self.work_in_J() + self.damping_loss_J()
        motion = self.motion_energy_J()
        rel_motion = d / motion if abs(motion) > 1e-9 * abs(self.info.static_energy_J) else math.nan
        e0 = abs(self.first.energy_J)
        return d, d / e0 if e0 > 0.0 else math.nan, rel_motion  # E0 = 0: released slack from the straight chord

    def work_in_J(self) -> float:
        return float(getattr(self.last, "work_in_J", 0.0)) - float(getattr(self.first, "work_in_J", 0.0))

    def damping_loss_J(self) -> float:
        return float(getattr(self.last, "damping_loss_J", 0.0)) - float(getattr(self.first, "damping_loss_J", 0.0))

    def _tension_lines(self) -> list[str]:
        info, st = self.info, self.stats
        if not info.sections:
            T_ref = info.T_ref_N
            return [
                f"tension      static {info.static_tension_N:.1f} N{self._wind_static()}, "
                f"min {max(st.tension_min_star, 0) * T_ref:.1f} N, "
                f"peak {st.tension_max_star * T_ref:.1f} N ({st.tension_max_star / info.mu:.3f} x static)"
            ]
        out = []
        for k, sec in enumerate(info.sections):
            lo, hi = st.section_tension_min_N[k], st.section_tension_max_N[k]
            wind = f" (under the mean wind {sec.static_tension_wind_N:.1f} N)" if sec.static_tension_wind_N else ""
            spans = ", ".join(f"{x:g}" for x in sec.spans_m)
            label = section_label(sec, k)
            label = f"{label:<12s}" if len(label) < 13 else label + " "
            out.append(
                f"{label} spans {sec.first_span + 1}-{sec.first_span + sec.n_spans} ({spans} m, ruling "
                f"{sec.ruling_span_m:.1f} m): static {sec.static_tension_N:.1f} N{wind}, min {max(lo, 0.0):.1f} N, "
                f"peak {hi:.1f} N ({hi / sec.static_tension_N:.3f} x static)"
            )
        return out

    def _wind_static(self) -> str:
        t = getattr(self.info, "static_tension_wind_N", 0.0)
        return f" (under the mean wind {t:.1f} N)" if t > 0.0 else ""

    def lines(self) -> list[str]:
        self._fold()
        info, st = self.info, self.stats
        to_s = 1.0 / info.omega_ref
        out = [
            f"scenario     {info.scenario_name}: {info.description}",
            f"numerics     {info.scheme}, {info.cells_per_span} cells/span, dt = {info.dt_s:.4g} s "
            f"(dt* = {info.dt_star:.3g}), {st.steps} steps to t = {st.t_star * to_s:.4g} s, "
            f"c dt/ds <= {info.cfl_max:.3f}",
            *self._tension_lines(),
            f"displacement largest up {self.up:.3f} m, down {self.down:.3f} m from the static shape; "
            f"cable between z = {self.z_min:.3f} m and {self.z_max:.3f} m",
        ]
        if info.n_spans > 1:
            out.append(f"strings      largest swing {self.swing:.3f} deg (string length {info.string_length_m:g} m)")
        n_sl = len(st.slack_intervals_star)
        if n_sl:
            first = st.slack_intervals_star[0][0] * to_s
            out.append(
                f"slack        {st.slack_time_star * to_s:.3f} s in {n_sl} interval(s), first at t = {first:.3f} s"
            )
        else:
            out.append("slack        none")
        d, rel, rel_motion = self.energy_drift()
        motion_txt = "" if math.isnan(rel_motion) else f", {100 * rel_motion:+.1f}% of the motion's energy"
        work, loss = self.work_in_J(), self.damping_loss_J()
        balance = "" if work == 0 and loss == 0 else f"; E - E0 - work in {work:.6g} J + damping loss {loss:.6g} J"
        e0 = abs(self.first.energy_J)
        rel_txt = f"E0 = {self.first.energy_J:.6g} J" if math.isnan(rel) else f"{rel:+.3e} of |E0| = {e0:.6g} J"
        out.append(f"energy       drift {d:+.4g} J ({rel_txt}{motion_txt}){balance}")
        out += self._ground_lines()
        out += self.clearance.lines(info)
        out += self.spacers.lines()
        out += self.twist.lines()
        out += self.sheddings.lines(st)
        out += self._rise_lines()
        out += self._step_lines()
        after_tension = 2 + len(self._tension_lines())  # the galloping lines follow every tension line
        out[after_tension:after_tension] = self.galloping.lines(st, self.span_table_path)
        out += tower_lines(info, self.towers, self.tower_table_path)
        warn = []
        if st.unloaded_events:
            ev = ", ".join(f"support {k} at t = {t * to_s:.3f} s" for t, k in st.unloaded_events)
            warn.append(f"suspension string unloaded (cable pushes the clamp up): {ev}")
        if self.rise > self.rise_tol_m:
            warn.append(
                f"cable rises {self.rise:.2f} m above the chord between its supports (large amplitude, "
                "first-order model)"
            )
        if self.swing >= 90.0 - 1e-9:
            warn.append("string swing reached the string length (|delta| >= a)")
        statics = self._statics_warning()
        if statics:
            warn.append(statics)
        for w in warn:
            out.append(f"outside model {w}")
        out.append(self._wall_line())
        return out

    def _ground_lines(self) -> list[str]:
        """The cable's lowest point above the ground over the run, against the line at rest."""
        g = self.ground
        clear, t, k, x = g.clearance_m, g.t_s, g.span, g.x_m
        if not math.isfinite(clear):
            return []
        g = self.info.geometry
        rest = float(self.z_static.min()) - g.ground_z  # the deepest static sag above the ground
        return [
            f"ground       lowest point {clear:.3f} m above the ground at t = {t:.3f} s, {g.row_label(k)} at {x:.1f} m "
            f"(at rest {rest:.3f} m; attachments {-g.ground_z:g} m up)"
        ]

    def motion_energy_J(self) -> float:
        """E0 - E_static: the energy the release put into the motion (0 for a run that starts at rest)."""
        return self.first.energy_J - self.info.static_energy_J

    def energy_rise(self) -> float:
        """The largest rise of the energy balance above its start at any frame, as a share of the motion's energy
        (nan for a run that starts at rest)."""
        motion = self.motion_energy_J()
        return self.rise_J / motion if abs(motion) > 1e-9 * abs(self.info.static_energy_J) else math.nan

    def _rise_lines(self) -> list[str]:
        """The energy balance's largest rise, when any, and a warning beyond ENERGY_RISE_TOLERANCE of the motion's
        energy: the continuous model conserves the balance, so a scheme that raises it made energy."""
        rel = self.energy_rise()
        if math.isnan(rel) or rel < 1e-3:  # below 0.1 %: rounding and the forcing's quadrature, not worth a line
            return []
        out = [
            f"energy rise  largest {self.rise_J:.4g} J above E0 ({100 * rel:.2f} % of the motion's energy) at "
            f"t = {self.rise_t_s:.3f} s"
        ]
        if rel > ENERGY_RISE_TOLERANCE:
            out.append(
                f"check        the scheme made {100 * rel:.2f} % of the motion's energy by t = {self.rise_t_s:.3f} s "
                f"(more than {100 * ENERGY_RISE_TOLERANCE:g} %): its tensions from then on are not to be trusted; "
                "more cells, or --scheme modal (<= 0.4 % on the thesis's slack starts, bench/slack_energy.py)"
            )
        return out

    def _step_lines(self) -> list[str]:
        """The time steps re-chosen during the run (`solver.run.step_choice`)."""
        changes = getattr(self.stats, "step_changes", None) or []
        if not changes:
            return []
        to_s = 1.0 / self.info.omega_ref
        shown = [f"at t = {t * to_s:.3f} s to dt = {seconds(dt * to_s)} ({why})" for t, dt, why in changes[:STEP_LINES]]
        more = f"; {len(changes) - STEP_LINES} more" if len(changes) > STEP_LINES else ""
        return [f"step         cut {'; '.join(shown)}{more}"]

    def _statics_warning(self) -> str:
        """The reduced statics against the elastic catenary (RunInfo.statics_error), when off by more than
        STATICS_TOLERANCE: by how much, and why (eps = D/L, the strain, D/S of the ruling span)."""
        i = self.info
        err = float(getattr(i, "statics_error", 0.0) or 0.0)
        if abs(err) <= STATICS_TOLERANCE:
            return ""
        head = f"static tension {100 * err:+.1f} % from the elastic catenary ({i.catenary_tension_N:.6g} N"
        if i.sections:  # the numbers of the section furthest from it
            return f"{head} in the section furthest from it): the reduced model is first order in eps = D/L"
        return (
            f"{head}): the reduced model is first order in eps = D/L = {i.eps:.3g} (sag/span "
            f"{i.sag_m / i.span_m:.3f}, strain at the supports {100 * i.catenary_strain:.3g} %)"
        )

    def _wall_line(self) -> str:
        """Wall time and solver time as far as they are known: a replay measured no run; a run stopped by
        Ctrl-C summed its solver time only up to the last batch before the interrupt, or not at all."""
        st = self.stats
        if st is not None and st.wall_s > 0.0:
            wall = seconds(st.wall_s)
        else:
            took = seconds(time.perf_counter() - self.began)
            wall = f"not measured for a run (as on a replay: {took} to take its frames here)"
        solver_s = st.solver_wall_s if st is not None else 0.0
        if isinstance(self.error, KeyboardInterrupt):
            at = f"interrupted at t = {self.last.t_s:.3f} s"
            solver = (
                f"solver {seconds(solver_s)} up to the last batch, {at}"
                if solver_s > 0.0
                else f"solver time not measured: {at}"
            )
        elif solver_s > 0.0:
            solver = f"solver {seconds(solver_s)}"
        else:
            solver = "no solver time recorded"
        return f"wall time    {wall} ({solver}), {self.frames} frames"


def seconds(x: float) -> str:
    """A duration that never reads 0.00 s unless it is 0: two decimals, milliseconds below 10 ms."""
    return f"{x:.2f} s" if x >= 0.01 or x == 0.0 else f"{1e3 * x:.2g} ms"
