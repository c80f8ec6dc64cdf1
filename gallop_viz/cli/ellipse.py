"""Galloping ellipses on the command line, two ways:

- `gallop ellipse --method rea|toye|cigre --span-m S --sag-m D --diameter-m d [--swing-deg A] [--bundle]`:
  the empirical ellipse of a span (`solver.model.ellipses`) in metres, feet in brackets (`register`,
  a COMMANDS module of `gallop_viz.cli.main`);
- `gallop run ... --ellipse-png PATH`: save the simulated galloping-ellipse figure (a
  RUN_OPTION_MODULES plugin of `gallop_viz.cli.main`). The figure is
  `gallop_viz.analysis.galloping_plot` (matplotlib, imported only when a figure is written).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from gallop_viz.analysis.clearance import ClearanceLow
from gallop_viz.analysis.galloping import GallopingSink
from gallop_viz.cli.argtypes import finite_float
from gallop_viz.sinks.base import Sink
from solver import RunInfo, RunStats
from solver.errors import InputError


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ellipse-png",
        metavar="PATH",
        help="save a PNG of each span's galloping ellipse (the (y, z) trajectory of its point of "
        "largest peak-to-peak amplitude) and of that point's motion against time; on a line of several "
        "conductors each conductor's orbit with its REA, Toye and CIGRE ellipses and the closest pair's distance",
    )


class EllipsePngSink(GallopingSink):
    """A GallopingSink that saves the figure to `path` at the end of the run (and says so)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"--ellipse-png {self.path} is a directory, give a file name")
        if not self.path.parent.exists():
            raise InputError(f"--ellipse-png {self.path}: folder {self.path.parent} does not exist")
        self.saved: Path | None = None

    def begin(self, info: RunInfo) -> None:
        super().begin(info)
        self.clearance = ClearanceLow(info, history=True) if info.conductors else None

    def _take(self, batch) -> None:
        super()._take(batch)
        if self.clearance is not None:
            self.clearance.add(batch)

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        super().end(stats, error)
        if self.frames and self.clearance is not None:
            from gallop_viz.analysis.phases_plot import save_phases_png

            save_phases_png(self, self.path, self.clearance)
            self.saved = self.path
            print(f"ellipse      {self.path} (each conductor's orbit at its worst point with its galloping ellipses)")
        elif self.frames:
            from gallop_viz.analysis.galloping_plot import save_ellipse_png

            save_ellipse_png(self, self.path)
            self.saved = self.path
            print(f"ellipse      {self.path} (galloping ellipse of each span's worst point)")


def make_sinks(args: argparse.Namespace, info: RunInfo) -> list[Sink]:
    if not getattr(args, "ellipse_png", None):
        return []
    return [EllipsePngSink(args.ellipse_png)]


# --- gallop ellipse ----------------------------------------------------------------------------------

ELLIPSE_HELP = "the empirical galloping ellipse of a span (REA/Davison, Toye, CIGRE TB 322), in metres"
#: option -> (what it is, the methods that use it); --span-m serves every method (where the ellipse applies)
_OPTIONS = {
    "--diameter-m": ("the conductor's (a bundle's subconductor's) diameter [m]", ("cigre",)),
    "--swing-deg": ("the conductor's swing from vertical under the wind [deg]", ("rea", "toye")),
    "--bundle": ("a bundle of subconductors", ("cigre",)),
}


def _swing_deg(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and 0.0 <= x < 90.0):
        raise argparse.ArgumentTypeError(f"--swing-deg must be a number in [0, 90) deg, got {text!r}")
    return x


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "ellipse",
        help=ELLIPSE_HELP,
        description="Print the empirical galloping ellipse of a span: its major and minor axes (peak to peak), "
        "how far its lower end lies below the wire at rest (along the major axis, which passes through the "
        "wire), its tilt from vertical and where along the span it applies; metres, feet in brackets. "
        "Two phases' ellipses must not touch (the phase-spacing check).",
    )
    p.add_argument(
        "--method",
        required=True,
        choices=("rea", "toye", "cigre"),
        help="rea: REA/Davison single loop (RUS Bulletin 1724E-200); toye: Toye double loop, at quarter span; "
        "cigre: CIGRE TB 322",
    )
    p.add_argument("--span-m", type=finite_float("--span-m"), metavar="S", help="span length [m] (used by toye)")
    p.add_argument("--sag-m", type=finite_float("--sag-m"), metavar="D", required=True, help="mid-span sag [m]")
    p.add_argument(
        "--diameter-m",
        type=finite_float("--diameter-m"),
        metavar="d",
        help="conductor diameter [m], a bundle's subconductor's (used by cigre)",
    )
    p.add_argument(
        "--swing-deg",
        type=_swing_deg,
        metavar="A",
        help="the conductor's swing from vertical under the wind, 0 to < 90 deg (rea, toye tilt the ellipse by "
        "half of it; default 0)",
    )
    p.add_argument("--bundle", action="store_true", help="a bundle of subconductors (used by cigre)")
    p.set_defaults(func=cmd_ellipse)


def _m_ft(x_m: float) -> str:
    from solver.model.ellipses import FOOT_M

    return f"{x_m:.3f} m ({x_m / FOOT_M:.2f} ft)"


def ellipse_lines(args: argparse.Namespace) -> list[str]:
    """The lines `gallop ellipse` prints (InputError for a missing or unusable input)."""
    from solver.model.ellipses import METHODS, galloping_ellipse

    method = args.method
    if method == "toye" and args.span_m is None:
        raise InputError("--method toye needs --span-m (the span length [m])")
    if method == "cigre" and args.diameter_m is None:
        raise InputError("--method cigre needs --diameter-m (the conductor's diameter [m])")
    swing = 0.0 if args.swing_deg is None else args.swing_deg
    e = galloping_ellipse(
        method, sag_m=args.sag_m, span_m=args.span_m, diameter_m=args.diameter_m, swing_deg=swing, bundle=args.bundle
    )
    name = METHODS[method][0] + (", bundle" if args.bundle and method == "cigre" else "")
    if e.tilt_deg > 0:
        tilt = f"{e.tilt_deg:.2f} deg from vertical, upper end upwind (half the swing of {swing:g} deg)"
    else:
        tilt = "0 deg (upright)" + (" - CIGRE TB 322 draws no tilt" if method == "cigre" else "")
    where = "quarter span (one loop on each half span)" if e.at_fraction_of_span == 0.25 else "mid-span"
    if args.span_m is not None:
        where += f", {e.at_fraction_of_span * args.span_m:.1f} m from a tower"
    lines = [
        f"method       {name}",
        f"major axis   {_m_ft(e.major_m)}",
        f"minor axis   {_m_ft(e.minor_m)}",
        f"lower end    {_m_ft(e.lower_end_below_rest_m)} below the wire at rest",
        f"tilt         {tilt}",
        f"applies at   {where}",
    ]
    given = {"--diameter-m": args.diameter_m is not None, "--swing-deg": args.swing_deg is not None}
    given["--bundle"] = args.bundle
    unused = [opt for opt, (_, users) in _OPTIONS.items() if given[opt] and method not in users]
    if unused:
        lines.append(f"not used     {', '.join(unused)} (not an input of the {method} method)")
    return lines


def cmd_ellipse(args: argparse.Namespace) -> int:
    print("\n".join(ellipse_lines(args)))
    return 0
