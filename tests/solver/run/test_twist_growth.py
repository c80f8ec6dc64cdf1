"""The time run's linear growth against `gallop stability`'s eigenvalue (issue 21; docs/torsion.md 7 item 4), on the
shipped bundle cases: bundle-coupled (Den Hartog-stable, C_M' < 0, the torsional frequency next to the vertical one)
grows; the same with C_M' = 0 decays; with its detuning pendulums it decays. Small perturbations (the linear regime:
at 0.2 m the antiphase mode trades energy with the in-phase one at twice its frequency through the tension)."""

import math

import numpy as np
import pytest

from solver import simulate
from solver.model.stability import line_stability
from solver.scenario import parse_scenario, scenario_to_dict
from tests.wind_helpers import fit_growth

CELLS = 12


def small(name: str, tmp_path, cm_zero: bool = False):
    from solver import load_scenario

    doc = scenario_to_dict(load_scenario(name).with_overrides(cells_per_span=CELLS, t_end_s=120.0, every_s=0.5))
    doc["initial"]["span"][0] |= {"perturb_z_m": 0.01, "perturb_twist_deg": 0.05}
    if cm_zero:
        aero = tmp_path / "cm0.toml"
        aero.write_text('kind = "polynomial"\ncl = [0.0, -0.95, 0.0, 2.0]\ncd = [1.0]\ncm = [0.0]\n')
        doc["wind"]["aero"] = str(aero)
    return parse_scenario(doc, name)


def antiphase_growth(sc) -> tuple[float, float]:
    """(sigma [1/s], frequency [Hz]) of the spans' antiphase one-loop mode, fitted after 60 s."""
    s = np.linspace(0.0, 1.0, CELLS + 1)
    t, a = [], []
    for f in simulate(sc).frames():
        z = f.cable_xyz[:, :, 2]
        t.append(f.t_s)
        a.append(np.trapezoid((z[0] - z[1]) * np.sin(np.pi * s), s))
    t, a = np.array(t), np.array(a)
    late = t > 60.0  # the faster-decaying modes near it (0.16-0.18 Hz at -0.065 to -0.12 1/s) gone
    sigma, omega = fit_growth(t[late] - 60.0, a[late], 2.0 * math.pi * 0.19)
    return sigma, omega / (2.0 * math.pi)


def predicted(sc, freq_hz: float) -> complex:
    """The eigenvalue of `gallop stability` (as many modes as the run has twist modes) of the one-loop family
    nearest the fitted frequency."""
    modes = [m for m in line_stability(sc, modes=CELLS - 1, names="none").modes if m.k == 1]  # the run's twist modes
    return min(modes, key=lambda m: abs(m.frequency_hz - freq_hz)).eigenvalue


@pytest.mark.parametrize(
    ("name", "cm_zero", "grows"),
    [("bundle-coupled", False, True), ("bundle-coupled", True, False), ("bundle-coupled-pendulums", False, False)],
)
def test_simulated_growth_rate_is_the_stability_eigenvalue(tmp_path, name, cm_zero, grows):
    sc = small(name, tmp_path, cm_zero)
    sigma, freq = antiphase_growth(sc)
    lam = predicted(sc, freq)
    assert (sigma > 0.0) == grows
    assert (lam.real > 0.0) == grows
    assert sigma == pytest.approx(lam.real, rel=0.05)
    assert freq == pytest.approx(lam.imag / (2.0 * math.pi), rel=0.01)
