"""The `gallop` command's entry point: starts the Rerun worker process (`rerun_proc`) first when
the command line will need it, so that its imports (~1.5 s) overlap this process's, then runs
`cli.main`. Light to import: the heavy modules load after the worker is on its way."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence


def wants_rerun_worker(argv: Sequence[str]) -> bool:
    """`gallop run|replay ... --rrd PATH`, or `--viewer rerun` with a display and without --web (the
    cases `live._rerun_in_worker` sends through the worker; a wrong guess only starts it for
    nothing)."""
    if not argv or argv[0] not in ("run", "replay"):
        return False
    rrd = any(a == "--rrd" or a.startswith("--rrd=") for a in argv)
    viewer = "--viewer=rerun" in argv or any(
        a == "--viewer" and b == "rerun" for a, b in zip(argv, argv[1:], strict=False)
    )
    if viewer:
        display = sys.platform in ("darwin", "win32") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        return bool(display) and "--web" not in argv
    return rrd


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if wants_rerun_worker(argv) and "-h" not in argv and "--help" not in argv:
        from .rerun_proc import start_worker

        start_worker()
    from .cli import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
