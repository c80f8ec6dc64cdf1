"""`gallop info`'s exit status (0 complete, 1 truncated, interrupted or failed) and what "complete" means:
the data end, the summary and the footer were read, and the file ends where a closed recording ends."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader

from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("info") / "run.mcap"
    assert main(["run", "thesis-8m", "--t-end", "1", "--no-progress", "--mcap", str(path)]) == 0
    return path


def test_a_complete_recording_exits_0(recording, capsys):
    assert main(["info", str(recording)]) == 0
    assert "status       complete" in capsys.readouterr().out


@pytest.mark.parametrize("cut", [1, 8, 30, 2000])
def test_a_cut_recording_is_truncated_and_exits_1(recording, tmp_path, capsys, cut):
    """The last `cut` bytes gone (1: only the closing magic's last byte): the mcap library's own reader
    fails on the file, so it is not complete, and `gallop info` says truncated and exits 1."""
    data = recording.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:-cut])
    with path.open("rb") as fh, pytest.raises(Exception):  # noqa: B017, PT011 - whatever the library raises
        list(make_reader(fh).iter_messages())
    rec = open_recording(path)
    assert rec.truncated and not rec.complete and rec.status == "truncated"
    assert main(["info", str(path)]) == 1
    out = capsys.readouterr().out
    assert "status       truncated" in out and "complete" not in out.split("status")[1].splitlines()[0]
    assert len(rec.t_s) > 0  # what the file holds is still read


def test_an_interrupted_recording_exits_1(recording, tmp_path, capsys):
    """The writer said "interrupted": a script is told with status 1 too (the file itself is closed)."""
    import subprocess
    import sys

    path = tmp_path / "int.mcap"
    code = (
        "import sys\n"
        "from gallop_viz.cli import main as m\n"
        "import gallop_viz.analysis.summary as s\n"
        "cls = s.SummarySink  # Ctrl-C as the third batch arrives\n"
        "wb = cls.write_batch\n"
        "def once(self, b, _n=[0]):\n"
        "    wb(self, b); _n[0] += 1\n"
        "    if _n[0] == 3: raise KeyboardInterrupt\n"
        "cls.write_batch = once\n"
        f"sys.exit(m.main(['run', 'thesis-8m', '--t-end', '5', '--no-progress', '--mcap', {str(path)!r}]))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 130, p.stderr
    rec = open_recording(path)
    assert rec.status == "interrupted" and not rec.truncated
    assert main(["info", str(path)]) == 1
