"""The `gallop` command's entry point: starts the Rerun worker process (`rerun_proc`) first when
the command line will need it, so that its imports (~1.5 s) overlap this process's, then runs
`cli.main`. Light to import: the heavy modules load after the worker is on its way."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def wants_rerun_worker(argv: Sequence[str]) -> bool:
    """`gallop run|replay ...` whose options `live.rerun_in_worker` sends through the worker (`--rrd`,
    or `--viewer rerun` with a display and without --web), read from the raw arguments: a wrong guess
    only starts the worker for nothing."""
    if not argv or argv[0] not in ("run", "replay"):
        return False
    from gallop_viz.cli.live import rerun_in_worker  # light: no rerun, no scipy

    rrd = any(a == "--rrd" or a.startswith("--rrd=") for a in argv)
    pairs = zip(argv, argv[1:], strict=False)
    viewer = "--viewer=rerun" in argv or any(a == "--viewer" and b == "rerun" for a, b in pairs)
    args = argparse.Namespace(rrd="PATH" if rrd else None, viewer="rerun" if viewer else None, web="--web" in argv)
    return rerun_in_worker(args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if wants_rerun_worker(argv) and "-h" not in argv and "--help" not in argv:
        from gallop_viz.rerun.proc import start_worker

        start_worker()
    from gallop_viz.cli.main import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
