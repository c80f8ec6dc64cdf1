"""`gallop run ... --mcap [PATH]`: record the run to MCAP (a RUN_OPTION_MODULES plugin of cli.py).

Without PATH the recording goes to recordings/runs/SCENARIO-YYYYmmdd-HHMMSS.mcap under the
current directory (the folder is created; recordings/runs/ is ignored by git). The recording
libraries (foxglove, protobuf) are imported by `make_sinks`, when a run records: `gallop --help`
stays light.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from gallop_viz.cli.argtypes import int_at_least
from solver.errors import InputError

if TYPE_CHECKING:
    from gallop_viz.sinks.base import Sink
    from solver import RunInfo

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
        default=None,
        metavar="N",
        help="write the cable geometry every N-th frame (default: at most 10 frames per simulated second, "
        "every frame when the frames are coarser; scalars go out every frame)",
    )
    parser.add_argument(
        "--mcap-compression",
        choices=("lz4", "zstd", "none"),
        default="lz4",
        help="compression of the recording's chunks (default lz4; zstd makes files ~20%% smaller for "
        "~10-20 us more per frame)",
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
    from gallop_viz.cli.main import run_overrides
    from gallop_viz.recording.sink import McapSink
    from solver import load_scenario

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
