"""The galloping-ellipse figure (`gallop run ... --ellipse-png PATH`), drawn with matplotlib (Agg).

Top row: one panel per span (at most MAX_PANELS, the spans with the largest amplitude) with the
(y, z) trajectory of the span's worst point, grey over the whole run and coloured over the final
window (the limit cycle once it is reached), its mean position marked, equal axes, the wind
direction (+y) noted. Bottom: y and z of each shown worst point against time, the final window
shaded. Positions in metres in the drawing frame (y across the line, z up from the attachment level).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from solver.errors import InputError

if TYPE_CHECKING:
    from gallop_viz.analysis.galloping import GallopingSink

MAX_PANELS = 4
COLORS = ("#1946aa", "#c0392b", "#16a085", "#8e44ad")


def save_ellipse_png(g: GallopingSink, path: str | Path) -> None:
    """Write the figure of a finished GallopingSink to `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    results = g.results()
    t, yz = g.trajectories()
    _, final = g.windows(t)
    shown = sorted(results, key=lambda r: -r.total_m)[:MAX_PANELS]
    shown.sort(key=lambda r: r.span)
    n = len(shown)
    fig = Figure(figsize=(max(4.2 * n, 7.0), 7.6), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, n, height_ratios=[3, 2])
    wind = g.wind["wind_speed_m_s"]
    head = f"{g.info.scenario_name}: galloping ellipse of each span's worst point"
    head += f" - wind {wind:g} m/s along +y" if wind > 0 else " - no wind"
    fig.suptitle(head, fontsize=11)
    for j, r in enumerate(shown):
        ax = fig.add_subplot(grid[0, j])
        traj = yz[:, r.span - 1, r.worst_index]
        c = COLORS[j % len(COLORS)]
        ax.plot(traj[:, 0], traj[:, 1], color="#bbbbbb", lw=0.7, label="whole run")
        ax.plot(traj[final, 0], traj[final, 1], color=c, lw=1.4, label="final 25 %")
        centre = traj[final].mean(axis=0)
        ax.plot(*centre, marker="+", color="k", ms=9, label="final mean")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("y across the line [m] (wind ->)")
        ax.set_ylabel("z [m]")
        ax.set_title(
            f"span {r.span} at {r.total_at_m:.0f} m: {r.total_m:.2f} m p-p\n"
            f"vertical {r.vertical_m:.2f} m, horizontal {r.horizontal_m:.2f} m"
            + (f", {r.loops} loop(s)" if r.loops else ""),
            fontsize=9,
        )
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    ax = fig.add_subplot(grid[1, :])
    for j, r in enumerate(shown):
        traj = yz[:, r.span - 1, r.worst_index]
        c = COLORS[j % len(COLORS)]
        ax.plot(t, traj[:, 1] - traj[0, 1], color=c, lw=1.0, label=f"span {r.span}: z - z(0)")
        ax.plot(t, traj[:, 0] - traj[0, 0], color=c, lw=1.0, ls="--", label=f"span {r.span}: y - y(0)")
        if r.onset_s is not None:
            ax.axvline(r.onset_s, color=c, lw=0.8, ls=":")
    if final.any():
        ax.axvspan(float(t[final][0]), float(t[-1]), color="#eeeeee", zorder=0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("worst point's displacement [m]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, ncol=min(2 * n, 4), loc="upper left")
    try:
        fig.savefig(Path(path), format="png")
    except OSError as exc:
        raise InputError(f"--ellipse-png {path}: cannot write: {exc.strerror}") from None
