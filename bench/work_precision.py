"""Work-precision study of every registered cable scheme against the sine-Galerkin reference.

    python bench/work_precision.py                       # thesis-8m to t* = 10 (about 2-4 min)
    python bench/work_precision.py --slack               # also thesis-6m, thesis-15m, thesis-asym
    python bench/work_precision.py --out DIR             # where the tables and PNGs go (bench/out)

For each scenario: `gallop verify cable`'s full study (gallop_viz/verify_cable.py): every scheme at
25..400 cells per span and c dt/ds = 0.9 and 0.45 of its stability limit, plus the thesis's own
numerics (upwind, ds = 0.01, dt* = 1e-3); max tension error against the reference (256 sine modes
per span, truncation estimated with 512), energy drift and solver wall time. Writes
DIR/work_precision_<scenario>.txt (the table) and .png (error against wall time, log-log), and
prints the table. In the slack cases the reference itself converges only at about first order in
the number of modes (the slack cable's boundary layers at the supports are narrower than any
mode), which the table's |T_K - T_2K| line shows; there the study mainly checks that every scheme
stays finite with T >= 0 and reports its energy drift.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gallop_viz.analysis.verify_cable import FULL, run_study, table_lines, write_png

SLACK = ("thesis-6m", "thesis-15m", "thesis-asym")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slack", action="store_true", help="also the three slack thesis cases")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"), help="output folder")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("thesis-8m", *(SLACK if args.slack else ())):
        start = time.perf_counter()
        study = run_study(name, FULL, log=lambda msg: print(msg, file=sys.stderr, flush=True))
        lines = table_lines(study)
        lines.append(f"study wall time {time.perf_counter() - start:.0f} s")
        text = "\n".join(lines)
        print(text, flush=True)
        (out / f"work_precision_{name}.txt").write_text(text + "\n")
        write_png(study, str(out / f"work_precision_{name}.png"))
        print(f"wrote {out / f'work_precision_{name}.txt'} and .png\n", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
