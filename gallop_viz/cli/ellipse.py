"""`gallop run ... --ellipse-png PATH`: save the galloping-ellipse figure (a RUN_OPTION_MODULES plugin
of `gallop_viz.cli.main`). The figure is `gallop_viz.analysis.galloping_plot` (matplotlib, imported
only when a figure is written)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gallop_viz.analysis.galloping import GallopingSink
from gallop_viz.sinks.base import Sink
from solver import RunInfo, RunStats
from solver.errors import InputError


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ellipse-png",
        metavar="PATH",
        help="save a PNG of each span's galloping ellipse (the (y, z) trajectory of its point of "
        "largest peak-to-peak amplitude) and of that point's motion against time",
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

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        super().end(stats, error)
        if self.frames:
            from gallop_viz.analysis.galloping_plot import save_ellipse_png

            save_ellipse_png(self, self.path)
            self.saved = self.path
            print(f"ellipse      {self.path} (galloping ellipse of each span's worst point)")


def make_sinks(args: argparse.Namespace, info: RunInfo) -> list[Sink]:
    if not getattr(args, "ellipse_png", None):
        return []
    return [EllipsePngSink(args.ellipse_png)]
