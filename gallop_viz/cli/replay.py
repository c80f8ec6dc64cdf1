"""`gallop replay FILE.mcap [--viewer rerun|viser] [--rrd OUT] [--speed X]` and `gallop replay FILE.rrd`.

A recording is fed through the same sinks as a live run: the viewer options and sinks come from
the live-viewer plugin (`gallop_viz.cli.live`: `add_run_arguments` / `make_sinks`), so a replay
shows the same scene and plots with the same pacing controls. The end-of-run summary is printed
from the recorded frames and, when the writer closed the file, its step-resolved statistics.
An .rrd file is handed to the Rerun viewer as it is. The reader and the sinks are imported when the
command runs, not when the CLI starts.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from gallop_viz.cli.argtypes import add_overwrite_argument, refuse_existing_outputs
from solver.errors import InputError

if TYPE_CHECKING:
    from gallop_viz.recording.reader import Recording
    from gallop_viz.sinks.base import Sink
    from solver import Frame

LIVE_MODULE = "gallop_viz.cli.live"


def _live():
    """The live-viewer plugin, or None while it is not installed."""
    try:
        return importlib.import_module(LIVE_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name != LIVE_MODULE:
            raise
        return None


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay",
        help="replay a recording (.mcap) through the live viewers, or open an .rrd in Rerun",
        description="Replay an MCAP recording made by `gallop run --mcap` through the same sinks as a "
        "live run (Rerun or Viser viewer, .rrd file, CSV) and print the run's summary; "
        "`gallop replay FILE.rrd` opens an .rrd file in the Rerun viewer.",
    )
    p.add_argument("file", help="a .mcap recording, or an .rrd file")
    p.add_argument("--csv", metavar="PATH", help="write one row per recorded frame, as `gallop run --csv`")
    add_overwrite_argument(p)
    live = _live()
    if live is not None:
        live.add_run_arguments(p)
    p.set_defaults(func=cmd_replay, no_progress=True)


def replay(rec: Recording, sinks: list[Sink]) -> Iterator[Frame]:
    """Feed a recording's frames through sinks (begin/write/end as in a live run)."""
    from gallop_viz.sinks.base import run_to_sinks

    return run_to_sinks(rec.info, rec.frames(), sinks, rec.stats())


def _open_rrd(path: Path) -> int:
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(exe).exists():
        raise InputError("the Rerun viewer (`rerun`, from rerun-sdk) is not installed")
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform == "darwin":
        cmd = [exe, str(path)]
    else:  # no display: serve the web viewer on loopback
        cmd = [exe, "--serve-web", "--bind", "127.0.0.1", str(path)]
        print(f"no display: serving {path} in Rerun's web viewer on 127.0.0.1 (Ctrl-C to stop)")
    proc = subprocess.Popen(cmd, start_new_session=True)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        os.killpg(proc.pid, 15)
        proc.wait()
        return 130


#: Options that an .rrd replay cannot honour (the file opens in the Rerun viewer as it is): (option, attribute,
#: value when not given).
RRD_REFUSED = (
    ("--csv", "csv", None),
    ("--rrd", "rrd", None),
    ("--viser-record", "viser_record", None),
    ("--close-when-done", "close_when_done", False),
    ("--speed", "speed", None),
    ("--rerun-every", "rerun_every", 1),
    ("--exaggerate", "exaggerate", None),
    ("--port", "port", None),
)


def cmd_replay(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if path.suffix == ".rrd":
        given = [opt for opt, name, unset in RRD_REFUSED if getattr(args, name, unset) not in (unset, "")]
        if getattr(args, "viewer", None) not in (None, "rerun"):
            given.append("--viewer viser")
        if given:
            raise InputError(
                f"{path} is an .rrd file: it opens in the Rerun viewer as it is, which cannot honour "
                f"{', '.join(given)} (replay the run's .mcap recording for those)"
            )
        return _open_rrd(path)
    refuse_existing_outputs(args)
    from gallop_viz.analysis.summary import SummarySink
    from gallop_viz.recording.reader import open_recording
    from gallop_viz.sinks.base import CsvSink

    rec = open_recording(path)
    if not rec.complete:
        sys.stderr.write(f"gallop: warning: {path}: {rec.describe_end()}; replaying what it holds\n")
    if not rec.scalars:
        raise InputError(f"{path}: holds no frames to replay")
    summary = SummarySink()
    sinks: list[Sink] = [summary]
    if args.csv:
        sinks.append(CsvSink(args.csv))
    live = _live()
    if live is not None:
        args.scenario = str(path)  # for plugins that name their output after the scenario
        sinks.extend(live.make_sinks(args, rec.info))
    interrupted = False
    try:
        try:
            for _ in replay(rec, sinks):
                pass
            for sink in sinks:  # files finished beside the replay (the Rerun worker's .rrd)
                sink.wait()
        except KeyboardInterrupt:
            interrupted = True
        if summary.frames:
            print("\n".join(summary.lines()))
        if args.csv:
            print(f"csv          {args.csv} ({summary.frames} rows)")
    finally:
        if live is not None:
            live.after_run(args)
    return 130 if interrupted else 0
