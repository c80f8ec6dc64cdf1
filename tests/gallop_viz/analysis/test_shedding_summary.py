"""The summary's `shedding` line (issue 20, part 5; gallop_viz/analysis/shedding.py) on the shipped
shedding-thesis case: its jump is the frames' largest rise of the shed span above its place before the shedding,
its closest approach the frames' smallest pair distance after it, its peak tension the shed section's, its static
tension the closed form of the new masses; the jump overshoots the static rise as a released string does."""

from __future__ import annotations

import re

import numpy as np
import pytest

from gallop_viz.analysis.shedding import SheddingJumps
from gallop_viz.analysis.summary import SummarySink
from gallop_viz.recording.format import run_info_from_json, run_info_to_json
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from solver.model.shedding import shed_static_state
from solver.scenario.shedding_list import mass_ratios


@pytest.fixture(scope="module")
def run():
    sim = simulate(load_scenario("shedding-thesis").with_overrides(t_end_s=12.0))
    kept = []

    def keep(batches):
        for b in batches:
            kept.append(b)
            yield b

    sink = SummarySink()
    for _ in run_batches_to_sinks(sim.info(), keep(sim.batches()), [sink], sim.stats):
        pass
    return sim, sink, kept


def test_the_line_is_the_frames(run):
    sim, sink, batches = run
    line = next(x for x in sink.lines() if x.startswith("shedding"))
    t = np.concatenate([b.t_s for b in batches])
    z = np.concatenate([b.cable_xyz[..., 2] for b in batches])
    gaps = np.concatenate([b.clearance_m for b in batches])[:, 0]
    tension = np.concatenate([b.section_tension_N for b in batches])[:, 1]  # B's one section
    pre, post = np.flatnonzero(t <= 2.0)[-1], t > 2.0
    row = 2  # B span 1: conductor 2 of 2, two spans each
    rise = z[post, row] - z[pre, row]
    k = np.unravel_index(np.argmax(rise), rise.shape)[0]
    assert f"jump {rise.max():.3f} m above its place before, at t = {t[post][k]:.3f} s (B span 1" in line
    assert f"closest conductors A-B {gaps[post].min():.3f} m" in line
    assert f"peak tension {tension[post].max():.1f} N after it" in line
    b = sim.sims[1]
    closed = shed_static_state(b.statics, mass_ratios(b.scenario, b.scenario.ice_shedding))
    assert f"static tension {b.statics.static_tension_N:.1f} -> {closed.tension_N[0]:.1f} N" in line
    # the frame at the shedding's step shows the line at rest: the jump starts from the static shape
    assert np.max(np.abs(z[pre, row] - z[0, row])) < 1e-9
    # a released string overshoots its new rest, by up to twice the static rise (linear), less with damping
    static_rise = 9.0 - closed.sag_m[0]
    assert 1.2 * static_rise < rise.max() < 2.0 * static_rise
    took = float(re.search(r"the ice took (\S+) J", line).group(1))
    assert took == pytest.approx(sim.stats.sheddings[0][3], rel=1e-5) and took < 0.0  # it hung below the clamps


def test_a_replay_reads_the_sheddings_back(run):
    sim, _, batches = run
    info = sim.info()
    back = run_info_from_json(*run_info_to_json(info))
    assert back.sheddings == info.sheddings
    again = SheddingJumps(back)
    for b in batches:
        again.add(b)
    first = SheddingJumps(info)
    for b in batches:
        first.add(b)
    assert again.lines() == first.lines()


def test_a_sweep_row_gets_the_jump(run):
    from gallop_viz.sweep.run import run_case
    from solver.scenario.write import scenario_to_dict

    sim, sink, _ = run
    row = run_case(scenario_to_dict(sim.scenario), "shedding-thesis")
    assert row["status"] == "ok", row["error"]
    assert row["shedding_jump_m"] == max(j.rise_m for j in sink.sheddings.jumps)
    plain = run_case(scenario_to_dict(load_scenario("thesis-steady").with_overrides(t_end_s=0.5)), "plain")
    assert plain["status"] == "ok" and "shedding_jump_m" not in plain
