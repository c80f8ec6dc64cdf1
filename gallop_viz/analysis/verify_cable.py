"""`gallop verify cable`: work-precision study of every registered scheme against the reference.

    gallop verify cable [--fast] [--png PATH] [--scenario NAME] [--modes K]

For a scenario (default thesis-8m, t* in [0, 10]) each scheme of `solver.schemes.names()` runs at
a few resolutions (cells per span, and c dt/ds as fractions of the scheme's stability limit, taken
at the largest tension the energy allows); the thesis's own numerics (upwind, ds = 0.01,
dt* = 1e-3) run as the baseline. Against the sine-Galerkin reference (`solver.verification.reference`, K modes,
its truncation error estimated with 2K modes) each run reports

- the max tension error over the run, max_t |T - T_ref| with T = max(T*, 0) T_ref [N], sampled
  every dt* = 0.01 (every time step is chosen to divide it), absolute and relative to the
  reference's swing max T_ref - min T_ref;
- the observed order between successive resolutions, and self-convergence orders
  log2(|T_M - T_2M| / |T_2M - T_4M|) from the three finest grids;
- the energy drift max_t |E - E0| / |E0| from the frames (the thesis numerics lose 4.7% by t* = 10);
- the solver's wall time (frame building excluded), on the machine that runs the study.

A table is printed and, with --png, a log-log plot of error against wall time is written.
`bench/work_precision.py` runs the full study; --fast is the small set that CI runs.

Why the cable's observed order is below the schemes' design order: the released thesis shapes f P
(f != 1) break the equation at the supports at t = 0 (Y* = 0 there needs Y*_tt = 0, i.e.
8 f T*(0) = 8 mu; thesis-8m has f T*(0) = 0.233, mu = 0.822), so Y*_ss jumps there and a kink in
(v, w) runs in from every support and keeps reflecting. The sine coefficients then decay like
k^-3 for all time, and the tension's share of mode k like k^-4. A scheme of order p errs on mode k
by about t ds^p k^(p+1) until that saturates at O(1); summed with the k^-4 weights the tension
error goes like ds^p for p < 2 and ds^(3p/(p+1)) for p > 2: 2.25, 2.4, 2.5 for p = 3, 4, 5, and 3
in the limit - the modal scheme's K^-3 truncation. bench/work_precision.py measures it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from solver import GallopError, InputError, Simulation, load_scenario, schemes
from solver.scenario import Scenario
from solver.verification.reference import DEFAULT_MODES, ReferenceResult, reference_run

#: Output (and comparison) interval in scaled time.
DT_OUT_STAR = 0.01
#: The thesis's cable numerics (section 5.2): upwind, ds = 0.01, dt* = 1e-3.
THESIS = ("upwind", 100, 1e-3)
#: Target of issue 3: max tension error below this fraction of the swing.
TARGET_REL = 1e-4


@dataclass(frozen=True)
class StudyConfig:
    cells: tuple[int, ...]
    cfl_fractions: tuple[float, ...]
    t_end_star: float
    ref_modes: int


FULL = StudyConfig(cells=(25, 50, 100, 200, 400), cfl_fractions=(0.9, 0.45), t_end_star=10.0, ref_modes=DEFAULT_MODES)
FAST = StudyConfig(cells=(16, 32), cfl_fractions=(0.9,), t_end_star=1.0, ref_modes=48)


@dataclass
class Row:
    scheme: str
    cells: int
    cfl_fraction: float | None  # None: an explicit dt* (the thesis baseline)
    cfl: float = math.nan  # c dt/ds at the energy's tension bound
    dt_star: float = math.nan
    steps: int = 0
    err_N: float = math.nan
    rel_err: float = math.nan
    drift: float = math.nan
    wall_s: float = math.nan
    status: str = "ok"
    tension_star: np.ndarray | None = field(default=None, repr=False)
    grid_index: np.ndarray | None = field(default=None, repr=False)  # comparison-grid indices of the frames
    order: float | None = None

    @property
    def label(self) -> str:
        if self.cfl_fraction is None:
            return f"{self.scheme} (thesis)"
        return f"{self.scheme} @ {self.cfl_fraction:g} x limit"


@dataclass
class Study:
    scenario: Scenario
    config: StudyConfig
    t_star: np.ndarray
    ref: ReferenceResult
    rows: list[Row]
    self_orders: dict[str, float]

    @property
    def T_ref_N(self) -> float:
        return self.ref.statics.T_ref

    @property
    def swing_star(self) -> float:
        T = self.ref.tension_plus
        return float(T.max() - T.min())


def run_case(scenario: Scenario, row: Row, t_grid: np.ndarray, ref: ReferenceResult) -> Row:
    """Run one scheme at one resolution on the comparison grid and fill in the row."""
    t_end = float(t_grid[-1])
    try:
        base = scenario.with_overrides(scheme=row.scheme, cells_per_span=row.cells, t_end_star=t_end)
        if row.cfl_fraction is None:
            dt = row.dt_star
        else:
            probe = Simulation(base.with_overrides(cfl=row.cfl_fraction * schemes.get(row.scheme).cfl_limit))
            dt = probe.dt_star
        if dt >= DT_OUT_STAR:  # a whole number of comparison intervals per step, a frame every step
            stride, every = math.floor(dt / DT_OUT_STAR + 1e-9), 1
            dt = stride * DT_OUT_STAR
        else:  # a whole number of steps per comparison interval
            stride, every = 1, math.ceil(DT_OUT_STAR / dt - 1e-9)
            dt = DT_OUT_STAR / every
        if (len(t_grid) - 1) % stride:
            stride, every, dt = 1, 1, DT_OUT_STAR
        sim = Simulation(base.with_overrides(dt_star=dt, every_steps=every))
        frames = [(f.t_star, f.tension_star, f.energy_star) for f in sim.frames()]
    except GallopError as exc:
        row.status = f"failed: {exc}"
        return row
    t, T, E = (np.array(c) for c in zip(*frames, strict=True))
    idx = np.arange(0, len(t_grid), stride)
    if len(t) != len(idx) or not np.allclose(t, t_grid[idx], atol=1e-9):
        row.status = "failed: frames off the comparison grid"
        return row
    T_ref = ref.statics.T_ref
    dT = np.abs(np.maximum(T, 0.0) - ref.tension_plus[idx])
    swing = float(ref.tension_plus.max() - ref.tension_plus.min())
    row.cfl, row.dt_star, row.steps = sim.cfl_max, sim.dt_star, sim.n_steps
    row.err_N = float(dT.max() * T_ref)
    row.rel_err = float(dT.max() / swing) if swing > 0 else math.nan
    # relative to |E0|; a release from the straight chord has E0 = 0: relative to the motion's energy E0 - E_static
    scale = abs(E[0]) or abs(E[0] - sim.info().static_energy_J / sim.statics.energy_scale_J)
    row.drift = float(np.max(np.abs(E - E[0])) / scale)
    row.wall_s = sim.stats.solver_wall_s
    row.tension_star, row.grid_index = T, idx
    return row


def _add_orders(rows: list[Row]) -> dict[str, float]:
    """Observed order against the reference per series; self-convergence from the 3 finest grids."""
    self_orders: dict[str, float] = {}
    series: dict[str, list[Row]] = {}
    for r in rows:
        if r.cfl_fraction is not None and r.status == "ok":
            series.setdefault(r.label, []).append(r)
    for label, rs in series.items():
        rs.sort(key=lambda r: r.cells)
        for a, b in zip(rs[:-1], rs[1:], strict=True):
            if a.err_N > 0 and b.err_N > 0:
                b.order = math.log(a.err_N / b.err_N) / math.log(b.cells / a.cells)
        if len(rs) >= 3 and rs[-1].cells == 2 * rs[-2].cells == 4 * rs[-3].cells:
            common = np.intersect1d(np.intersect1d(rs[-3].grid_index, rs[-2].grid_index), rs[-1].grid_index)
            a, b, c = (np.interp(common, r.grid_index, r.tension_star) for r in rs[-3:])
            d1, d2 = np.max(np.abs(a - b)), np.max(np.abs(b - c))
            if d1 > 0 and d2 > 0:
                self_orders[label] = math.log2(d1 / d2)
    return self_orders


def run_study(
    scenario_name: str = "thesis-8m", config: StudyConfig = FULL, scheme_names: list[str] | None = None, log=None
) -> Study:
    """The whole study: reference (K and 2K modes), every scheme at every resolution, the baseline."""
    scenario = load_scenario(scenario_name)
    n = round(config.t_end_star / DT_OUT_STAR)
    t_grid = DT_OUT_STAR * np.arange(n + 1)
    if log:
        log(f"reference: {config.ref_modes} and {2 * config.ref_modes} sine modes per span ...")
    ref = reference_run(scenario, t_grid, modes=config.ref_modes, estimate_truncation=True)
    rows = [Row(s, m, f) for s in (scheme_names or schemes.names()) for f in config.cfl_fractions for m in config.cells]
    if THESIS[0] in schemes.names():
        rows.append(Row(THESIS[0], THESIS[1], None, dt_star=THESIS[2]))
    for r in rows:
        if log:
            log(f"{r.label}, {r.cells} cells ...")
        run_case(scenario, r, t_grid, ref)
    return Study(scenario, config, t_grid, ref, rows, _add_orders(rows))


def table_lines(study: Study) -> list[str]:
    """The printed report."""
    ref, T_ref = study.ref, study.T_ref_N
    trunc = ref.truncation_star if ref.truncation_star is not None else math.nan
    out = [
        f"scenario     {study.scenario.name}: t* in [0, {study.config.t_end_star:g}], "
        f"tension compared every dt* = {DT_OUT_STAR:g} as max |T - T_ref| (T = max(T*, 0) T_ref)",
        f"reference    sine-Galerkin, {ref.system.modes} modes/span, DOP853 rtol 1e-11: {ref.wall_s:.2f} s; "
        f"|T_K - T_2K| = {trunc * T_ref:.3g} N ({trunc / study.swing_star:.2g} of the swing "
        f"{study.swing_star * T_ref:.1f} N); its energy drift {ref.energy_drift:.1e}",
        "",
        f"{'scheme':26s} {'cells':>5s} {'c dt/ds':>7s} {'dt*':>9s} {'steps':>6s} {'max|dT| N':>10s} "
        f"{'/swing':>9s} {'order':>6s} {'E drift':>9s} {'wall s':>7s}",
    ]
    for r in study.rows:
        if r.status != "ok":
            out.append(f"{r.label:26s} {r.cells:5d} {r.status}")
            continue
        order = f"{r.order:6.2f}" if r.order is not None else " " * 6
        flag = "  (at reference accuracy)" if r.err_N < 3.0 * trunc * T_ref else ""
        out.append(
            f"{r.label:26s} {r.cells:5d} {r.cfl:7.3f} {r.dt_star:9.3e} {r.steps:6d} {r.err_N:10.4g} "
            f"{r.rel_err:9.2e} {order} {r.drift:9.2e} {r.wall_s:7.3f}{flag}"
        )
    out.append("")
    for label, p in study.self_orders.items():
        out.append(f"self-convergence order of {label} (3 finest grids): {p:.2f}")
    out.extend(_verdict(study))
    return out


def _verdict(study: Study) -> list[str]:
    ok = [r for r in study.rows if r.status == "ok"]
    base = next((r for r in ok if r.cfl_fraction is None), None)
    if not ok:
        return ["no run succeeded"]
    best = min(ok, key=lambda r: r.rel_err)
    lines = [f"most accurate: {best.label}, {best.cells} cells: {best.rel_err:.2e} of the swing in {best.wall_s:.3f} s"]
    if base is not None:
        faster = [r for r in ok if r.wall_s < base.wall_s]
        lines.append(
            f"thesis numerics: {base.rel_err:.2e} of the swing, energy drift {base.drift:.2e}, {base.wall_s:.3f} s"
        )
        if faster:
            b = min(faster, key=lambda r: r.rel_err)
            met = b.rel_err < TARGET_REL and b.drift < TARGET_REL
            lines.append(
                f"best in less time than the thesis numerics: {b.label}, {b.cells} cells: {b.rel_err:.2e} of the "
                f"swing, drift {b.drift:.2e}, {b.wall_s:.3f} s -> target (< {TARGET_REL:g} both) "
                f"{'met' if met else 'not met'}"
            )
    return lines


def write_png(study: Study, path: str) -> None:
    """Error against wall time (log-log), and the tension histories of the reference, the thesis
    numerics and the most accurate run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(15, 8), gridspec_kw={"width_ratios": [1.25, 1]})
    ok = [r for r in study.rows if r.status == "ok"]
    names = list(dict.fromkeys(r.scheme for r in ok))
    colours = plt.get_cmap("tab20" if len(names) > 10 else "tab10")
    fractions = sorted({r.cfl_fraction for r in ok if r.cfl_fraction is not None}, reverse=True)
    for label in dict.fromkeys(r.label for r in ok):
        rs = sorted((r for r in ok if r.label == label), key=lambda r: r.cells)
        colour = colours(names.index(rs[0].scheme) % colours.N)
        x, y = [r.wall_s for r in rs], [r.rel_err for r in rs]
        if rs[0].cfl_fraction is None:
            ax.loglog(x, y, "*", color="k", ms=12, label=label)
            continue
        first = rs[0].cfl_fraction == fractions[0]
        ax.loglog(x, y, "o-" if first else "s--", color=colour, ms=4, lw=1.2 if first else 0.8, label=label)
        if first:  # cells labels on one series per scheme keep the plot readable
            for r in rs:
                ax.annotate(str(r.cells), (r.wall_s, r.rel_err), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.axhline(TARGET_REL, color="k", ls=":", lw=1, label=f"target {TARGET_REL:g}")
    trunc = study.ref.truncation_star
    if trunc:
        ax.axhline(trunc / study.swing_star, color="grey", ls="--", lw=1, label="reference |T_K - T_2K|")
    ax.set_xlabel("solver wall time [s] (frame output excluded)")
    ax.set_ylabel("max |T - T_ref| / (max T_ref - min T_ref)")
    cfls = f"solid {fractions[0]:g}, dashed {fractions[-1]:g}" if len(fractions) > 1 else f"{fractions[0]:g}"
    ax.set_title(
        f"{study.scenario.name}, t* in [0, {study.config.t_end_star:g}]: c dt/ds = {cfls} x stability limit; "
        "labels: cells per span",
        fontsize=9,
    )
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4)
    t_s = study.t_star / study.ref.statics.omega_ref
    T_ref = study.T_ref_N
    ax2.plot(t_s, study.ref.tension_plus * T_ref, "k", lw=1.5, label="reference")
    base = next((r for r in ok if r.cfl_fraction is None), None)
    best = min(ok, key=lambda r: r.rel_err) if ok else None
    for r, style in ((base, "C3-"), (best, "C2--")):
        if r is not None:
            ax2.plot(
                t_s[r.grid_index],
                np.maximum(r.tension_star, 0.0) * T_ref,
                style,
                lw=1,
                label=f"{r.label}, {r.cells} cells",
            )
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("tension [N]")
    ax2.set_title("tension history")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_verify_cable(args: argparse.Namespace) -> int:
    if args.png:
        folder = os.path.dirname(os.path.abspath(args.png))
        if not os.path.isdir(folder):
            raise InputError(f"--png: folder {folder} does not exist")
    config = FAST if args.fast else FULL
    if args.modes is not None:
        config = StudyConfig(config.cells, config.cfl_fractions, config.t_end_star, args.modes)
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if sys.stderr.isatty() else None
    study = run_study(args.scenario, config, log=log)
    print("\n".join(table_lines(study)))
    if args.png:
        write_png(study, args.png)
        print(f"png          {args.png}")
    return 0
