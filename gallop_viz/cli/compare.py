"""`gallop compare A B [--tol REL] [--tol-abs N] [--tol-disp M] [--plot PNG]` (a COMMAND_MODULES plugin).

Exit status: 0 within tolerance, 1 a tolerance exceeded (the report says which and by how much),
2 bad input (a file that cannot be read, runs that cannot be compared).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gallop_viz.analysis.compare import Series, compare, failures, plot, report_lines
from gallop_viz.cli.argtypes import finite_float


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "compare",
        help="compare two recordings' tensions and shapes; non-zero exit beyond tolerance",
        description="Align two recordings (.mcap, or .rrd from gallop's Rerun sink) in time and report "
        "the largest tension difference [N and relative to A's peak], the RMS difference, both peak "
        "tensions and the largest difference of cable positions [m]; write a PNG of both tension "
        "histories and their difference. Exit 1 when a tolerance is exceeded, 2 on bad input.",
    )
    p.add_argument("a", help="reference recording A")
    p.add_argument("b", help="recording B compared against A")
    p.add_argument(
        "--tol",
        type=finite_float("--tol", allow_zero=True),
        default=1e-6,
        metavar="REL",
        help="largest |T_B - T_A| as a fraction of A's peak tension (default 1e-6)",
    )
    p.add_argument(
        "--tol-abs", type=finite_float("--tol-abs", allow_zero=True), metavar="N", help="largest |T_B - T_A| in newtons"
    )
    p.add_argument(
        "--tol-disp",
        type=finite_float("--tol-disp", allow_zero=True),
        metavar="M",
        help="largest cable position difference [m]",
    )
    p.add_argument("--allow-partial", action="store_true", help="do not fail when the time ranges differ")
    p.add_argument("--plot", metavar="PNG", help="plot path (default: A_vs_B.png in the current folder)")
    p.add_argument("--no-plot", action="store_true", help="write no plot")
    p.set_defaults(func=cmd_compare)


def load_series(path: str | Path) -> Series:
    """A Series from an .mcap recording (or an .rrd file written by gallop's Rerun sink)."""
    p = Path(path)
    if p.suffix == ".rrd":
        from gallop_viz.rerun.rrd_series import read_rrd_series

        t, tension, geo_t, cable, twist = read_rrd_series(p)
        return Series(str(p), t, tension, geo_t, cable, twist=twist)
    from gallop_viz.recording.reader import open_recording

    rec = open_recording(p)
    geo_t, cable = rec.geometry()
    note = "" if rec.complete else rec.status
    return Series(str(p), rec.t_s, rec.tension_N, geo_t, cable if len(geo_t) else None, note, twist=rec.twist_deg)


def cmd_compare(args: argparse.Namespace) -> int:
    a, b = load_series(args.a), load_series(args.b)
    c = compare(a, b)
    lines = report_lines(c)
    if not args.no_plot:
        png = Path(args.plot) if args.plot else Path(f"{Path(args.a).stem}_vs_{Path(args.b).stem}.png")
        try:
            plot(c, png)
        except OSError as exc:
            from solver.errors import InputError

            raise InputError(f"--plot {png}: cannot write ({exc.strerror})") from None
        lines.append(f"plot         {png}")
    bad = failures(
        c, tol_rel=args.tol, tol_abs_N=args.tol_abs, tol_disp_m=args.tol_disp, allow_partial=args.allow_partial
    )
    print("\n".join(lines))
    if bad:
        for msg in bad:
            sys.stderr.write(f"gallop: compare: FAIL {msg}\n")
        return 1
    print("result       within tolerance")
    return 0
