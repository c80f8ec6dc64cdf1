"""RerunProcessSink: the worker process writes the recording RerunSink writes in the solver's process
(read back column by column), by reading the solver's memory or, where it may not, from the bytes
sent to it; its failures reach the solver's side as one clear error, and a dead worker is replaced."""

from __future__ import annotations

import dataclasses
import os
import signal

import pytest
import rerun as rr

from gallop_viz.rerun import ipc as rerun_ipc
from gallop_viz.rerun import proc as rerun_proc
from gallop_viz.rerun.proc import RerunProcessSink, RerunWorker, WorkerError, start_worker
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario
from tests.gallop_viz.rerun.test_rerun_sink import read_columns
from tests.gallop_viz.sinks.test_sink_batching import without_start_time


def frames_of(name: str, t_end_s: float):
    sim = Simulation(load_scenario(name).with_overrides(t_end_s=t_end_s))
    return sim.info(), list(sim.frames())


@pytest.fixture(scope="module")
def runs():
    return {
        "wind": frames_of("gallop-thesis-10ms", 4.0),  # 3-D, galloping trails
        "slack": frames_of("thesis-asym", 1.0),  # 2-D, slack instants
        "sections": frames_of("line-sections", 0.5),  # tension sections, strings only at suspension towers
    }


def in_process(info, frames, path, **kw):
    rec = rr.RecordingStream("gallop-test", recording_id="in-process")
    rec.set_sinks(rr.FileSink(str(path)))
    for _ in run_to_sinks(info, iter(frames), [RerunSink(rec, **kw)]):
        pass
    return without_start_time(read_columns(path))


def in_worker(info, frames, path, **kw):
    sink = RerunProcessSink(rrd=path, **kw)
    for _ in run_to_sinks(info, iter(frames), [sink]):
        pass
    sink.wait()
    return without_start_time(read_columns(path))  # complete once `wait` returns


@pytest.mark.parametrize(
    "which, kw",
    [("wind", {}), ("slack", {}), ("sections", {}), ("wind", {"every": 3}), ("slack", {"batch": 7, "every": 2})],
)
def test_the_worker_writes_what_the_sink_writes_in_process(runs, which, kw, tmp_path):
    info, frames = runs[which]
    want = in_process(info, frames, tmp_path / "here.rrd", every=kw.get("every", 1))
    got = in_worker(info, frames, tmp_path / "there.rrd", **kw)
    assert got == want
    n = len(want["/tension/horizontal"]["sim_time"])
    every = kw.get("every", 1)
    assert n == len(frames[::every]) + ((len(frames) - 1) % every != 0)
    if which == "wind":
        assert "/world/span_01/ellipse" in got
    if which == "sections":
        assert "/tension/section_2" in got


def test_frames_outside_frame_blocks_go_as_bytes(runs, tmp_path):
    """Frames that are not a FrameBlock's rows (here `dataclasses.replace` copies, as a replay
    makes) are sent as bytes; the recording is the same."""
    info, frames = runs["slack"]
    loose = [dataclasses.replace(f) for f in frames]
    assert all(f.block_row is None for f in loose)
    assert in_worker(info, loose, tmp_path / "loose.rrd") == in_worker(info, frames, tmp_path / "rows.rrd")


def test_runs_one_after_another_share_the_worker(runs, tmp_path):
    info, frames = runs["slack"]
    first = start_worker()
    a = in_worker(info, frames, tmp_path / "a.rrd")
    b = in_worker(info, frames, tmp_path / "b.rrd")
    assert a == b and start_worker() is first and first.cma


def test_runs_go_on_while_the_worker_closes_the_last(runs, tmp_path):
    """`end` returns once every frame is handed over; the next run can begin on the same worker at
    once, and `wait` on each gives its complete file (the recording RerunSink writes in process)."""
    info, frames = runs["wind"]
    worker = start_worker()
    sinks = [RerunProcessSink(rrd=tmp_path / f"{k}.rrd") for k in range(3)]
    for sink in sinks:
        for _ in run_to_sinks(info, iter(frames), [sink]):
            pass
        assert sink.worker is worker and not worker.busy
    for sink in sinks:
        sink.wait()
        assert sink._run.done and not sink._run.held  # every batch read, its frames let go
    want = in_process(info, frames, tmp_path / "here.rrd")
    assert all(without_start_time(read_columns(tmp_path / f"{k}.rrd")) == want for k in range(3))


def test_waiting_on_a_worker_that_died_before_closing_is_an_error(runs, tmp_path):
    info, frames = runs["slack"]
    worker = RerunWorker()
    sink = RerunProcessSink(rrd=tmp_path / "stopped.rrd", worker=worker)
    try:
        sink.begin(info)
        for f in frames:
            sink.write(f)
        worker.may_read()
        os.kill(worker.proc.pid, signal.SIGSTOP)  # it cannot close the file now
        sink.end(None)  # hands everything over and returns
        os.kill(worker.proc.pid, signal.SIGKILL)
        with pytest.raises(WorkerError, match=r"the Rerun worker process stopped \(exit code -9\)"):
            sink.wait()
    finally:
        worker.close()


def test_a_worker_is_replaced_after_its_runs(runs, tmp_path, monkeypatch):
    """The Rerun SDK keeps each closed recording's threads: after RUNS_PER_WORKER runs a new worker
    takes over (started as the last run began) and the old one quits."""
    info, frames = runs["slack"]
    monkeypatch.setattr(rerun_proc, "RUNS_PER_WORKER", 2)
    first = start_worker()
    first.runs = 0
    in_worker(info, frames[:20], tmp_path / "1.rrd")
    assert start_worker() is first and rerun_proc._spare is None
    in_worker(info, frames[:20], tmp_path / "2.rrd")
    spare = rerun_proc._spare  # started as the worker's last run began, to import meanwhile
    assert spare is not None and spare is not first
    second = start_worker()
    assert second is spare and second.alive() and second.runs == 0 and rerun_proc._spare is None
    assert first.proc.wait(30) == 0
    got = in_worker(info, frames[:20], tmp_path / "3.rrd")
    assert got == in_worker(info, frames[:20], tmp_path / "1.rrd")


def test_a_worker_that_may_not_read_our_memory_gets_the_bytes(runs, tmp_path, monkeypatch):
    """GALLOP_RERUN_INLINE makes the worker act as where the kernel refuses process_vm_readv: its
    `hello` says so, every batch goes as bytes, and the recording is the same."""
    info, frames = runs["wind"]
    monkeypatch.setenv("GALLOP_RERUN_INLINE", "1")
    worker = RerunWorker()
    try:
        sink = RerunProcessSink(rrd=tmp_path / "inline.rrd", worker=worker, batch=16)
        for _ in run_to_sinks(info, iter(frames), [sink]):
            pass
        sink.wait()
        assert worker.cma is False
        got = without_start_time(read_columns(tmp_path / "inline.rrd"))
        assert got == in_process(info, frames, tmp_path / "here.rrd")
    finally:
        worker.close()


def test_a_worker_that_dies_is_an_error_and_is_replaced(runs, tmp_path):
    info, frames = runs["wind"]
    worker = start_worker()
    sink = RerunProcessSink(rrd=tmp_path / "dead.rrd", batch=4)
    gen = run_to_sinks(info, iter(frames), [sink])
    with pytest.raises(WorkerError, match=r"the Rerun worker process stopped \(exit code -9\)"):
        for k, _ in enumerate(gen):
            if k == 10:
                os.kill(worker.proc.pid, signal.SIGKILL)
                worker.proc.wait()
    assert start_worker() is not worker
    got = in_worker(info, frames[:30], tmp_path / "after.rrd")
    assert len(got["/tension/horizontal"]["sim_time"]) == 30


def test_a_failure_in_the_worker_reaches_the_solver_side(runs, tmp_path):
    info, frames = runs["slack"]
    folder = tmp_path / "not-a-file.rrd"
    folder.mkdir()  # the worker's FileSink cannot open it
    sink = RerunProcessSink(rrd=folder)
    with pytest.raises(WorkerError, match="the Rerun worker: "):
        for _ in run_to_sinks(info, iter(frames), [sink]):
            pass
        sink.wait()  # (a short run: the failure comes with the close)
    got = in_worker(info, frames, tmp_path / "next.rrd")  # the worker serves the next run
    assert len(got["/tension/horizontal"]["sim_time"]) == len(frames)


def test_a_failing_worker_does_not_keep_the_other_sinks_from_closing(runs, tmp_path):
    from gallop_viz.sinks.base import CsvSink

    info, frames = runs["slack"]
    folder = tmp_path / "dir.rrd"
    folder.mkdir()
    table = tmp_path / "rows.csv"
    sink = RerunProcessSink(rrd=folder)
    with pytest.raises(WorkerError, match="the Rerun worker: "):  # raised by the Rerun sink's `end`
        for k, _ in enumerate(run_to_sinks(info, iter(frames), [sink, CsvSink(table)])):
            while k == len(frames) - 1 and sink._run.failure is None:  # the worker's report has come
                sink.worker.pump(wait=True)
    assert len(table.read_text().splitlines()) == len(frames) + 1  # header and every frame


def test_a_worker_told_to_quit_mid_run_closes_the_file_with_what_it_has(runs, tmp_path):
    info, frames = runs["slack"]
    worker = RerunWorker()
    sink = RerunProcessSink(rrd=tmp_path / "quit.rrd", worker=worker, batch=10)
    sink.begin(info)
    for f in frames[:35]:
        sink.write(f)
    worker.close()  # as at the exit of the solver's process
    assert worker.proc.returncode == 0
    steps = read_columns(tmp_path / "quit.rrd")["/tension/horizontal"]["step"]
    assert steps == [f.step for f in frames[:30]]  # the batches handed over; 5 frames were still held


def test_batches_of_long_lines_are_capped_by_bytes(runs):
    info, _ = runs["slack"]
    assert rerun_proc.batch_frames(info, 128) == 128  # 2 spans: ~5 kB a frame
    long_line = dataclasses.replace(info, n_spans=100, cells_per_span=100)  # 1 string (the geometry's)
    per_frame = 8 * (100 * 101 * 3 + 3 + 3 + 1)
    n = rerun_proc.batch_frames(long_line, 128)
    assert n == rerun_proc.BATCH_BYTES // per_frame == 17


def test_bad_arguments():
    with pytest.raises(ValueError, match="every must be >= 1"):
        RerunProcessSink(rrd="x.rrd", every=0)
    with pytest.raises(ValueError, match="needs rrd= or grpc="):
        RerunProcessSink()


def test_long_messages_go_in_pieces():
    import socket

    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    big = ("x", bytes(range(256)) * 400)  # ~100 kB: two pieces and a header
    rerun_ipc.send(a, big)
    rerun_ipc.send(a, ("small",))
    assert rerun_ipc.receive(b) == big and rerun_ipc.receive(b) == ("small",)
    with pytest.raises(BlockingIOError):
        rerun_ipc.receive(b, wait=False)
    a.close()
    assert rerun_ipc.receive(b) is None


@pytest.mark.parametrize(
    "argv, display, want",
    [
        (["run", "thesis-8m", "--rrd", "x.rrd"], False, True),
        (["run", "thesis-8m", "--rrd=x.rrd", "--csv", "a.csv"], False, True),
        (["replay", "a.mcap", "--rrd", "x.rrd"], False, True),
        (["run", "thesis-8m", "--viewer", "rerun"], True, True),
        (["run", "thesis-8m", "--viewer", "rerun"], False, False),  # the web viewer: in this process
        (["run", "thesis-8m", "--viewer", "rerun", "--web", "--rrd", "x.rrd"], True, False),
        (["run", "thesis-8m", "--viewer", "viser"], True, False),
        (["run", "thesis-8m", "--mcap"], False, False),
        (["compare", "a.rrd", "b.rrd"], False, False),
        ([], False, False),
    ],
)
def test_the_command_starts_the_worker_first_when_it_will_use_it(argv, display, want, monkeypatch):
    import argparse

    from gallop_viz.cli import live
    from gallop_viz.cli.launch import wants_rerun_worker

    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if display:
        monkeypatch.setenv("DISPLAY", ":0")
    else:
        monkeypatch.delenv("DISPLAY", raising=False)
    assert wants_rerun_worker(argv) is want
    if argv and argv[0] == "run":  # the guess agrees with what `gallop run` then does
        args = argparse.Namespace(
            rrd="x.rrd" if any(a.startswith("--rrd") for a in argv) else None,
            viewer=argv[argv.index("--viewer") + 1] if "--viewer" in argv else None,
            web="--web" in argv,
        )
        assert live.rerun_in_worker(args) is want
