"""`gallop run ... --mcap [PATH]`: record the run to MCAP (a RUN_OPTION_MODULES plugin of cli.py).

Without PATH the recording goes to recordings/runs/SCENARIO-YYYYmmdd-HHMMSS.mcap under the
current directory (the folder is created; recordings/runs/ is ignored by git).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gallop_viz.cli.argtypes import int_at_least
from gallop_viz.cli.main import run_overrides
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import Sink
from solver import RunInfo, load_scenario
from solver.errors import InputError

DEFAULT_FOLDER = Path("recordings") / "runs"


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--mcap",
        nargs="?",
        const="",
        metavar="PATH",
        help=f"record the run to MCAP (default path: {DEFAULT_FOLDER}/SCENARIO-TIME.mcap); "
        "replay with `gallop replay`, inspect with `gallop info`, open in Foxglove",
    )
    parser.add_argument(
        "--mcap-geometry-every",
        type=int_at_least("--mcap-geometry-every", 1),
        default=1,
        metavar="N",
        help="write the cable geometry every N-th frame (scalars go out every frame; default 1)",
    )
    parser.add_argument(
        "--mcap-compression",
        choices=("none", "lz4", "zstd"),
        default="none",
        help="compress the recording's chunks: lz4 makes files ~40%% smaller for ~8 us more per frame, "
        "zstd ~55%% smaller for ~35 us more (default none: the fastest to write)",
    )


def default_path(scenario_name: str, folder: Path = DEFAULT_FOLDER) -> Path:
    """A new file name in `folder` (created) from the scenario name and the local time."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--mcap: cannot create folder {folder}: {exc.strerror}") from None
    stem = f"{Path(scenario_name).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, k = folder / f"{stem}.mcap", 1
    while path.exists():
        k += 1
        path = folder / f"{stem}-{k}.mcap"
    return path


def make_sinks(args: argparse.Namespace, info: RunInfo) -> list[Sink]:
    if args.mcap is None:
        return []
    overrides = run_overrides(args)
    scenario = load_scenario(args.scenario).with_overrides(**overrides)
    path = Path(args.mcap) if args.mcap else default_path(info.scenario_name)
    return [
        McapSink(
            path,
            scenario=scenario,
            overrides=overrides,
            command=list(sys.argv),
            geometry_every=args.mcap_geometry_every,
            compression=None if args.mcap_compression == "none" else args.mcap_compression,
            announce=True,
        )
    ]
