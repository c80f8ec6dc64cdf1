"""Bad files given to replay, info and compare: one line naming the file and the problem, exit 2."""

from __future__ import annotations

import foxglove
import pytest
from mcap.writer import Writer

from gallop_viz.cli.main import main
from gallop_viz.recording import format as fmt
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario


def _record(path, **overrides):
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=3.0, cells_per_span=10, **overrides)
    sim = Simulation(sc)
    for _ in run_to_sinks(sim.info(), sim.frames(), [McapSink(path, scenario=sc)], sim.stats):
        pass
    return path


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    return _record(tmp_path_factory.mktemp("good") / "good.mcap")


def _foreign_plain(path):
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema(name="Other", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/imu", message_encoding="json", schema_id=sid)
        w.add_message(channel_id=cid, log_time=0, data=b"{}", publish_time=0)
        w.finish()


def _foreign_foxglove(path):
    ctx = foxglove.Context()
    with foxglove.open_mcap(path, context=ctx):
        foxglove.Channel("/points", context=ctx).log({"x": 1.0}, log_time=0)


def _make(kind, tmp_path, good):
    path = tmp_path / f"{kind}.mcap"
    if kind == "missing":
        pass
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "directory":
        path.mkdir()
    elif kind == "text":
        path.write_text("t_s,tension_N\n0,1\n")
    elif kind == "truncated-header":
        path.write_bytes(good.read_bytes()[:40])
    elif kind == "magic-only":
        path.write_bytes(good.read_bytes()[:5])
    elif kind == "foreign-plain":
        _foreign_plain(path)
    elif kind == "foreign-foxglove":
        _foreign_foxglove(path)
    return path


CASES = {
    "missing": "no such file",
    "empty": "empty file",
    "directory": "is a directory",
    "text": "not an MCAP file",
    "truncated-header": "truncated before the recording header",
    "magic-only": "truncated before the recording header",
    "foreign-plain": "not a gallop recording (no gallop metadata; topics: /imu)",
    "foreign-foxglove": "not a gallop recording (no gallop metadata; topics: /points)",
}


def _one_line_error(capsys, path, needle):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("gallop: error: ") and str(path) in lines[0] and needle in lines[0], lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("kind", sorted(CASES))
@pytest.mark.parametrize("command", ["info", "replay", "compare-a", "compare-b"])
def test_bad_file_gives_one_line_error(kind, command, tmp_path, good, capsys):
    path = _make(kind, tmp_path, good)
    if command == "compare-a":
        argv = ["compare", str(path), str(good), "--no-plot"]
    elif command == "compare-b":
        argv = ["compare", str(good), str(path), "--no-plot"]
    else:
        argv = [command, str(path)]
    assert main(argv) == 2
    _one_line_error(capsys, path, CASES[kind])


def test_newer_format_version_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(fmt, "FORMAT_VERSION", 3)
    path = _record(tmp_path / "future.mcap")
    monkeypatch.undo()
    for argv in (["info", str(path)], ["replay", str(path)], ["compare", str(path), str(path), "--no-plot"]):
        assert main(argv) == 2
        _one_line_error(capsys, path, "recording format version 3 is newer than this gallop reads (up to 2)")


def test_newer_scalars_schema_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(fmt, "SCALARS_SCHEMA_NAME", "gallop.v7.Scalars")
    path = _record(tmp_path / "future-schema.mcap")
    monkeypatch.undo()
    assert main(["info", str(path)]) == 2
    _one_line_error(capsys, path, "scalars schema gallop.v7.Scalars is newer")


def test_truncated_recording_is_read_with_a_warning(tmp_path, good, capsys):
    data = good.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: int(len(data) * 0.5)])  # the last ~20% is the index: cut into the data
    assert main(["info", str(path)]) == 1  # truncated: a script is told
    assert "truncated: the writer never closed the file" in capsys.readouterr().out
    assert main(["replay", str(path)]) == 0
    captured = capsys.readouterr()
    assert "gallop: warning:" in captured.err and "truncated" in captured.err
    assert "tension" in captured.out
    # compared with the complete file it fails on the time range, naming both
    assert main(["compare", str(good), str(path), "--no-plot"]) == 1
    assert "time ranges differ" in capsys.readouterr().err


def test_bad_mcap_path_for_gallop_run(tmp_path, capsys):
    assert main(["run", "thesis-8m", "--mcap", str(tmp_path / "nope" / "x.mcap")]) == 2
    _one_line_error(capsys, tmp_path / "nope", "does not exist")
    assert main(["run", "thesis-8m", "--mcap", str(tmp_path)]) == 2
    _one_line_error(capsys, tmp_path, "is a directory")
    assert main(["run", "thesis-8m", "--mcap", "/proc/gallop-cannot-write.mcap"]) == 2  # a folder nobody writes in
    _one_line_error(capsys, "/proc/gallop-cannot-write.mcap", "cannot write the file")
