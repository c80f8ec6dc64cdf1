"""The `gallop` command line.

    gallop run SCENARIO [--scheme NAME] [--cells-per-span N] [--cfl X | --dt SECONDS]
                        [--t-end SECONDS] [--every N|Ts] [--csv PATH]
    gallop scenarios
    gallop replay | info | compare | verify | sweep ...   (one module each, see COMMANDS)

Starts at once: this module imports no numerics, viewer or recording library. Only the chosen
command's parser is built in full (`build_parser(command)`), and a command's module is imported when
that command runs; the others are listed by name and one-line help. `gallop run` imports the solver
and its sinks inside `cmd_run`.

Errors that the user can fix print one line `gallop: error: ...` and exit with status 2
(bad input) or 1 (the run failed); nothing already written is lost.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import time
from collections.abc import Sequence

from gallop_viz.cli.argtypes import add_overwrite_argument, finite_float, int_at_least, refuse_existing_outputs
from solver.errors import GallopError, InputError, StabilityError

#: Modules that add options to `gallop run` and turn them into sinks: each has
#: `add_run_arguments(parser)` and `make_sinks(args, info) -> list[Sink]`, and may have
#: `before_run(args)`, called first (to start helper processes early), and `after_run(args)`,
#: called once the summary is printed (live viewers wait there for Ctrl-C). Imported by `gallop run`.
RUN_OPTION_MODULES: list[str] = ["gallop_viz.cli.record", "gallop_viz.cli.live", "gallop_viz.cli.ellipse"]
#: Subcommands in their own modules: name -> (module, one-line help shown by `gallop --help`). Each
#: module has `register(subparsers)`, adding the parser of that name (with the same help; tested) and
#: setting `func` on it (a function `(args) -> int` exit status). Imported only when its command runs.
COMMANDS: dict[str, tuple[str, str]] = {
    "replay": (
        "gallop_viz.cli.replay",
        "replay a recording (.mcap) through the live viewers, or open an .rrd in Rerun",
    ),
    "info": ("gallop_viz.cli.info", "describe a recording (scenario, duration, frames, channels, complete or not)"),
    "compare": (
        "gallop_viz.cli.compare",
        "compare two recordings' tensions and shapes; non-zero exit beyond tolerance",
    ),
    "verify": ("gallop_viz.cli.verify", "numerical verification (ADER accuracy study, cable reference)"),
    "sweep": (
        "gallop_viz.cli.sweep",
        "run a grid or random sample of scenario parameters; one row per case (Parquet, CSV, PNG)",
    ),
    "ellipse": (
        "gallop_viz.cli.ellipse",
        "the empirical galloping ellipse of a span (REA/Davison, Toye, CIGRE TB 322), in metres",
    ),
    "stability": (
        "gallop_viz.cli.stability",
        "linear stability about the static state in wind: each mode's frequency, growth rate and mechanism",
    ),
}
COMMAND_MODULES: list[str] = [module for module, _ in COMMANDS.values()]
RUN_HELP = "simulate a scenario and print a summary"
SCENARIOS_HELP = "list the scenarios that ship with gallop"


def parse_every(text: str) -> dict:
    """'10' -> every 10 steps; '0.05s' -> every 0.05 s of simulated time."""
    t = text.strip()
    try:
        if t.endswith("s"):
            value = float(t[:-1])
            if not value > 0:
                raise ValueError
            return {"every_s": value}
        value = int(t)
        if value < 1:
            raise ValueError
        return {"every_steps": value}
    except ValueError:
        raise InputError(
            f"--every must be a step count >= 1 (e.g. 10) or seconds > 0 (e.g. 0.05s), got {text!r}"
        ) from None


class Parser(argparse.ArgumentParser):
    """argparse with the project's one-line error format and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"gallop: error: {message}\n")
        raise SystemExit(2)


def command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named on a command line (its first word that is not an option), if any."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser, with `command`'s options in full (importing its module); every other command is
    listed with its one-line help only (its options are built when it is the one given)."""
    p = Parser(
        prog="gallop",
        description="Simulate galloping of multi-span overhead transmission lines (the thesis's "
        "reduced sagging-cable model). All user-facing numbers are SI: metres, newtons, seconds.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    if command == "run":
        add_run_parser(sub)
    else:
        sub.add_parser("run", help=RUN_HELP)
    sc = sub.add_parser("scenarios", help=SCENARIOS_HELP, description="List the shipped scenarios, one line each.")
    sc.set_defaults(func=cmd_scenarios)
    for name, (module, help_text) in COMMANDS.items():
        if name == command:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_text)
    return p


def add_run_parser(sub) -> argparse.ArgumentParser:
    from solver import schemes

    r = sub.add_parser(
        "run",
        help=RUN_HELP,
        description="Simulate a scenario (a shipped name from `gallop scenarios` or a .toml path) "
        "and print a summary: static and peak tension [N], displacements [m], string swing [deg], "
        "slack time [s], energy drift [J] and wall time.",
    )
    r.add_argument("scenario", help="shipped scenario name (see `gallop scenarios`) or path to a .toml file")
    r.add_argument("--scheme", choices=schemes.names(), help="numerical scheme (default: the scenario's)")
    r.add_argument(
        "--cells-per-span", type=int_at_least("--cells-per-span", 4), metavar="N", help="grid cells per span (ds = 1/N)"
    )
    step = r.add_mutually_exclusive_group()
    step.add_argument(
        "--cfl",
        type=finite_float("--cfl"),
        metavar="X",
        help="time step as c dt/ds at the largest tension the energy allows",
    )
    step.add_argument("--dt", type=finite_float("--dt"), metavar="SECONDS", help="explicit time step [s]")
    r.add_argument("--t-end", type=finite_float("--t-end"), metavar="SECONDS", help="simulated end time [s]")
    r.add_argument("--every", metavar="N|Ts", help="output cadence: every N steps, or every T seconds (e.g. 0.05s)")
    r.add_argument("--csv", metavar="PATH", help="write one row per frame (t_s,t_star,tension_N,energy,slack,...)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_overwrite_argument(r)
    r.set_defaults(func=cmd_run)
    for mod in _plugins(RUN_OPTION_MODULES):
        mod.add_run_arguments(r)
    return r


def _plugins(names: list[str]):
    return [importlib.import_module(n) for n in names]


def cmd_scenarios(args: argparse.Namespace) -> int:
    """Name and description of each shipped scenario, read straight from its TOML file: a listing,
    not a validation (the test suite validates every shipped scenario), so that it does not load what
    parsing a scenario needs (aerodynamic tables and their interpolation, conductor data)."""
    import tomllib
    from importlib import resources

    from solver.scenario.parse import shipped_names

    folder = resources.files("solver.scenario") / "shipped"
    for name in shipped_names():
        description = tomllib.loads((folder / f"{name}.toml").read_text()).get("description", "")
        print(f"{name:16s} {description}")
    return 0


def run_overrides(args: argparse.Namespace) -> dict:
    """The scenario overrides that `gallop run`'s options ask for (None values left out)."""
    out = dict(scheme=args.scheme, cells_per_span=args.cells_per_span, cfl=args.cfl, dt_s=args.dt, t_end_s=args.t_end)
    if args.every is not None:
        out.update(parse_every(args.every))
    return {k: v for k, v in out.items() if v is not None}


def cmd_run(args: argparse.Namespace) -> int:
    from gallop_viz.analysis.summary import SummarySink
    from gallop_viz.cli.budget import check_run_size
    from gallop_viz.cli.progress import CompileNotice, Progress
    from gallop_viz.sinks.base import CsvSink, OutputError, Sink, run_batches_to_sinks
    from solver import load_scenario, simulate

    start = time.perf_counter()
    refuse_existing_outputs(args)
    plugins = _plugins(RUN_OPTION_MODULES)
    for mod in plugins:
        if hasattr(mod, "before_run"):
            mod.before_run(args)
    scenario = load_scenario(args.scenario).with_overrides(**run_overrides(args))
    check_run_size(scenario)  # says so before a long or large run; refuses one beyond the memory
    notice = CompileNotice()  # says so on stderr if the first frames are slow to come (numba compiling)
    try:
        sim = simulate(scenario)
        info = sim.info()
        summary = SummarySink()
        spans_csv = f"{args.csv}.spans.csv" if args.csv else None  # a line of many spans: every span's numbers
        summary.span_table_path = spans_csv if spans_csv and (args.overwrite or not os.path.exists(spans_csv)) else None
        towers_csv = f"{args.csv}.towers.csv" if args.csv else None  # ... and every tower's static and peak loads
        summary.tower_table_path = (
            towers_csv if towers_csv and (args.overwrite or not os.path.exists(towers_csv)) else None
        )  # noqa: E501
        sinks: list[Sink] = [summary]
        if args.csv:
            sinks.append(CsvSink(args.csv))
        for mod in plugins:
            sinks.extend(mod.make_sinks(args, info))
    except BaseException:
        notice.done()
        raise
    progress = Progress(sim.n_steps, enabled=not args.no_progress and sys.stderr.isatty())
    failure: GallopError | None = None
    interrupted = False
    try:
        for batch in run_batches_to_sinks(info, sim.batches(), sinks, sim.stats):
            notice.done()
            progress.update(int(batch.step[-1]), float(batch.t_s[-1]), float(batch.tension_N[-1]))
    except GallopError as exc:  # the solver's (non-finite values, instability) or a sink's (a worker died)
        if summary.last is None:
            raise
        failure = exc
    except KeyboardInterrupt:
        interrupted = True
    finally:
        notice.done()
        progress.close()
    for sink in sinks:  # files finished beside the run (the Rerun worker's .rrd), complete before we go on
        try:
            sink.wait()
        except GallopError as exc:
            if summary.last is None:
                raise
            failure = failure or exc
        except KeyboardInterrupt:  # the worker still closes its file; the exit waits for it
            interrupted = True
            break
    sim.stats.wall_s = time.perf_counter() - start
    try:
        if summary.frames:
            print("\n".join(summary.lines()))
        if args.csv:
            print(f"csv          {args.csv} ({summary.frames} rows)")
    finally:
        for mod in plugins:
            if hasattr(mod, "after_run"):
                mod.after_run(args)
    if isinstance(failure, OutputError):  # the file's own message says what it holds
        sys.stderr.write(f"gallop: error: {failure} (the run reached t = {summary.last.t_s:.4g} s)\n")
        return 1
    if failure is not None:
        sys.stderr.write(f"gallop: error: {failure} (frames up to t = {summary.last.t_s:.4g} s were written)\n")
        return 1
    if interrupted:
        sys.stderr.write("gallop: interrupted; frames written so far are kept\n")
        return 130
    return 0


def _sigterm(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    # SIGTERM ends a run like Ctrl-C: sinks close their files properly.
    signal.signal(signal.SIGTERM, _sigterm)
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(command_of(argv))
        args = parser.parse_args(argv)
        return args.func(args)
    except GallopError as exc:
        sys.stderr.write(f"gallop: error: {exc}\n")
        return 2 if isinstance(exc, InputError) or isinstance(exc, StabilityError) else 1
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM outside a run's loop (which says what it kept)
        sys.stderr.write("gallop: interrupted\n")
        return 130
    except BrokenPipeError:  # the reader of stdout left (`gallop stability X | head`): stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's own flush at exit must not fail again
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
