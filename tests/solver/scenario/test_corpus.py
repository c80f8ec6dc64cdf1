"""The regression corpus (issue 19, item 4): each file in corpus/ is a case an earlier version got wrong,
with what `gallop run` must do now in its first lines:

    # expect: exit=N "phrase" ...          exit code, phrases that must appear in the output (stdout + stderr)
    # expect-number: "prefix" < X          the first number after prefix in the output is < X (or > X)

A refusal (exit 2) is exactly one line `gallop: error: ...` with no traceback."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from gallop_viz.cli.main import main
from tests.solver.scenario.test_bad_input import assert_one_line_error

CORPUS = sorted((Path(__file__).parent / "corpus").glob("*.toml"))
NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def expectations(path: Path) -> tuple[int, list[str], list[tuple[str, str, float]]]:
    code, phrases, numbers = None, [], []
    for line in path.read_text().splitlines():
        if line.startswith("# expect: "):
            first, *phrases = shlex.split(line[len("# expect: ") :])
            code = int(first.removeprefix("exit="))
        elif line.startswith("# expect-number: "):
            prefix, op, value = shlex.split(line[len("# expect-number: ") :])
            numbers.append((prefix, op, float(value)))
    assert code is not None, f"{path.name}: no '# expect:' line"
    return code, phrases, numbers


def test_the_corpus_is_there():
    assert len(CORPUS) >= 10


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_corpus_case(path, capsys):
    code, phrases, numbers = expectations(path)
    got = main(["run", str(path), "--no-progress"])
    out, err = capsys.readouterr()
    assert got == code, (got, out, err)
    text = out + err
    for phrase in phrases:
        assert phrase in text, (phrase, text)
    for prefix, op, value in numbers:
        x = float(NUMBER.search(text.split(prefix, 1)[1]).group())
        assert (x < value) if op == "<" else (x > value), (prefix, x, op, value)
    if code == 2:
        assert_one_line_error(code, err, *phrases)
    else:
        assert "Traceback" not in err
