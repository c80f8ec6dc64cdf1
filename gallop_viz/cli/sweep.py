"""`gallop sweep SPEC.toml [--output DIR] [--workers N | --scheduler ADDRESS] [--retry-errors]`
(a COMMAND_MODULES plugin). The spec format is in `gallop_viz.sweep.spec`.

`--stability [--modes K]`: no time run; each case is the linear stability of its scenario (the largest growth rate,
its mode and mechanism: `gallop_viz.sweep.run.stability_case`), a few milliseconds each, written to
OUTPUT/stability.parquet, stability.csv and stability.png (journal OUTPUT/stability_cases/). It needs --yes only
beyond STABILITY_CONFIRM_CASES cases.

Before it starts the sweep says how many cases it will run and about how long they take (the first and
last case's steps x cells at a conservative rate, over the workers: `gallop_viz.cli.budget`). A sweep of
more than CONFIRM_CASES cases, or estimated beyond CONFIRM_S, does not start without --yes (exit
2, one line saying so): a typo in a grid should not start a week of work unasked.

Exit status: 0 every case ran and none failed, 1 some case failed (the count is printed; its row says
why: run again with --retry-errors) or was lost by the executor (run again to retry it), 2 bad input
(a malformed spec, or a large sweep without --yes), 130 interrupted (Ctrl-C or SIGTERM: run the same
command again to resume; finished cases are kept in the journal and not re-run).
"""

from __future__ import annotations

import argparse
import sys

from gallop_viz.cli.argtypes import int_at_least
from gallop_viz.sweep.run import default_workers, executor_address, run_sweep
from gallop_viz.sweep.spec import load_spec

#: Failed cases listed by name at the end (the table has them all).
MAX_LISTED = 10
#: A sweep of more cases than this to run, or estimated longer than CONFIRM_S [s], needs --yes.
CONFIRM_CASES = 10_000
CONFIRM_S = 3600.0
#: ... and a stability sweep of more cases than this (about 3 ms a case on one core: 100,000 are ~3 min on 2 cores).
STABILITY_CONFIRM_CASES = 100_000


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="run a grid or random sample of scenario parameters; one row per case (Parquet, CSV, PNG)",
        description="Run every case of a sweep spec (a base scenario, overrides and swept dotted keys such as "
        "wind.speed_m_s with a grid or a random sample) on the local cores or a Dask cluster. Writes "
        "OUTPUT/results.parquet and results.csv (inputs, status, peak and minimum tension [N], amplitudes [m], "
        "slack and onset time [s], energy balance, wall time) and summary.png. Resumable: finished cases "
        "(by a hash of their inputs) are kept in OUTPUT/cases/ and not run again.",
    )
    p.add_argument("spec", help="sweep spec (.toml)")
    p.add_argument("--output", metavar="DIR", help="result folder (default: the spec's output)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int_at_least("--workers", 1),
        metavar="N",
        help=f"local worker processes (default: all cores, {default_workers()})",
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://127.0.0.1:8786")
    p.add_argument(
        "--stability",
        action="store_true",
        help="no time run: each case's linear stability (largest growth rate [1/s], its mode and mechanism), "
        "a few ms a case; writes stability.parquet/.csv/.png",
    )
    p.add_argument(
        "--modes",
        type=int_at_least("--modes", 1),
        metavar="K",
        help="with --stability: sine modes per span and DOF (default 8)",
    )
    p.add_argument("--retry-errors", action="store_true", help="run again the cases that failed before")
    p.add_argument("--no-plot", action="store_true", help="write no summary.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--yes",
        action="store_true",
        help=f"start a large sweep (more than {CONFIRM_CASES:,} cases or estimated beyond {CONFIRM_S / 3600:g} h)",
    )
    p.set_defaults(func=cmd_sweep)


def estimate_s(spec, workers: int) -> float | None:
    """Rough wall time of the whole sweep [s]: the mean of its first and last case's estimates (a grid's
    extremes) times the cases, over the workers; None where a case cannot be estimated (it will fail)."""
    from gallop_viz.cli.budget import estimate
    from solver.scenario import parse_scenario

    cases = spec.cases()
    per_case = []
    for c in {id(c): c for c in (cases[0], cases[-1])}.values():
        try:
            per_case.append(estimate(parse_scenario(c.data, spec.base_name, spec.base_source))[3])
        except Exception:  # noqa: BLE001 - a case that cannot be built: its own row will say why
            return None
    return sum(per_case) / len(per_case) * len(cases) / max(1, min(workers, len(cases)))


def cmd_sweep(args: argparse.Namespace) -> int:
    try:
        return _sweep(args)
    except KeyboardInterrupt:  # before or after the cases ran (reading the spec, writing the tables)
        sys.stderr.write("gallop: interrupted; finished cases are kept, run the same command again to resume\n")
        return 130


def _sweep(args: argparse.Namespace) -> int:
    from gallop_viz.cli.budget import duration_text
    from solver.errors import InputError

    if args.modes is not None and not args.stability:
        raise InputError("--modes goes with --stability (the sine modes of the linear stability)")
    spec = load_spec(args.spec, output=args.output)
    where = executor_address(spec, args.workers, args.scheduler)
    workers = args.workers or default_workers()
    what = f"{spec.n_cases:,} {'stability ' if args.stability else ''}cases of {spec.base_name} over "
    what += ", ".join(spec.parameters)
    limit = STABILITY_CONFIRM_CASES if args.stability else CONFIRM_CASES
    rule = f"more than {limit:,} cases or {CONFIRM_S / 3600:g} h needs it"
    if not args.yes and spec.n_cases > limit:  # at once: listing a million cases takes ~40 s
        raise InputError(f"a large sweep ({what}): give --yes to start it ({rule})")
    seconds = None if args.stability else estimate_s(spec, workers)
    guess = f", about {duration_text(seconds)} of compute on {workers} worker(s) (an estimate)" if seconds else ""
    print(f"sweep        {what}{guess}", flush=True)
    if not args.yes and (seconds or 0.0) > CONFIRM_S:
        raise InputError(f"a large sweep ({spec.n_cases:,} cases{guess}): give --yes to start it ({rule})")
    print(
        f"executor     {'Dask cluster ' + where if where else f'{workers} local worker(s)'}; results in {spec.output}"
    )
    bar = None

    def on_start(to_run: int, done: int) -> None:
        nonlocal bar
        if not args.no_progress and sys.stderr.isatty() and to_run:
            from tqdm import tqdm

            bar = tqdm(total=to_run + done, initial=done, unit="case", dynamic_ncols=True, leave=False)

    def on_row(case, row) -> None:
        if bar is not None:
            bar.update(1)
            if row is not None and row.get("status") == "error":
                bar.set_postfix_str(f"case {case.index} failed", refresh=False)

    try:
        result = run_sweep(
            spec,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_errors=args.retry_errors,
            on_row=on_row,
            plot=not args.no_plot,
            on_start=on_start,
            stability=args.stability,
            modes=args.modes,
        )
    finally:
        if bar is not None:
            bar.close()
    total = len(result.cases)
    csv_name = "stability.csv" if args.stability else "results.csv"
    print(
        f"cases        {result.n_ok} ok, {result.n_error} failed, {total - result.n_ok - result.n_error} not run "
        f"(this run: {result.ran} ran, {result.skipped} already done) in {result.wall_s:.2f} s"
    )
    failed = [c for c in result.cases if result.rows.get(c.case_id, {}).get("status") == "error"]
    for c in failed[:MAX_LISTED]:
        values = ", ".join(f"{k} = {v}" for k, v in c.values.items())
        print(f"failed       case {c.index} ({values}): {result.rows[c.case_id]['error']}")
    if len(failed) > MAX_LISTED:
        print(f"failed       ... and {len(failed) - MAX_LISTED} more (status and error columns of {csv_name})")
    for path in result.files:
        print(f"wrote        {path}")
    if result.lost:
        for case, why in result.lost:
            sys.stderr.write(f"gallop: error: case {case.index} was lost by the executor: {why}\n")
        return 1
    if result.interrupted:
        sys.stderr.write("gallop: interrupted; finished cases are kept, run the same command again to resume\n")
        return 130
    if failed:
        sys.stderr.write(
            f"gallop: error: {len(failed)} of {total} cases failed (status and error columns of {csv_name}; "
            "--retry-errors runs them again)\n"
        )
        return 1
    return 0
