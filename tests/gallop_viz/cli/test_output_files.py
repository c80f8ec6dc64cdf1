"""Output files at the edges (issue 19, section 3): unwritable targets, a full disk, a file that grows past
the OS's limit, an existing file, and what the messages say was written."""

from __future__ import annotations

import csv
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording

RUN = ["run", "thesis-8m", "--t-end", "1", "--no-progress"]
FULL = Path("/dev/full")


def _errors(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip()]


@pytest.mark.skipif(not FULL.exists(), reason="needs /dev/full (ENOSPC on write)")
@pytest.mark.parametrize("option", ["--csv", "--mcap"])
def test_a_full_disk_is_one_line_with_the_os_reason(option, capsys):
    """/dev/full takes the open and fails every write with ENOSPC: one line naming the option, the
    file and "No space left on device", exit 2 (found before the run: nothing computed is lost)."""
    rc = main([*RUN, option, str(FULL)])
    err = capsys.readouterr().err
    assert rc == 2
    assert _errors(err) == [ln for ln in _errors(err) if ln.startswith("gallop: error: ")]
    assert len(_errors(err)) == 1 and "Traceback" not in err
    assert f"{option} {FULL}" in err and os.strerror(28) in err  # "No space left on device"


@pytest.mark.parametrize("option", ["--csv", "--mcap"])
def test_an_unwritable_target_is_one_line_with_the_os_reason(option, capsys):
    """/proc/version: refused as an existing file; with --overwrite the OS's reason (permission denied, or
    an I/O error for root) in one line, exit non-zero."""
    target = "/proc/version"
    before = Path(target).read_bytes()
    assert main([*RUN, option, target]) == 2
    err = capsys.readouterr().err
    assert _errors(err) == [f"gallop: error: {option} {target}: the file exists; give --overwrite to replace it"]
    rc = main([*RUN, option, target, "--overwrite"])
    err = capsys.readouterr().err
    assert rc != 0 and len(_errors(err)) == 1 and err.startswith("gallop: error: ") and "Traceback" not in err
    assert any(os.strerror(e) in err for e in (5, 13, 30))  # EIO, EACCES, EROFS
    assert Path(target).read_bytes() == before


def _limited(limit_bytes: int):
    """A child whose files cannot grow past limit_bytes: writes beyond fail with EFBIG (SIGXFSZ ignored)."""

    def pre() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return pre


def _gallop(args: list[str], cwd: Path, limit_bytes: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gallop_viz.cli.main", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=_limited(limit_bytes),
    )


def test_a_csv_that_cannot_grow_says_how_many_rows_are_in_it(tmp_path):
    """The disk fills during the run (here: the file-size limit, EFBIG): one line with the OS's reason and
    the rows written before it - and the file holds that many whole rows after its header."""
    path = tmp_path / "out.csv"
    p = _gallop(["run", "thesis-8m", "--no-progress", "--csv", str(path)], tmp_path, 60_000)
    errors = _errors(p.stderr)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert len(errors) == 1 and errors[0].startswith(f"gallop: error: --csv {path}: writing failed: ")
    assert os.strerror(27) in errors[0]  # "File too large"
    k = int(errors[0].split("(")[1].split(" rows were written")[0])
    assert 0 < k
    rows = list(csv.reader(path.read_text().splitlines()))
    assert len(rows) >= k + 1 and all(len(r) == len(rows[0]) for r in rows[: k + 1])
    assert path.stat().st_size <= 60_000


def test_an_mcap_that_cannot_grow_says_what_was_flushed(tmp_path):
    """The recording's writer fails mid-run: one line, exit 1; the frames it says were flushed are in the
    file (the reader recovers at least those)."""
    path = tmp_path / "out.mcap"
    args = ["run", "thesis-8m", "--no-progress", "--mcap", str(path), "--mcap-compression", "none"]
    p = _gallop(args, tmp_path, 150_000)
    errors = _errors(p.stderr)
    assert p.returncode == 1 and "Traceback" not in p.stderr and "panicked" not in p.stderr, p.stderr
    assert len(errors) == 1 and errors[0].startswith(f"gallop: error: --mcap {path}: "), errors
    rec = open_recording(path)
    assert rec.truncated
    said = errors[0].split("were flushed")[0]
    if "(" in said and "frames up to" in said:
        n = int(said.rsplit("(", 1)[1].split(")")[0])
        assert len(rec.t_s) >= n > 0


def _same_bytes_after(tmp_path, argv: list[str], path: Path) -> None:
    path.write_bytes(b"precious\n")
    assert main(argv) == 2
    assert path.read_bytes() == b"precious\n"


@pytest.mark.parametrize("option,name", [("--csv", "a.csv"), ("--mcap", "a.mcap"), ("--rrd", "a.rrd")])
def test_an_existing_output_is_not_overwritten_without_overwrite(tmp_path, capsys, option, name):
    path = tmp_path / name
    _same_bytes_after(tmp_path, [*RUN, option, str(path)], path)
    err = capsys.readouterr().err
    assert _errors(err) == [f"gallop: error: {option} {path}: the file exists; give --overwrite to replace it"]
    if option != "--rrd":  # (the .rrd writer is exercised by tests/gallop_viz/cli/test_rerun_cli.py)
        assert main([*RUN, option, str(path), "--overwrite"]) == 0
        assert path.read_bytes() != b"precious\n"
        if option == "--csv":
            assert path.read_text().startswith("t_s,t_star,")


def test_replay_outputs_are_not_overwritten_without_overwrite(tmp_path, capsys):
    rec = tmp_path / "r.mcap"
    assert main([*RUN, "--mcap", str(rec)]) == 0
    out = tmp_path / "replay.csv"
    _same_bytes_after(tmp_path, ["replay", str(rec), "--csv", str(out)], out)
    assert "give --overwrite" in capsys.readouterr().err
    assert main(["replay", str(rec), "--csv", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("t_s,")


@pytest.mark.parametrize("extra", [["--csv", "x.csv"], ["--close-when-done"], ["--speed", "10"], ["--viewer", "viser"]])
def test_replay_of_an_rrd_refuses_what_it_cannot_do(tmp_path, capsys, monkeypatch, extra):
    """An .rrd opens in the Rerun viewer as it is: --csv and --close-when-done used to be ignored."""
    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"not looked at")
    monkeypatch.chdir(tmp_path)  # a relative --csv would land here
    assert main(["replay", str(rrd), *extra]) == 2
    err = capsys.readouterr().err
    assert len(_errors(err)) == 1 and err.startswith(f"gallop: error: {rrd} is an .rrd file") and extra[0] in err
    assert not (tmp_path / "x.csv").exists()


def test_the_csv_has_unix_line_endings(tmp_path):
    """ "\\n", not the csv module's "\\r\\n": the header and every row; the csv module reads it back."""
    path = tmp_path / "o.csv"
    assert main([*RUN, "--csv", str(path)]) == 0
    data = path.read_bytes()
    assert b"\r" not in data and data.endswith(b"\n")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == data.count(b"\n") and all(len(r) == len(rows[0]) for r in rows)


def test_an_rrd_that_cannot_grow_is_not_announced_as_written(tmp_path):
    """Rerun's file writer fails in its own thread (it logs why): the run used to announce "rrd PATH (1001
    frames, ...)" and exit 0. Now: no such line, a last line `gallop: error: --rrd PATH: the file is not
    complete (...)`, exit 1."""
    path = tmp_path / "out.rrd"
    p = _gallop(["run", "thesis-8m", "--no-progress", "--rrd", str(path)], tmp_path, 150_000)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith(f"gallop: error: --rrd {path}: the file is not complete (")
    assert "rrd          " not in p.stdout


def test_a_recording_beside_a_failed_output_is_marked_failed(tmp_path, capsys, monkeypatch):
    """Another output fails mid-run (the CSV's disk full at its first 50 rows: the OS's ENOSPC raised where its
    write would raise it): the MCAP recording of the same run is closed with status "failed" and the CSV's
    one-line reason; the run's message is that one line, exit 1."""
    from gallop_viz.sinks.base import CsvSink

    def full(self) -> None:
        if self._lines:
            self._fail(OSError(28, os.strerror(28)), "writing failed")

    monkeypatch.setattr(CsvSink, "_write_rows", full)
    csv_path, mcap = tmp_path / "o.csv", tmp_path / "o.mcap"
    argv = ["run", "thesis-8m", "--t-end", "5", "--no-progress"]  # ~200 rows: the first 50 go out mid-run
    assert main([*argv, "--csv", str(csv_path), "--mcap", str(mcap)]) == 1
    errors = _errors(capsys.readouterr().err)
    assert len(errors) == 1 and errors[0].startswith(f"gallop: error: --csv {csv_path}: writing failed: ")
    assert "(0 rows were written before it)" in errors[0]
    rec = open_recording(mcap)
    assert rec.status == "failed" and os.strerror(28) in rec.end_meta["error"] and not rec.truncated
