"""Shared helpers of the wind tests: a one-span line in a cross wind, and modal amplitudes."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from solver import Simulation
from solver.scenario import parse_scenario

RHO = 1.225


def wind_scenario(tmp_path, cl, cd, U, d=0.03, zeta=None, freq=None, amp=0.01, t_end=15.0, cells=32, scheme="ader4"):
    """One thesis span (m = 1 kg/m, 320 m, sag 9 m) with a polynomial aero set C_L = sum cl_k x^k,
    C_D = sum cd_k x^k, x = alpha - 0, perturbed by amp metres in the two-loop mode sin(2 pi s)."""
    aero = tmp_path / "aero.toml"
    aero.write_text(f'kind = "polynomial"\ncl = {list(cl)}\ncd = {list(cd)}\n')
    doc = {
        "line": {"n_spans": 1, "diameter_m": d},
        "initial": {"perturb_z_m": amp, "perturb_loops": 2},
        "numerics": {"scheme": scheme, "cells_per_span": cells, "cfl": 0.9},
        "run": {"t_end_s": t_end, "every_steps": 1},
        "wind": {"speed_m_s": U, "aero": str(aero)},
    }
    if zeta is not None:
        doc["damping"] = {"ratio": zeta, "frequency_hz": freq}
    return parse_scenario(doc, "wind-test")


def two_loop_history(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], a [m]): a = 2 int z sin(2 pi s) ds of span 1 at every frame. The static shape under
    the wind is symmetric about mid-span, so a is the two-loop mode's amplitude alone."""
    mode = np.sin(2.0 * np.pi * sim.s)
    t, a = [], []
    for f in sim.frames():
        t.append(f.t_s)
        a.append(2.0 * np.trapezoid(f.cable_xyz[0, :, 2] * mode, sim.s))
    return np.array(t), np.array(a)


def two_loop_omega(sim: Simulation) -> float:
    """Linear frequency of the two-loop mode [rad/s]: 2 pi sqrt(T*) omega_ref at the static tension."""
    return 2.0 * math.pi * math.sqrt(sim.forcing.equilibrium_tension()) * sim.statics.omega_ref


def fit_growth(t: np.ndarray, a: np.ndarray, omega: float) -> tuple[float, float]:
    """(sigma, omega) of a = exp(sigma t) (C cos omega t + D sin omega t), least squares."""

    def residual(p: np.ndarray) -> np.ndarray:
        M = np.exp(p[0] * t)[:, None] * np.stack([np.cos(p[1] * t), np.sin(p[1] * t)], axis=1)
        return M @ np.linalg.lstsq(M, a, rcond=None)[0] - a

    sigma, om = least_squares(residual, [0.0, omega]).x
    return float(sigma), float(om)
