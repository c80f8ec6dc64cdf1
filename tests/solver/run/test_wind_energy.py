"""The 3-D state and its sources: energy balance, the still-air limit, the static state under wind."""

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.errors import InputError
from solver.scenario import parse_scenario, scenario_to_dict


def forced(scheme, cells, U=10.0, zeta=0.01, t_end=20.0, perturb=0.5):
    doc = {
        "line": {"n_spans": 2, "diameter_m": 0.04},
        "initial": {"perturb_z_m": perturb, "perturb_y_m": 0.2 * perturb, "perturb_loops": 1},
        "numerics": {"scheme": scheme, "cells_per_span": cells, "cfl": 0.9},
        "run": {"t_end_s": t_end},
        "wind": {"speed_m_s": U, "alpha0_deg": 40.0},
        "damping": {"ratio": zeta, "frequency_hz": 0.37},
    }
    return parse_scenario(doc, "forced")


def balance_error(sc) -> tuple[float, float]:
    """(|E(t) - E(0) - (W - D)| at the end, W + D) in joules."""
    frames = list(Simulation(sc).frames())
    first, last = frames[0], frames[-1]
    assert first.work_in_J == 0.0 and first.damping_loss_J == 0.0
    err = abs((last.energy_J - first.energy_J) - (last.work_in_J - last.damping_loss_J))
    return err, abs(last.work_in_J) + last.damping_loss_J


@pytest.mark.parametrize("scheme", ["ader2", "ader3"])
def test_energy_balance_closes_as_the_grid_is_refined(scheme):
    (e1, scale), (e2, _) = (balance_error(forced(scheme, n)) for n in (40, 80))
    assert scale > 500.0  # the wind did real work: galloping grew and the damping took some of it
    assert e2 < 0.01 * scale
    assert e2 < e1 / 3.0  # at least second order (Strang splitting)


def test_energy_balance_of_upwind_improves_with_the_grid():
    # upwind's numerical dissipation is large on the thesis line (MODEL.md section 5); it must shrink
    e = [balance_error(forced("upwind", n, t_end=10.0))[0] for n in (40, 80, 160)]
    assert e[0] > e[1] > e[2]


def test_damping_alone_removes_what_it_reports():
    sc = forced("ader3", 60, U=0.0, zeta=0.05, t_end=10.0)
    frames = list(Simulation(sc).frames())
    assert all(f.work_in_J == 0.0 for f in frames)
    lost = frames[-1].damping_loss_J
    drop = frames[0].energy_J - frames[-1].energy_J
    assert lost > 0.0 and drop == pytest.approx(lost, rel=0.02)


@pytest.mark.parametrize("scheme", ["upwind", "ader3"])
def test_still_air_3d_run_equals_the_2d_run(scheme):
    base = load_scenario("thesis-8m").with_overrides(scheme=scheme, cells_per_span=40, t_end_s=5.0, cfl=0.9)
    doc = scenario_to_dict(base)
    doc["line"]["diameter_m"] = 0.03
    doc["wind"] = {"speed_m_s": 0.0}
    still = parse_scenario(doc, "still")
    a, b = list(Simulation(base).frames()), list(Simulation(still).frames())
    assert len(a) == len(b)
    for fa, fb in zip(a, b, strict=True):
        assert np.all(fb.cable_xyz[..., 1] == 0.0)
        assert fb.tension_N == pytest.approx(fa.tension_N, rel=1e-12)
        np.testing.assert_allclose(fb.cable_xyz, fa.cable_xyz, rtol=0, atol=1e-9)
        assert fb.energy_J == pytest.approx(fa.energy_J, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("scheme", ["upwind", "ader3", "ader4"])
def test_static_state_under_wind_stays_put(scheme):
    sc = forced(scheme, 30, U=15.0, zeta=0.01, t_end=10.0, perturb=0.0)
    sim = Simulation(sc)
    frames = list(sim.frames())
    f0 = frames[0]
    assert f0.cable_xyz[0, 15, 1] > 1.0  # blown out downwind
    # the tension law: T^2 (T - S0) = (8/3)(q_z^2 + q_y^2), above the still-air tension
    T = sim.forcing.equilibrium_tension()
    qz, qy = sim.forcing.q
    assert T * T * (T - sim.statics.S0) == pytest.approx(8.0 / 3.0 * (qz * qz + qy * qy), rel=1e-12)
    assert f0.tension_star == pytest.approx(T, rel=1e-12) and T > sim.statics.mu
    for f in frames:
        np.testing.assert_allclose(f.cable_xyz, f0.cable_xyz, atol=1e-9)


def test_mean_drag_tilts_the_sag_plane_by_the_load_angle():
    sim = Simulation(forced("ader3", 30, U=15.0, perturb=0.0, t_end=0.1))
    f = next(sim.frames())
    qz, qy = sim.forcing.q
    y, z = f.cable_xyz[0, 15, 1], f.cable_xyz[0, 15, 2]
    assert np.degrees(np.arctan2(y, -z)) == pytest.approx(np.degrees(np.arctan2(-qy, qz)), abs=1e-9)
    # and the angle is the drag over the weight less the lift, F = rho U^2 d C / 2 with the shipped
    # table's C_D(40 deg) = 1.15, C_L(40 deg) = 0.05 (table knots)
    q = 0.5 * 1.225 * 15.0**2 * 0.04
    assert np.tan(np.arctan2(y, -z)) == pytest.approx(q * 1.15 / (9.8 - q * 0.05), rel=1e-9)


def test_modal_scheme_refuses_wind():
    with pytest.raises(InputError, match="does not carry wind"):
        Simulation(forced("modal", 16))


def final_shape(scheme: str, cells: int) -> np.ndarray:
    """(y, z) of one span after t* = 1.6 in a 15 m/s wind with 5 % damping, dt* = 0.4 / cells."""
    doc = {
        "line": {"n_spans": 1, "diameter_m": 0.04},
        "initial": {"perturb_z_m": 0.5, "perturb_y_m": 0.2, "perturb_loops": 2},
        "numerics": {"scheme": scheme, "cells_per_span": cells, "dt_star": 0.4 / cells},
        "run": {"t_end_star": 1.6, "every_steps": 10**6},
        "wind": {"speed_m_s": 15.0, "alpha0_deg": 40.0},
        "damping": {"ratio": 0.05, "frequency_hz": 0.37},
    }
    xyz = list(Simulation(parse_scenario(doc, "order")).frames())[-1].cable_xyz[0, :, 1:]
    return xyz[:: cells // 16]


@pytest.mark.slow
def test_forced_runs_converge_at_the_splitting_order():
    """Forced runs converge: ader3/ader4 show >= 1.8 on the frames' positions (the frames' Y* is the
    trapezoid rule on the nodes, second order; tests/test_wind_orders.py measures order m), upwind tends to 1."""
    ref = final_shape("ader4", 256)
    for scheme, order in (("upwind", 0.6), ("ader3", 1.8), ("ader4", 1.8)):
        e = [np.max(np.abs(final_shape(scheme, n) - ref)) for n in (16, 32, 64)]
        assert np.log2(e[1] / e[2]) > order, (scheme, e)
