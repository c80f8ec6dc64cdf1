"""Interphase spacers (issue 20, part 4): a rigid link of the static length between two conductors at a point.
Conductors that move alike feel no force and run as without it; conductors of different masses, which drift apart,
are held at the link's length to a fraction of their free relative motion there; the link makes no energy; the
force reaches the CSV and the recording; bad entries get one line."""

from __future__ import annotations

import csv
import tomllib

import numpy as np
import pytest

from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording
from solver import InputError, SimulationError, simulate
from solver.scenario import parse_scenario, scenario_to_toml

LINE = """
name = "sp"
[line]
span_m = 320.0
sag_m = 9.0
n_spans = 2
diameter_m = 0.04
[initial]
perturb_z_m = 0.5
perturb_loops = 1
[numerics]
scheme = "SCHEME"
cells_per_span = 40
cfl = 0.9
[run]
t_end_s = T_END
every_steps = 5
[damping]
coefficient_N_s_per_m2 = 0.0
[[conductor]]
name = "A"
[[conductor]]
name = "B"
attach_z_m = 4.0
mass_kg_per_m = MASS_B
"""
SPACER = '[[spacer]]\nbetween = ["A", "B"]\nspan = 1\nposition_m = 160.0\n'


def _scenario(scheme="ader3", t_end=60.0, mass_b=1.3, spacer=True, extra=""):
    text = LINE.replace("SCHEME", scheme).replace("T_END", str(t_end)).replace("MASS_B", str(mass_b))
    return parse_scenario(tomllib.loads(text + (SPACER if spacer else "") + extra), "sp")


def _run(sc):
    sim = simulate(sc)
    return sim, list(sim.batches())


def _distance_at_spacer(batches) -> np.ndarray:
    """A to B at the spacer (span 1, point 20 of 40: mid-span) in the y-z plane [m]."""
    gaps = [(b.cable_xyz[:, 2, 20] - b.cable_xyz[:, 0, 20])[:, 1:] for b in batches]
    return np.concatenate([np.linalg.norm(g, axis=1) for g in gaps])


def test_conductors_that_move_alike_feel_no_force_and_run_as_without_it():
    sim, fr = _run(_scenario("upwind", t_end=10.0, mass_b=1.0))
    _, free = _run(_scenario("upwind", t_end=10.0, mass_b=1.0, spacer=False))
    force = np.concatenate([b.spacer_force_N for b in fr])
    assert np.abs(force).max() < 1e-6
    np.testing.assert_allclose(
        np.concatenate([b.cable_xyz for b in fr]), np.concatenate([b.cable_xyz for b in free]), atol=1e-9
    )
    assert sim.info().spacers[0].length_m == pytest.approx(4.0, abs=1e-12)  # the static distance


@pytest.mark.parametrize("scheme", ["ader3", "upwind"])
def test_a_spacer_holds_conductors_that_drift_apart_at_its_length(scheme):
    _, fr = _run(_scenario(scheme))
    _, free = _run(_scenario(scheme, spacer=False))
    held, loose = _distance_at_spacer(fr), _distance_at_spacer(free)
    assert np.ptp(loose) > 0.9  # B, 30 % heavier, swings against A by about a metre without the spacer
    assert np.ptp(held) < np.ptp(loose) / 5.0
    assert np.abs(held - 4.0).max() < 0.15
    force = np.concatenate([b.spacer_force_N for b in fr])
    assert force.max() > 10.0 and force.min() < -10.0  # it pulls and pushes


def test_the_link_makes_no_energy():
    sim, fr = _run(_scenario("ader3"))
    balance = np.concatenate([b.energy_J - b.work_in_J + b.damping_loss_J for b in fr])
    motion = balance[0] - sim.info().static_energy_J
    assert (balance.max() - balance[0]) / motion < 0.02  # the same bound as without the link (1.8 % measured)
    assert fr[-1].damping_loss_J[-1] > 0.0  # the inelastic link takes energy out


def test_the_force_reaches_the_csv_and_the_recording(tmp_path, capsys):
    sc = _scenario("upwind", t_end=5.0)
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(sc))
    assert parse_scenario(tomllib.loads(path.read_text()), "sp") == sc
    out, rec = tmp_path / "s.csv", tmp_path / "s.mcap"
    assert main(["run", str(path), "--no-progress", "--csv", str(out), "--mcap", str(rec)]) == 0
    text = capsys.readouterr().out
    rows = list(csv.DictReader(open(out)))
    force = np.array([float(r["spacer_1_force_N"]) for r in rows])
    frames = np.array([f.spacer_force_N[0] for f in open_recording(rec).frames()])
    np.testing.assert_allclose(force, frames, rtol=1e-8, atol=1e-9)
    line = next(ln for ln in text.splitlines() if ln.startswith("spacer 1"))
    assert "A-B span 1 at 160 m, 4.000 m long" in line and f"{force.max():.1f} N" in line


def test_a_step_cut_is_refused_in_a_coupled_run():
    sc = _scenario("upwind", t_end=5.0, mass_b=1.0)
    text = scenario_to_toml(sc).replace("perturb_z_m = 0.5", "min_sag_m = 15.0")  # thesis-15m: slack at 2 s
    with pytest.raises(SimulationError, match="keeps one time step"):
        _run(parse_scenario(tomllib.loads(text), "sp"))


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ('between = ["A", "C"]\nspan = 1\nposition_m = 100.0', "spacer[1].between must name two different conductors"),
        ('between = ["A", "A"]\nspan = 1\nposition_m = 100.0', "spacer[1].between must name two different"),
        ('between = ["A", "B"]\nspan = 3\nposition_m = 100.0', "spacer[1].span must be a span number 1..2"),
        ('between = ["A", "B"]\nspan = 1\nposition_m = 320.0', "spacer[1].position_m must be inside span 1"),
        ('between = ["A", "B"]\nspan = 1\nposition_m = 10.0\nstiff = 1', "unknown key 'stiff' in [[spacer]] 1"),
    ],
)
def test_bad_spacers_get_one_line(entry, message):
    with pytest.raises(InputError) as err:
        _scenario(spacer=False, extra=f"[[spacer]]\n{entry}\n")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_spacer_needs_conductors():
    text = LINE.split("[[conductor]]")[0].replace("SCHEME", "upwind").replace("T_END", "1.0")
    with pytest.raises(InputError, match="joins two conductors"):
        parse_scenario(tomllib.loads(text + SPACER), "sp")
