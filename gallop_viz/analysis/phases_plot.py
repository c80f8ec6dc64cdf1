"""The galloping-ellipse figure of a line of several conductors (`--ellipse-png` on such a run; issue 20, part 3).

One panel per span (at most MAX_PANELS): every conductor's simulated orbit at its worst point of that span (the
(y, z) trajectory, light over the whole run, full over the final window) with the empirical ellipses of each
conductor hung from its wire at rest under the mean wind (`ellipse_check.conductor_ellipses`: REA solid, Toye
dashed, CIGRE dotted, in the conductor's colour), equal axes. Below: the closest pair's distance over time against
its spacing at rest. Positions in metres in the drawing frame (y across the line, downwind +; z up).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gallop_viz.analysis.ellipse_check import LABELS, conductor_ellipses
from solver.errors import InputError

if TYPE_CHECKING:
    from gallop_viz.analysis.galloping import GallopingSink

MAX_PANELS = 3
COLORS = ("#1946aa", "#c0392b", "#16a085", "#8e44ad", "#d35400", "#2c3e50", "#7f8c8d", "#27ae60")
STYLES = {"rea": "-", "toye": "--", "cigre": ":"}


def save_phases_png(g: GallopingSink, path: str | Path, clearance=None) -> None:
    """Write the figure of a finished GallopingSink of a run of several conductors to `path` (PNG); `clearance`: the
    run's `ClearanceLow` (its pair distances over time are drawn when it kept them)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    info = g.info
    n_spans = info.geometry.n_spans
    results = g.results()  # one per row: conductor by conductor
    t, yz = g.trajectories()
    _, final = g.windows(t)
    spans = sorted(
        range(n_spans), key=lambda k: -max(results[c * n_spans + k].total_m for c in range(len(info.conductors)))
    )
    shown = sorted(spans[:MAX_PANELS])
    fig = Figure(figsize=(max(5.0 * len(shown), 8.0), 8.4), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, len(shown), height_ratios=[3, 1.4])
    wind = g.wind["wind_speed_m_s"]
    head = f"{info.scenario_name}: each conductor's orbit at its worst point and its galloping ellipses"
    head += f" - wind {wind:g} m/s along +y" if wind > 0 else " - no wind"
    fig.suptitle(head, fontsize=11)
    hung = [conductor_ellipses(info, c) for c in info.conductors]
    for j, k in enumerate(shown):
        ax = fig.add_subplot(grid[0, j])
        for c, cond in enumerate(info.conductors):
            r = results[c * n_spans + k]
            traj = yz[:, c * n_spans + k, r.worst_index]
            color = COLORS[c % len(COLORS)]
            ax.plot(traj[:, 0], traj[:, 1], color=color, lw=0.5, alpha=0.35)
            ax.plot(traj[final, 0], traj[final, 1], color=color, lw=1.4, label=f"{cond.name}: {r.total_m:.2f} m p-p")
            for method, h in hung[c].items():
                ring = h.ellipse.outline(*h.rest_m)
                ax.plot(ring[:, 0], ring[:, 1], color=color, lw=0.8, ls=STYLES[method])
        ax.plot([], [], color="k", lw=0.8, ls="-", label=" / ".join(f"{LABELS[m]} {STYLES[m]}" for m in STYLES))
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("y across the line [m] (wind ->)")
        ax.set_ylabel("z [m]")
        ax.set_title(f"span {k + 1}: orbits (final 25 % full) and ellipses", fontsize=9)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    ax = fig.add_subplot(grid[1, :])
    if clearance is not None and clearance.history:
        times, dist = (np.asarray(x) for x in zip(*clearance.history, strict=True))
        k = int(np.argmin(dist.min(axis=0)))
        ax.plot(times, dist[:, k], color="k", lw=1.0, label=f"{clearance.lows[k].name} (closest pair)")
        ax.axhline(float(clearance.static_m[k]), color="k", lw=0.8, ls="--", label="at rest")
        ax.set_ylabel("distance [m]")
        ax.legend(fontsize=7, loc="lower left")
    ax.set_xlabel("t [s]")
    ax.grid(True, lw=0.3)
    try:
        fig.savefig(Path(path), format="png")
    except OSError as exc:
        raise InputError(f"--ellipse-png {path}: cannot write: {exc.strerror}") from None
