"""The `gallop` console script's entry point (pyproject.toml: `gallop = "gallop_viz.cli.launch:main"`):
`gallop_viz.cli.main`, imported when the command runs."""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    from gallop_viz.cli.main import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
