"""argparse converters shared by the subcommands: each error names the option and its range."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def int_at_least(option: str, minimum: int) -> Callable[[str], int]:
    """An integer >= minimum, e.g. `type=int_at_least("--cells-per-span", 4)`."""

    def conv(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = None
        if n is None or n < minimum:
            raise argparse.ArgumentTypeError(f"{option} must be an integer >= {minimum}, got {text!r}")
        return n

    return conv


def finite_float(option: str, allow_zero: bool = False) -> Callable[[str], float]:
    """A finite number > 0 (or >= 0 with allow_zero)."""
    bound = ">= 0" if allow_zero else "> 0"

    def conv(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a number {bound}, got {text!r}") from None
        if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"{option} must be a finite number {bound}, got {text!r}")
        return x

    return conv


#: Output options that write a file: (option, attribute of the parsed arguments).
OUTPUT_OPTIONS = (("--csv", "csv"), ("--mcap", "mcap"), ("--rrd", "rrd"), ("--viser-record", "viser_record"))


def add_overwrite_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--overwrite", action="store_true", help="replace output files (--csv, --mcap, --rrd, ...) that exist"
    )


def refuse_existing_outputs(args: argparse.Namespace) -> None:
    """One-line InputError if an output file named on the command line exists and --overwrite was not
    given (checked before anything is opened or run: the file is left untouched)."""
    if getattr(args, "overwrite", False):
        return
    from pathlib import Path

    from solver.errors import InputError

    for option, name in OUTPUT_OPTIONS:
        value = getattr(args, name, None)
        if value and Path(value).is_file():  # "" for --mcap: a new file name is made
            raise InputError(f"{option} {value}: the file exists; give --overwrite to replace it")
