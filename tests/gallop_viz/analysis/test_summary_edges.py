"""The end-of-run summary at the edges (issue 19): a release from the straight chord (E0 = 0), a line of
several tension sections, and the lines that were noise (a rise of 0.00 m, galloping without wind, one
line a span on a long line, wall and solver times that were not measured)."""

from __future__ import annotations

import csv
import math
import re
import tomllib
from pathlib import Path

import pytest

from gallop_viz.analysis.summary import SummarySink
from gallop_viz.cli.main import main
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import schemes, simulate
from solver.scenario.parse import parse_scenario

SHIPPED = Path(__file__).resolve().parents[3] / "solver" / "scenario" / "shipped"
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|nan|inf)", re.I)


def toml_of(name: str, *edits: tuple[str, str]) -> str:
    text = (SHIPPED / f"{name}.toml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    return text


def run_cli(capsys, tmp_path: Path, text: str, *args: str) -> tuple[int, list[str]]:
    path = tmp_path / "case.toml"
    path.write_text(text)
    code = main(["run", str(path), "--no-progress", *args])
    return code, capsys.readouterr().out.splitlines()


def summarise(text: str, name: str = "case", batches=None, **overrides) -> SummarySink:
    sim = simulate(parse_scenario(tomllib.loads(text), name).with_overrides(**overrides))
    sink = SummarySink()
    for _ in run_batches_to_sinks(sim.info(), batches(sim) if batches else sim.batches(), [sink], sim.stats):
        pass
    return sink


@pytest.mark.parametrize("scheme", schemes.names())
def test_release_from_the_straight_chord_summarises_for_every_scheme(capsys, tmp_path, scheme):
    text = toml_of("thesis-steady", ("factor = 1.0", "factor = 0.0"))
    code, lines = run_cli(capsys, tmp_path, text, "--scheme", scheme, "--cells-per-span", "20", "--t-end", "1")
    if not schemes.get(scheme).slack_start:  # released slack: refused (tests/solver/run/test_slack_energy.py)
        assert code == 2 and not lines
        return
    assert code == 0
    energy = next(line for line in lines if line.startswith("energy"))
    for line in lines:
        assert not re.search(r"\b(nan|inf)\b", line, re.I), line
    assert all(math.isfinite(float(x)) for x in NUMBER.findall(energy))


def test_sections_each_against_their_own_static_tension_in_order(capsys, tmp_path):
    text = toml_of("line-sections", ("t_end_s = 60.0", "t_end_s = 1.0"))
    code, lines = run_cli(capsys, tmp_path, text)
    assert code == 0
    idx = [i for i, line in enumerate(lines) if line.startswith("section ")]
    assert len(idx) == 3 and idx == list(range(idx[0], idx[0] + 3))  # consecutive, nothing between them
    ratios = {}
    for k, i in enumerate(idx):
        m = re.search(r"static ([\d.]+) N.*peak ([\d.]+) N \(([\d.]+) x static\)", lines[i])
        assert lines[i].startswith(f"section {k + 1} "), lines[i]
        static, peak, ratio = map(float, m.groups())
        assert ratio == pytest.approx(peak / static, abs=1e-3)
        ratios[k + 1] = (peak, ratio)
    peak_line = next(line for line in lines if line.startswith("peak tension"))
    m = re.search(r"([\d.]+) N horizontal \(section (\d)\) = ([\d.]+) x its static", peak_line)
    peak, sec, ratio = float(m[1]), int(m[2]), float(m[3])
    assert peak == max(p for p, _ in ratios.values()) and ratios[sec] == (peak, ratio)


def test_no_rise_line_within_the_models_accuracy_and_one_beyond_it():
    wind = summarise(toml_of("gallop-thesis-10ms"), t_end_s=2.0)
    assert 0.0 <= wind.rise <= wind.rise_tol_m  # the clamps lift as the strings swing: not a rise
    assert not [line for line in wind.lines() if "rises" in line]
    # released from twice the static shape upside down: the cable flies metres above its supports
    up = summarise(toml_of("thesis-steady", ("factor = 1.0", "factor = -0.5")), t_end_s=1.0, cells_per_span=40)
    line = next(line for line in up.lines() if "rises" in line)
    assert float(re.search(r"rises ([\d.]+) m", line)[1]) > 1.0


def test_no_galloping_lines_for_a_vertical_release_in_still_air():
    sink = summarise(toml_of("thesis-8m"), t_end_s=2.0)
    lines = sink.lines()
    assert not [line for line in lines if line.startswith("galloping")]
    assert [line for line in lines if line.startswith("peak tension")]


def test_a_long_line_shows_its_worst_spans_and_writes_the_rest(tmp_path):
    text = toml_of(
        "gallop-thesis-10ms", ("n_spans = 2", "n_spans = 14"), ("cells_per_span = 40", "cells_per_span = 10")
    )
    sim_text = text
    sink = summarise(sim_text, t_end_s=1.0)
    gal = [line for line in sink.lines() if line.startswith("galloping")]
    assert len(gal) == 6 and "9 more" in gal[-1] and "--csv" in gal[-1]
    sink.span_table_path = tmp_path / "spans.csv"
    gal = [line for line in sink.lines() if line.startswith("galloping")]
    rows = list(csv.DictReader(sink.span_table_path.open()))
    assert [int(r["span"]) for r in rows] == list(range(1, 15)) and str(sink.span_table_path) in gal[-1]
    shown = [float(re.search(r"span \d+: ([\d.]+) m", line)[1]) for line in gal[:-1]]
    assert min(shown) >= max(sorted(float(r["total_m"]) for r in rows)[:-5]) - 5e-4  # the largest five


def test_gallop_run_writes_the_span_table_beside_the_csv(capsys, tmp_path):
    edits = ("n_spans = 2", "n_spans = 14"), ("cells_per_span = 40", "cells_per_span = 10")
    text = toml_of("gallop-thesis-10ms", *edits)
    out = tmp_path / "run.csv"
    code, lines = run_cli(capsys, tmp_path, text, "--t-end", "1", "--csv", str(out))
    table = Path(f"{out}.spans.csv")
    assert code == 0 and f"every span in {table}" in [line for line in lines if line.startswith("galloping")][-1]
    assert len(list(csv.DictReader(table.open()))) == 14
    # an existing table is not replaced without --overwrite: the note says how to get it instead
    out.unlink()
    code, lines = run_cli(capsys, tmp_path, text, "--t-end", "1", "--csv", str(out))
    assert code == 0 and "--overwrite" in [line for line in lines if line.startswith("galloping")][-1]


def test_replay_and_interrupt_say_what_is_known(capsys, tmp_path):
    mcap = tmp_path / "run.mcap"
    text = toml_of("thesis-8m")
    code, _ = run_cli(capsys, tmp_path, text, "--t-end", "1", "--mcap", str(mcap))
    assert code == 0
    assert main(["replay", str(mcap)]) == 0
    wall = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("wall time"))
    assert "0.00 s" not in wall.split("(")[0] and "replay" in wall

    def stopped(sim):  # Ctrl-C after the first batch
        it = sim.batches(8)
        yield next(it)
        raise KeyboardInterrupt

    sim = simulate(parse_scenario(tomllib.loads(text), "case").with_overrides(t_end_s=1.0))
    sink = SummarySink()
    with pytest.raises(KeyboardInterrupt):
        for _ in run_batches_to_sinks(sim.info(), stopped(sim), [sink], sim.stats):
            pass
    wall = sink.lines()[-1]
    assert "0.00 s" not in wall and "interrupted at t = " in wall


def test_energy_drifts_of_the_verification_are_finite_from_the_straight_chord():
    """`gallop verify cable --scenario` on a release from the straight chord (E0 = 0) printed an energy drift
    of inf for every scheme: the drift is then relative to the motion's energy E0 - E_static."""
    import numpy as np

    from gallop_viz.analysis.verify_cable import DT_OUT_STAR, Row, run_case
    from solver.verification.reference import reference_run  # its own E0 is the series' (-4e-5), not 0

    sc = parse_scenario(tomllib.loads(toml_of("thesis-steady", ("factor = 1.0", "factor = 0.0"))), "chord")
    t = DT_OUT_STAR * np.arange(round(1.0 / DT_OUT_STAR) + 1)
    ref = reference_run(sc, t, modes=32)
    row = run_case(sc, Row("upwind", 20, None, dt_star=DT_OUT_STAR), t, ref)
    assert row.status == "ok", row.status
    assert math.isfinite(row.drift) and 0.0 < row.drift < 1.0  # upwind loses a share of the motion's energy
