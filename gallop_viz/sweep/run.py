"""Parameter sweeps: run every case of a spec (`gallop_viz.sweep.spec`) and tabulate one row per case.

Each case runs in a worker (`run_case`: parse the case's scenario document, simulate, measure) and
returns a row; the main process writes it at once to `OUTPUT/cases/ID.json` (atomically), so an
interrupted sweep (Ctrl-C, kill) keeps every finished case and a second run skips them. At the end
(also after an interruption) the rows of the spec's cases are assembled into `results.parquet`,
`results.csv` and `summary.png`.

A stability sweep (`run_sweep(stability=True)`, `gallop sweep --stability`) runs no time run: each case is the
linear stability of its scenario (`stability_case`, `solver.model.stability`: the largest growth rate and its mode),
a few milliseconds, sent to the workers in chunks; its journal is `OUTPUT/stability_cases/` (a file per up to
STABILITY_CHUNK rows, `write_rows`, written also on an interrupt) and its tables
`stability.parquet`, `stability.csv` and `stability.png`, beside a time sweep's.

Executors: in-process (workers = 1), a local process pool (default: one worker per core), or a Dask
cluster (`scheduler` = its address). A case that fails (bad value, unstable step, non-finite state,
any exception in the solver) is a row with status "error" and the message; the sweep goes on. A
case lost by the executor itself (a worker that died) is not written, so a resumed sweep runs it.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gallop_viz.analysis.galloping import GallopingSink
from gallop_viz.analysis.towers import TowerLoadSink
from gallop_viz.sinks.base import run_batches_to_sinks
from gallop_viz.sweep.result import SweepResult
from gallop_viz.sweep.spec import Case, SweepSpec
from solver import GallopError, InputError
from solver.scenario import parse_scenario

if TYPE_CHECKING:
    from solver import Simulation

CASES_DIR = "cases"
#: The journal of a stability sweep (its rows are not a time run's: a time sweep in the same folder runs its cases).
STABILITY_DIR = "stability_cases"
#: The sweep's tower-load columns (`run_case`), in `result.METRICS`.
TOWER_METRICS = ("peak_tower_vertical_N", "peak_tower_longitudinal_N", "peak_tower_transverse_N")
#: At most this many stability cases go to a worker in one call (a few ms each: the pool's round trip would dominate).
STABILITY_CHUNK = 200
#: Environment variables of the BLAS thread pools (a stability sweep's workers run single-threaded: a 96 x 96 eigen-
#: solve took 4.8 ms on one thread, 28 ms on two on a loaded 2-core machine).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: How long to try to reach a Dask scheduler before giving up [s].
CONNECT_TIMEOUT_S = 10.0


def run_case(data: dict[str, Any], name: str, source: str = "") -> dict[str, Any]:
    """Run one case's scenario document and measure it (the columns `gallop_viz.sweep.result.METRICS`).
    Never raises (but for KeyboardInterrupt): a failure is status "error" with a one-line message.

    peak/min_tension_N: extremes of the horizontal tension over every step (min clamped at 0 = slack);
    peak_clamp_tension_N: the largest conductor tension at the clamps H |dr/dx| (from frames);
    min_ground_clearance_m: the cable's lowest point above the ground over the run [m];
    peak_tower_vertical_N, _longitudinal_N, _transverse_N: the largest magnitude of each component of the load
    on any tower over the frames (`gallop_viz.analysis.towers`; the longitudinal one is a dead end's tension);
    max/vertical/horizontal_amplitude_m: the largest peak-to-peak extent of any cable point over the run
    (total = the galloping ellipse's major axis), final_amplitude_m the same over the last quarter;
    loops: the dominant number of half-waves; onset_s: when a growing motion reaches half its final
    semi-amplitude (empty if it does not grow), all from `gallop_viz.analysis.galloping`;
    slack_time_s: total time with T <= 0; energy_balance_J: E_end - E_0 - W_in + D_loss (MODEL.md
    section 3, the scheme's error), energy_balance_rel: the same over |E_0|; solver_s: time in the
    solver's steps; wall_s: the whole case (parse, statics, run, measures). A line of several tension
    sections adds section_k_peak_tension_N per section (a line of several conductors <name>_peak_tension_N, and
    min_clearance_m with min_clearance_<A>_<B>_m per pair); static_tension_N is then the largest section's. A run
    with [[ice_shedding]] adds shedding_jump_m, the largest rise of a shed span above its place before.
    max_growth_rate_1_s: the largest growth rate of the linearised line about its static state in wind
    (`solver.model.stability`, 8 sine modes per span; > 0: some mode grows). A run with [torsion] adds
    max_twist_deg, the largest |twist| of any point over the run (a pendulum study's measure).
    """

    from gallop_viz.analysis.shedding import SheddingSink  # imports the solver's shedding (scipy)
    from gallop_viz.analysis.twist import TwistHistory
    from solver import simulate  # the numerics: not for `gallop sweep --help`
    from solver.model.stability import line_stability
    from solver.run.frames import section_key

    def measure(scenario, row: dict[str, Any]) -> None:
        row["max_growth_rate_1_s"] = line_stability(scenario, names="none", top_only=True).max_growth_rate
        sim = simulate(scenario)
        info = sim.info()
        sink, towers, shed = GallopingSink(), TowerLoadSink(), SheddingSink()
        row |= {"cells_per_span": scenario.numerics.cells_per_span, "n_steps": sim.n_steps, "dt_s": sim.dt_s}
        static = [sec.static_tension_N for sec in info.sections] or [info.static_tension_N]
        row |= {"t_end_s": info.t_end_s, "static_tension_N": max(static)}
        twist = TwistHistory()  # [torsion]: the largest twist (`gallop_viz.analysis.twist`)
        for batch in run_batches_to_sinks(info, sim.batches(), [sink, towers, shed], sim.stats):
            twist.add(batch)
        row |= measures(sim, sink)
        row |= dict(zip(TOWER_METRICS, towers.peaks.largest(), strict=True))
        row["min_ground_clearance_m"] = towers.ground.clearance_m
        if twist.seen:
            row["max_twist_deg"] = twist.peak_deg
        if info.sheddings:  # the largest jump of an [[ice_shedding]] (`gallop_viz.analysis.shedding`)
            row["shedding_jump_m"] = shed.jump_m()
        lows = towers.clearance.lows  # a line of several conductors: each pair's closest approach
        if lows:
            row["min_clearance_m"] = min(low.clearance_m for low in lows)
            names = towers.clearance.names
            row |= {f"min_clearance_{name}_m": low.clearance_m for name, low in zip(names, lows, strict=True)}
        keys = [section_key(sec, k) for k, sec in enumerate(info.sections)]
        row |= {f"{key}_peak_tension_N": peak for key, peak in zip(keys, sim.stats.section_tension_max_N, strict=True)}

    return _case(data, name, source, measure)


def _case(data: dict[str, Any], name: str, source: str, measure: Callable[[Any, dict[str, Any]], None]) -> dict:
    """One case's row: the scenario parsed from its document and `measure(scenario, row)` filling the row; status
    "ok", or "error" with a one-line message (never raises but for KeyboardInterrupt); wall_s the whole case."""
    start = time.perf_counter()
    row: dict[str, Any] = {"status": "error", "error": ""}
    try:
        if "__error__" in data:
            raise GallopError(data["__error__"])
        measure(parse_scenario(data, name, source), row)
        row["status"] = "ok"
    except KeyboardInterrupt:
        raise
    except GallopError as exc:
        row["error"] = _one_line(str(exc))
    except Exception as exc:  # a bug or an unforeseen input: recorded, the sweep goes on
        row["error"] = _one_line(f"{type(exc).__name__}: {exc}")
    row["wall_s"] = time.perf_counter() - start
    return row


def stability_case(data: dict[str, Any], name: str, source: str = "", modes: int | None = None) -> dict[str, Any]:
    """The linear stability of one case's scenario document (`result.STABILITY_METRICS`), no time run. Never raises
    (but for KeyboardInterrupt). max_growth_rate_1_s: the largest growth rate [1/s] of any mode of any conductor and
    section; least_stable_*: that mode's frequency [Hz], damping ratio, "conductor section span/k" label and
    mechanism (named only when it grows); unstable_modes: how many grow; static_tension_N: the largest static
    horizontal tension under wind [N]; wall_s: the whole case."""
    from solver.model.stability import DEFAULT_MODES, line_stability

    def measure(scenario, row: dict[str, Any]) -> None:
        result = line_stability(scenario, modes or DEFAULT_MODES, names="top", top_only=True)
        top = result.least_stable
        where = f"{top.conductor + ' ' if top.conductor else ''}section {top.section} {top.label}"
        row |= {
            "max_growth_rate_1_s": top.growth_rate,
            "least_stable_frequency_hz": top.frequency_hz,
            "least_stable_damping_ratio": top.damping_ratio,
            "least_stable_mode": where,
            "least_stable_mechanism": top.mechanism,
            "unstable_modes": result.n_unstable,
            "static_tension_N": max(result.static_tension_N),
        }

    return _case(data, name, source, measure)


def run_chunk(work: Callable[..., dict[str, Any]], items: list[tuple], **kw: Any) -> list[dict[str, Any]]:
    """`work(data, name, source, **kw)` for each item in one worker call (cheap cases: one submission for many)."""
    return [work(*item, **kw) for item in items]


def measures(sim: Simulation, sink: GallopingSink) -> dict[str, Any]:
    """The metrics of a finished run (see `run_case`)."""
    st, stats, T_ref = sim.statics, sim.stats, sim.statics.T_ref
    spans = sink.results()
    first, last = sink.first, sink.last
    balance = last.energy_J - first.energy_J - (last.work_in_J - first.work_in_J)
    balance += last.damping_loss_J - first.damping_loss_J
    onsets = [r.onset_s for r in spans if r.onset_s is not None]
    worst = max(spans, key=lambda r: r.total_m)
    return {
        "peak_tension_N": stats.tension_max_star * T_ref,
        "min_tension_N": max(stats.tension_min_star, 0.0) * T_ref,
        "peak_clamp_tension_N": max(sink.peak_clamp_N, stats.tension_max_star * T_ref),
        "max_amplitude_m": worst.total_m,
        "vertical_amplitude_m": max(r.vertical_m for r in spans),
        "horizontal_amplitude_m": max(r.horizontal_m for r in spans),
        "final_amplitude_m": max(r.final_m for r in spans),
        "loops": worst.loops,
        "slack_time_s": st.seconds(stats.slack_time_star),
        "onset_s": min(onsets) if onsets else None,
        "energy_balance_J": balance,
        "energy_balance_rel": balance / abs(first.energy_J) if first.energy_J else math.nan,
        "frames": sink.frames,
        "solver_s": stats.solver_wall_s,
    }


def _one_line(text: str) -> str:
    return " ".join(text.split())[:500]


# -- the journal: one small JSON file per finished case -----------------------------------------


def write_row(folder: Path, case_id: str, row: dict[str, Any], journal: str = CASES_DIR) -> None:
    """Write a case's row atomically (a reader never sees half a file)."""
    d = folder / journal
    tmp = d / f".{case_id}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(row, default=_json_value, allow_nan=True))
    os.replace(tmp, d / f"{case_id}.json")


def _json_value(x: Any) -> Any:
    return float(x) if hasattr(x, "__float__") else str(x)


def write_rows(folder: Path, rows: dict[str, dict[str, Any]], journal: str) -> None:
    """Write many cases' rows atomically in one file `FIRST_ID.rows.json` (a stability sweep's cases are too cheap for
    a file each: 10,000 files cost the main process ~1.5 s of the workers' cores)."""
    if not rows:
        return
    d = folder / journal
    first = next(iter(rows))
    tmp = d / f".{first}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(rows, default=_json_value, allow_nan=True))
    os.replace(tmp, d / f"{first}.rows.json")


def read_rows(folder: Path, journal: str = CASES_DIR) -> dict[str, dict[str, Any]]:
    """Every finished case's row in a result folder, by case id (unreadable files are skipped)."""
    out = {}
    for p in sorted((folder / journal).glob("*.json")):
        try:
            got = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if p.name.endswith(".rows.json"):  # `write_rows`: many rows by case id
            out |= {k: v for k, v in got.items() if isinstance(v, dict)}
        else:
            out[p.stem] = got
    return out


# -- executors: each yields (case, row) as cases finish, or (case, exception) for a lost case -------


def _serial(cases: list[Case], spec: SweepSpec, work: Callable = run_case, kw=None) -> Iterator[tuple[Case, Any]]:
    for c in cases:
        yield c, work(c.data, spec.base_name, spec.base_source, **(kw or {}))


def _worker_init(parent: int) -> None:
    """In each pool worker: leave Ctrl-C to the main process (it stops the pool), and exit when the
    main process (pid `parent`, taken before the worker started) is gone, instead of waiting forever for
    work that will not come: on Linux the kernel kills the worker with its parent (PR_SET_PDEATHSIG);
    everywhere a thread checks the parent every 0.5 s (and at once: a worker that starts after a kill
    of the main process exits)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="gallop-sweep-orphan-watch", daemon=True).start()


def _pool(
    cases: list[Case], spec: SweepSpec, workers: int, work: Callable = run_case, kw=None, chunk: int = 1
) -> Iterator[tuple[Case, Any]]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = multiprocessing.get_context("spawn")  # no fork of a process with threads (tqdm, Dask)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),))
    done_ok = False
    try:
        todo = iter(cases)
        running: dict = {}

        def refill() -> None:  # keep 2 chunks queued per worker: small memory, no idle worker
            while len(running) < 2 * workers:
                part = list(itertools.islice(todo, chunk))
                if not part:
                    return
                items = [(c.data, spec.base_name, spec.base_source) for c in part]
                running[pool.submit(run_chunk, work, items, **(kw or {}))] = part

        refill()
        while running:
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                part = running.pop(fut)
                exc = fut.exception()
                got = [exc] * len(part) if exc is not None else fut.result()
                yield from zip(part, got, strict=True)
            refill()
        done_ok = True
    finally:
        if not done_ok:  # interrupted: do not wait for the running cases
            for p in list(getattr(pool, "_processes", {}).values()):
                p.terminate()
        pool.shutdown(wait=done_ok, cancel_futures=True)


def _dask(cases: list[Case], spec: SweepSpec, address: str, work: Callable = run_case, kw=None) -> Iterator[tuple]:
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise GallopError(f"cannot reach the Dask scheduler {address}: {_one_line(str(exc))}") from None
    futures = {}
    try:
        for c in cases:
            fut = client.submit(work, c.data, spec.base_name, spec.base_source, key=f"gallop-case-{c.case_id}",
                                **(kw or {}))  # fmt: skip
            futures[fut] = c
        for fut in as_completed(futures):
            c = futures[fut]
            try:
                yield c, fut.result()
            except Exception as exc:  # a lost worker, a pickling problem: not the case's own error
                yield c, exc
    finally:
        client.cancel(list(futures))
        client.close()


# -- the sweep --------------------------------------------------------------------------------------


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def executor_address(spec: SweepSpec, workers: int | None, scheduler: str | None) -> str | None:
    """The Dask scheduler to use: the one asked for, else the spec's unless local workers are asked for."""
    return scheduler or (None if workers else spec.scheduler)


def run_sweep(
    spec: SweepSpec,
    workers: int | None = None,
    scheduler: str | None = None,
    retry_errors: bool = False,
    on_row: Callable[[Case, dict[str, Any] | None], None] | None = None,
    plot: bool = True,
    on_start: Callable[[int, int], None] | None = None,
    stability: bool = False,
    modes: int | None = None,
) -> SweepResult:
    """Run the spec's cases not already in its folder, then write the tables and the plot.
    `scheduler` (or spec.scheduler when `workers` is not given): a Dask address; else `workers` local
    processes (default: one per core; 1: in-process).
    `on_start(to_run, already_done)` is called once the journal is read, `on_row(case, row)` as each
    case finishes (row None for a lost case). stability: a stability sweep (module docstring) with `modes` sine
    modes per span (None: the default)."""
    from gallop_viz.sweep.tables import write_outputs  # pyarrow: not in the workers, which import this module

    start = time.perf_counter()
    folder = spec.output
    journal = STABILITY_DIR if stability else CASES_DIR
    try:
        (folder / journal).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot use {folder} as the sweep's output folder: {exc.strerror or exc}") from None
    cases = spec.cases()
    rows = read_rows(folder, journal)
    todo = [c for c in cases if c.case_id not in rows or (retry_errors and rows[c.case_id].get("status") != "ok")]
    todo = list({c.case_id: c for c in todo}.values())  # identical cases run once
    result = SweepResult(folder, cases, rows, skipped=len(cases) - len(todo), stability=stability)
    if on_start is not None:
        on_start(len(todo), result.skipped)
    address = executor_address(spec, workers, scheduler)
    n = workers or default_workers()
    work, kw = (stability_case, {"modes": modes}) if stability else (run_case, {})
    chunk = max(1, min(STABILITY_CHUNK, len(todo) // (8 * n))) if stability else 1
    if address:
        stream = _dask(todo, spec, address, work, kw)
    elif n <= 1 or len(todo) <= 1:
        stream = _serial(todo, spec, work, kw)
    else:
        if stability:  # one process per core: BLAS threads in each would oversubscribe them (small eigenproblems)
            for var in BLAS_THREADS:
                os.environ.setdefault(var, "1")  # read by the spawned workers' numpy, not by this process's
        stream = _pool(todo, spec, min(n, len(todo)), work, kw, chunk)
    pending: dict[str, dict[str, Any]] = {}  # a stability sweep's rows not journaled yet (`write_rows`)
    try:
        for case, row in stream:
            if isinstance(row, BaseException):
                result.lost.append((case, _one_line(f"{type(row).__name__}: {row}")))
                row = None
            else:
                row = {"case_id": case.case_id} | row
                if stability:
                    pending[case.case_id] = row
                    if len(pending) >= STABILITY_CHUNK:
                        write_rows(folder, pending, journal)
                        pending = {}
                else:
                    write_row(folder, case.case_id, row, journal)
                rows[case.case_id] = row
                result.ran += 1
            if on_row is not None:
                on_row(case, row)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        stream.close()
        write_rows(folder, pending, journal)  # interrupted too: the finished cases are kept
        if result.interrupted:  # a case journaled just before the interrupt is done: the journal decides
            rows.update(read_rows(folder, journal))
        result.wall_s = time.perf_counter() - start
        result.files = write_outputs(spec, result, plot=plot)
    return result
