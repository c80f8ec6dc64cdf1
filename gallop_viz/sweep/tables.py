"""A sweep's tables and summary plot: one row per case of the spec, finished or not.

Columns: `case` (number in the spec's order), `case_id`, one column per swept parameter (named by its
dotted key), then `gallop_viz.sweep.result.METRICS`. A case not finished yet (interrupted sweep) has status
"pending" and empty metrics. Written as Parquet and CSV (pyarrow) and summarised in a PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from gallop_viz.sweep.result import SweepResult

if TYPE_CHECKING:
    from gallop_viz.sweep.spec import SweepSpec


def table_rows(spec: SweepSpec, result: SweepResult) -> list[dict[str, Any]]:
    """One dict per case of the spec, in the spec's order (columns as described above)."""
    out = []
    # lines of several tension sections: one peak-tension column per section, after the metrics
    extra = sorted({k for r in result.rows.values() for k in r if k.startswith("section_")}, key=_section_order)
    for c in result.cases:
        row = result.rows.get(c.case_id) or {"status": "pending", "error": ""}
        out.append(
            {"case": c.index, "case_id": c.case_id}
            | {k: c.values.get(k) for k in spec.parameters}
            | {k: row.get(k) for k in result.metrics}
            | {k: row.get(k) for k in extra}
        )
    return out


def _section_order(key: str) -> tuple[int, str]:
    parts = key.split("_")
    return (int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0, key)


def _column(values: list[Any]) -> pa.Array:
    """A typed column: bool, int64 or float64 when every present value allows it, else strings."""
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.array([None if v is None else str(v) for v in values], pa.string())


def build_table(rows: list[dict[str, Any]]) -> pa.Table:
    names = list(rows[0]) if rows else ["case"]
    return pa.table({k: _column([r.get(k) for r in rows]) for k in names})


def write_outputs(spec: SweepSpec, result: SweepResult, plot: bool = True) -> list[Path]:
    """Write results.parquet, results.csv (and summary.png) into the result folder; the paths. A stability sweep
    writes stability.parquet, stability.csv and stability.png instead (beside a time sweep's files)."""
    folder = result.folder
    rows = table_rows(spec, result)
    table = build_table(rows)
    stem = "stability" if result.stability else "results"
    files = [folder / f"{stem}.parquet", folder / f"{stem}.csv"]
    tmp = [p.with_name(f".{p.name}.tmp") for p in files]
    pq.write_table(table, tmp[0])
    pa_csv.write_csv(table, tmp[1])
    for t, p in zip(tmp, files, strict=True):
        t.replace(p)
    if plot and rows and result.stability:
        from gallop_viz.sweep.plot import save_stability_png

        png = folder / "stability.png"
        save_stability_png(spec, rows, png)
        files.append(png)
    elif plot and rows:
        from gallop_viz.sweep.plot import save_summary_png

        png = folder / "summary.png"
        save_summary_png(spec, rows, png)
        files.append(png)
    return files
