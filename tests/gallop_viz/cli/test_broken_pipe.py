"""A reader that leaves early (`gallop stability X | head -1`) ends the command quietly: no traceback, status 0."""

import subprocess
import sys


def test_closed_stdout_ends_quietly():
    cmd = [sys.executable, "-m", "gallop_viz.cli.main", "stability", "gallop-thesis-10ms", "--all"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()  # as `head -1` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0
    assert first.startswith(b"stability")
    assert "Traceback" not in err and "BrokenPipe" not in err
