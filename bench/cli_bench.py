"""How long the `gallop` command takes as a user starts it: whole processes, timed from outside.

    python bench/cli_bench.py                      # this checkout, 7 runs of each command
    python bench/cli_bench.py --runs 11 --ref /work/ref   # and the same commands on another checkout

Times, as separate processes started by this script (the console script's entry point, read from the
checkout's pyproject.toml, run by this Python with PYTHONPATH set to the checkout):

    gallop --help                 target: within 2x `python -c "import numpy"`
    gallop scenarios              target: within 2x `python -c "import numpy"`
    gallop info REC.mcap          target: within 2x `python -c "import numpy"` (REC recorded first)
    gallop run thesis-8m          target: within 2x `python -c "import numba"` (warm numba cache)

and, beside the baselines, a script that calls one trivial cached njit function: what any program that
runs cached numba code pays before its own work.

Every command runs once first (numba's cache, the page cache), then the commands and the two
baselines are interleaved N times (a busy machine slows all of them alike); the table gives the
median and the smallest wall time of each and the median's ratio to its baseline's median. Not part
of the test suite; a few seconds a run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def entry_point(root: Path) -> str:
    """`python -c` code that runs the checkout's `gallop` console script."""
    scripts = tomllib.loads((root / "pyproject.toml").read_text())["project"]["scripts"]
    module, func = scripts["gallop"].split(":")
    return f"import sys; from {module} import {func}; sys.exit({func}())"


def timed(argv: list[str], root: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(root))
    t = time.perf_counter()
    done = subprocess.run(argv, cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[2:])} failed ({done.returncode}): {done.stderr.strip()[-300:]}")
    return wall


def commands(root: Path, recording: Path | None) -> dict[str, tuple[list[str], str]]:
    """name -> (argv, baseline name)."""
    gallop = [sys.executable, "-c", entry_point(root)]
    out = {
        "gallop --help": ([*gallop, "--help"], "import numpy"),
        "gallop scenarios": ([*gallop, "scenarios"], "import numpy"),
        "gallop run thesis-8m": ([*gallop, "run", "thesis-8m", "--no-progress"], "import numba"),
    }
    if recording is not None:
        out["gallop info REC.mcap"] = ([*gallop, "info", str(recording)], "import numpy")
    return out


def record(root: Path, folder: Path) -> Path | None:
    """A recording of thesis-8m made by the checkout itself (its own format), or None if it cannot."""
    path = folder / f"{root.name}.mcap"
    argv = [sys.executable, "-c", entry_point(root), "run", "thesis-8m", "--no-progress", "--mcap", str(path)]
    try:
        timed(argv, root)
    except RuntimeError as exc:
        print(f"# no recording for `gallop info` on {root}: {exc}")
        return None
    return path


def njit_probe(folder: Path) -> Path:
    """A script that imports numba and calls one trivial function compiled with cache=True: the floor of any
    program that runs cached numba code (numba loads its type registries, and scipy's BLAS, at the first
    call), to read `gallop run`'s figure against."""
    path = folder / "njit_probe.py"
    path.write_text("import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n\n\nf(1)\n")
    return path


def measure(root: Path, runs: int, folder: Path) -> tuple[dict[str, list[float]], dict[str, tuple[list[str], str]]]:
    """(wall times of every command and baseline, the commands)."""
    cmds = commands(root, record(root, folder))
    base = {
        "import numpy": [sys.executable, "-c", "import numpy"],
        "import numba": [sys.executable, "-c", "import numba"],
        "one cached njit call": [sys.executable, str(njit_probe(folder))],
    }
    every = {**{k: v for k, (v, _) in cmds.items()}, **base}
    for argv in every.values():  # warm: numba's cache, the page cache
        timed(argv, root)
    times: dict[str, list[float]] = {k: [] for k in every}
    for _ in range(runs):
        for name, argv in every.items():
            times[name].append(timed(argv, root))
    return times, cmds


def table(root: Path, times: dict[str, list[float]], cmds: dict[str, tuple[list[str], str]]) -> list[str]:
    med = {k: statistics.median(v) for k, v in times.items()}
    out = [f"{root}", f"  {'command':26s} {'median s':>9s} {'min s':>7s}  ratio to baseline (target <= 2)"]
    for name in ("import numpy", "import numba"):
        out.append(f"  {'python -c ' + repr(name):26s} {med[name]:9.3f} {min(times[name]):7.3f}")
    floor = "one cached njit call"
    ratio = med[floor] / med["import numba"]
    out.append(f"  {floor:26s} {med[floor]:9.3f} {min(times[floor]):7.3f}  {ratio:4.2f} x `import numba` (numba's own)")
    for name, (_, base) in cmds.items():
        ratio = med[name] / med[base]
        verdict = "met" if ratio <= 2.0 else "NOT met"
        out.append(f"  {name:26s} {med[name]:9.3f} {min(times[name]):7.3f}  {ratio:4.2f} x `{base}` ({verdict})")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="timed runs of each command (default 7)")
    ap.add_argument("--ref", type=Path, help="another checkout (e.g. /work/ref) measured the same way, after this one")
    args = ap.parse_args()
    roots = [ROOT] + ([args.ref.resolve()] if args.ref else [])
    print(f"# {args.runs} runs each, interleaved; Python {sys.version.split()[0]}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        for root in roots:
            print("\n".join(table(root, *measure(root, args.runs, Path(tmp)))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
