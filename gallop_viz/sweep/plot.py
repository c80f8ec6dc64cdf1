"""The sweep's summary figure (`OUTPUT/summary.png`), matplotlib (Agg).

Against the plot parameter (wind speed when swept, else the first swept parameter; text values are
placed as categories): top, the largest peak-to-peak amplitude of any cable point [m]; middle, the
peak and the minimum horizontal tension [N] (the static tension dashed); bottom, the slack time [s].
With a second swept parameter the points are coloured by it. Failed cases are red crosses on the
axis, so what did not run is visible too.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gallop_viz.sweep.spec import SweepSpec


def plot_parameter(spec: SweepSpec) -> str | None:
    """The parameter to plot against: wind speed when swept, else the first swept parameter."""
    params = spec.parameters
    for key in params:
        if key.endswith("speed_m_s"):
            return key
    return params[0] if params else None


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positions(values: list[Any]) -> tuple[list[float], list[str] | None]:
    """x positions of the values: the numbers themselves, or category indices (with their labels)."""
    if all(is_number(v) for v in values):
        return [float(v) for v in values], None
    labels = sorted({str(v) for v in values})
    return [float(labels.index(str(v))) for v in values], labels


def save_summary_png(spec: SweepSpec, rows: list[dict[str, Any]], path: str | Path) -> None:
    """Write the summary figure of a sweep's table rows (`gallop_viz.sweep.tables.table_rows`) to `path`."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    key = plot_parameter(spec)
    others = [k for k in spec.parameters if k != key]
    colour_key = others[0] if others else None
    xs, labels = _positions([r.get(key) for r in rows])
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok"]
    bad = [i for i, r in enumerate(rows) if r["status"] == "error"]

    fig = Figure(figsize=(8.0, 9.0), dpi=100, layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    colour = None
    if colour_key is not None and ok and all(is_number(rows[i].get(colour_key)) for i in ok):
        colour = [float(rows[i][colour_key]) for i in ok]
    panels = (
        (axes[0], [("max_amplitude_m", "o", "largest peak-to-peak")], "amplitude [m]"),
        (axes[1], [("peak_tension_N", "o", "peak"), ("min_tension_N", "v", "minimum")], "horizontal tension [N]"),
        (axes[2], [("slack_time_s", "o", "slack time")], "slack time [s]"),
    )
    scatter = None
    for ax, series, ylabel in panels:
        for col, marker, label in series:
            pts = [(xs[i], rows[i][col], c) for i, c in zip(ok, colour or [None] * len(ok), strict=True)]
            pts = [p for p in pts if is_number(p[1])]
            if not pts:
                continue
            kw = {"c": [p[2] for p in pts], "cmap": "viridis"} if colour is not None else {}
            scatter = ax.scatter([p[0] for p in pts], [p[1] for p in pts], marker=marker, s=22, label=label, **kw)
        if bad:
            ax.scatter([xs[i] for i in bad], [0.0] * len(bad), marker="x", color="#c0392b", s=40, label="failed")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if len(ax.get_legend_handles_labels()[0]) > 1:
            ax.legend(loc="best", fontsize=8)
    static = [rows[i]["static_tension_N"] for i in ok if is_number(rows[i].get("static_tension_N"))]
    if static and max(static) - min(static) <= 1e-9 * max(static):
        axes[1].axhline(static[0], color="grey", ls="--", lw=1, label="static")
    elif static and len(static) == len(ok):  # it changes with the swept parameters
        pts = sorted((xs[i], rows[i]["static_tension_N"]) for i in ok)
        axes[1].plot(*zip(*pts, strict=True), color="grey", ls="--", lw=1, marker=".", label="static")
    if static:
        axes[1].legend(loc="best", fontsize=8)
    if colour is not None and scatter is not None:
        fig.colorbar(scatter, ax=list(axes), label=colour_key, shrink=0.6)
    if labels is not None:
        axes[-1].set_xticks(range(len(labels)), labels, rotation=20)
    axes[-1].set_xlabel(key)
    n_ok, n_bad = len(ok), len(bad)
    pending = len(rows) - n_ok - n_bad
    title = f"sweep of {spec.base_name}: {n_ok} ok, {n_bad} failed"
    fig.suptitle(title + (f", {pending} not run" if pending else ""))
    fig.savefig(path)


def save_stability_png(spec: SweepSpec, rows: list[dict[str, Any]], path: str | Path) -> None:
    """A stability sweep's figure: the largest growth rate [1/s] of each case against the plot parameter (coloured by
    a second swept parameter), zero dashed (above it the line gallops); failed cases as red crosses."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    key = plot_parameter(spec)
    others = [k for k in spec.parameters if k != key]
    colour_key = others[0] if others else None
    xs, labels = _positions([r.get(key) for r in rows])
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok" and is_number(r.get("max_growth_rate_1_s"))]
    bad = [i for i, r in enumerate(rows) if r["status"] == "error"]
    fig = Figure(figsize=(8.0, 4.5), dpi=100, layout="constrained")
    ax = fig.subplots()
    kw: dict[str, Any] = {}
    if colour_key is not None and ok and all(is_number(rows[i].get(colour_key)) for i in ok):
        kw = {"c": [float(rows[i][colour_key]) for i in ok], "cmap": "viridis"}
    pts = ax.scatter([xs[i] for i in ok], [rows[i]["max_growth_rate_1_s"] for i in ok], s=12, label="largest", **kw)
    if bad:
        ax.scatter([xs[i] for i in bad], [0.0] * len(bad), marker="x", color="#c0392b", s=40, label="failed")
    ax.axhline(0.0, color="grey", ls="--", lw=1)
    ax.set_ylabel("largest growth rate [1/s]")
    ax.grid(True, alpha=0.3)
    if kw:
        fig.colorbar(pts, ax=ax, label=colour_key, shrink=0.8)
    if labels is not None:
        ax.set_xticks(range(len(labels)), labels, rotation=20)
    ax.set_xlabel(key)
    grow = sum(1 for i in ok if rows[i]["max_growth_rate_1_s"] > 0.0)
    fig.suptitle(f"stability sweep of {spec.base_name}: {len(ok)} ok ({grow} growing), {len(bad)} failed")
    fig.savefig(path)
