"""perturb_z_m / perturb_y_m in still air (no [wind], no [damping]) move the run (issue 19: both were
accepted and ignored, 0.000 m of motion and a flat tension). A vertical perturbation runs the 2-D model;
an across one runs the 3-D model with zero wind and zero damping. Each must be the same run as the one
with an explicit `[damping] coefficient_N_s_per_m2 = 0` (the 3-D path, which always honoured them)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from solver import Simulation
from solver.errors import InputError
from solver.scenario.parse import parse_scenario

SHIPPED = Path(__file__).resolve().parents[3] / "solver" / "scenario" / "shipped"
RUN = dict(scheme="upwind", cells_per_span=50, cfl=0.9, t_end_s=6.0, every_s=0.1)


def scenario(key: str, amplitude: float, damping: bool = False, **run):
    toml = (SHIPPED / "thesis-steady.toml").read_text()
    toml = toml.replace("factor = 1.0", f"factor = 1.0\n{key} = {amplitude}")
    if damping:
        toml += "\n[damping]\ncoefficient_N_s_per_m2 = 0.0\n"
    return parse_scenario(tomllib.loads(toml), "perturbed").with_overrides(**(RUN | run))


def history(sc):
    sim = Simulation(sc)
    frames = list(sim.frames())
    T = np.array([f.tension_N for f in frames])
    xyz = np.stack([f.cable_xyz for f in frames])
    return sim, T, xyz


def test_vertical_perturbation_moves_the_still_air_run():
    sim, T, xyz = history(scenario("perturb_z_m", 0.5))
    assert sim.forcing is None  # the 2-D model
    mid = xyz.shape[2] // 2
    D = sim.scenario.line.sag
    lift0 = xyz[0, :, mid, 2] - (-D)
    # sin(pi / 2) = 1 at mid-span: 0.5 m above the static sag (to the cell averages' O(ds^2) reconstruction)
    np.testing.assert_allclose(lift0, 0.5, atol=5e-3)
    motion = np.abs(xyz[..., 2] - xyz[0, None, ..., 2]).max()
    assert 0.3 < motion < 1.5  # it moves, on the order of its 0.5 m
    assert (T.max() - T.min()) / T[0] > 1e-3  # and the tension changes (was flat)
    # the same motion as the 3-D path with zero damping
    _, T3, xyz3 = history(scenario("perturb_z_m", 0.5, damping=True))
    np.testing.assert_allclose(T, T3, rtol=1e-9)
    np.testing.assert_allclose(xyz[..., 2], xyz3[..., 2], atol=1e-8)


def test_across_perturbation_runs_the_3d_model_in_still_air():
    sim, T, xyz = history(scenario("perturb_y_m", 0.5))
    assert sim.forcing is not None and sim.forcing.U == 0.0 and sim.forcing.c_star == 0.0
    mid = xyz.shape[2] // 2
    np.testing.assert_allclose(xyz[0, :, mid, 1], 0.5, atol=5e-3)
    assert np.abs(xyz[..., 1] - xyz[0, None, ..., 1]).max() > 0.3  # it swings across
    assert (T.max() - T.min()) / T[0] > 1e-3
    _, T3, xyz3 = history(scenario("perturb_y_m", 0.5, damping=True))
    np.testing.assert_allclose(T, T3, rtol=1e-12)
    np.testing.assert_allclose(xyz, xyz3, atol=1e-9)


def test_across_perturbation_with_a_scheme_without_3d_is_refused():
    with pytest.raises(InputError, match="does not carry out-of-plane motion .perturb_y_m.; use one of"):
        Simulation(scenario("perturb_y_m", 0.5, scheme="modal", cfl=0.5))
