"""Property-based fuzzing of scenario values and command-line options (issue 19, item 4).

Every generated case either runs to a summary with finite numbers (exit 0) and energy within the goal of
issue 19 (at most 1 % of the motion's energy made) or a summary line that says the scheme made more, or is
refused with exactly one line `gallop: error: ...` (exit 2) - never a traceback, never nan/inf in a summary.
Values: finite, infinite, NaN, zero, negative, huge, wrong types,
missing keys, extra keys. Runs are kept short (t_end <= 0.2 s, <= 40 cells) so the fuzzing stays cheap.
The corpus of hand-found cases lives in `tests/solver/scenario/test_bad_input.py` and `test_model_range.py`.
"""

from __future__ import annotations

import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from gallop_viz.cli.main import main  # noqa: E402

# the examples' count and seed come from the profile of tests/conftest.py: "ci" (fixed, 80) by default,
# "deep" for a random search: pytest tests/solver/scenario/test_fuzz.py --hypothesis-profile=deep

ODD = st.one_of(
    st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.just(0.0), st.just(-1.0), st.just(1e300),
    st.just(-1e300), st.just("x"), st.just(True), st.just([1.0]), st.just({}),
)  # fmt: skip
#: (table, key, a sound value) - each key gets either a sound value near it or an odd one
KEYS = [
    ("line", "mass_kg_per_m", 1.0), ("line", "EA_N", 2.156e7), ("line", "span_m", 320.0),
    ("line", "sag_m", 9.0), ("line", "n_spans", 2), ("line", "string_length_m", 3.0),
    ("initial", "factor", 0.9), ("initial", "perturb_z_m", 0.1),
    ("numerics", "cells_per_span", 20), ("numerics", "cfl", 0.5),
    ("run", "t_end_s", 0.2), ("run", "every_s", 0.02),
]  # fmt: skip


def _value(draw, sound):
    if draw(st.booleans()):
        return draw(ODD)
    if isinstance(sound, int) and not isinstance(sound, bool):
        return draw(st.integers(min_value=-3, max_value=min(3 * sound, 40)))
    v = draw(st.floats(min_value=-3 * abs(sound), max_value=3 * abs(sound), allow_nan=False))
    # a tiny positive step, cadence or cell count is a valid but long run (its cost is another test's):
    # keep runs short here
    return v if v <= 0.0 or v >= 0.2 * abs(sound) else float(sound)


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{}"
    return str(v)


@st.composite
def scenarios(draw):
    tables: dict[str, dict] = {"line": {}, "initial": {}, "numerics": {"scheme": "upwind"}, "run": {}}
    for table, key, sound in KEYS:
        choices = ["sound"] * 4 + ["fuzz"] + ([] if key == "t_end_s" else ["missing"])
        choice = draw(st.sampled_from(choices))
        if choice == "sound":
            tables[table][key] = sound
        elif choice == "fuzz":
            tables[table][key] = _value(draw, sound)
    tables["numerics"]["scheme"] = draw(st.sampled_from(["upwind", "ader3", "modal", "ader2-eno", "magic"]))
    if draw(st.integers(0, 19)) == 7:
        tables["line"]["extra_key"] = 1.0
    run = tables["run"]
    if isinstance(run.get("t_end_s"), float | int) and not isinstance(run.get("t_end_s"), bool):
        run["t_end_s"] = min(run["t_end_s"], 0.2) if math.isfinite(run["t_end_s"]) else run["t_end_s"]
    cells = tables["numerics"].get("cells_per_span")
    if isinstance(cells, int) and not isinstance(cells, bool) and cells > 40:
        tables["numerics"]["cells_per_span"] = 40
    lines = ['name = "fuzz"']
    for name, t in tables.items():
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_toml(v)}" for k, v in t.items())
    return "\n".join(lines) + "\n"


def _check(code: int, out: str, err: str) -> None:
    assert "Traceback" not in err, err
    if code == 0:
        summary = out.lower()
        assert " nan" not in summary and " inf " not in summary and "inf n" not in summary, out
        if "energy rise  largest" in out:  # energy made by the scheme: within the goal, or said so (never silent)
            rise = float(out.split("energy rise  largest ")[1].split("(")[1].split(" %")[0])
            assert rise <= 1.0 or "check        the scheme made" in out, out
        return
    assert code == 2, (code, err)
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("gallop: compiling")]
    lines = [ln for ln in lines if "kernels ready" not in ln]
    assert len(lines) == 1 and lines[0].startswith("gallop: error: "), err


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=scenarios())
def test_fuzzed_scenarios_run_or_are_refused_in_one_line(text, tmp_path_factory, capsys):
    path = tmp_path_factory.mktemp("fuzz") / "case.toml"
    path.write_text(text)
    code = main(["run", str(path), "--no-progress"])
    out, err = capsys.readouterr()
    _check(code, out, err)


OPTIONS = st.lists(
    st.sampled_from([
        ["--cfl", "0.5"], ["--cfl", "nan"], ["--cfl", "-1"], ["--cfl", "1e9"], ["--dt", "0"], ["--dt", "inf"],
        ["--dt", "1e-3"], ["--t-end", "0.1"], ["--t-end", "-5"], ["--t-end", "nan"], ["--every", "3"],
        ["--every", "0"], ["--every", "0.05s"], ["--every", "xs"], ["--cells-per-span", "3"],
        ["--cells-per-span", "16"], ["--cells-per-span", "1.5"], ["--scheme", "ader3"], ["--scheme", "nope"],
    ]),
    max_size=4,
)  # fmt: skip


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(opts=OPTIONS)
def test_fuzzed_options_run_or_are_refused_in_one_line(opts, capsys):
    argv = ["run", "thesis-8m", "--no-progress", "--t-end", "0.2", "--cells-per-span", "20"]
    argv += [x for o in opts for x in o]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusal of a malformed option
        code = exc.code
    out, err = capsys.readouterr()
    if code == 2 and err.startswith("usage:"):  # argparse: usage line + one error line
        assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("gallop run: error:"), err
        return
    _check(code, out, err)
