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
