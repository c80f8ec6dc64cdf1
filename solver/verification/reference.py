"""An independent reference solution of the cable: a sine-series Galerkin method per span.

Per span n the model is Y*_tt = T+(t) Y*_ss - 8 mu with Y* = 0 at both ends (MODEL.md section 2,
thesis eq 3.10), T+ = max(T*, 0) (slack: no compression, wave speed 0, MODEL.md section 4) and the
tension law T* = S0 + (1/(2N)) sum_n integral_0^1 w_n^2 ds (eq 3.18 for N spans).

Split off the static shape P(s) = 4 s (s - 1) (eq 3.7, P'' = 8): Y* = P + Z, Z(0) = Z(1) = 0, so

    Z_tt = T+ Z_ss + 8 (T+ - mu),                                          (1)
    integral w^2 = 16/3 - 16 integral Z + integral Z_s^2      (by parts, P' = 8 s - 4).

With Z = sum_k z_k(t) sin(k pi s), k = 1..K, (1) is exactly diagonal (the sines are the
eigenfunctions of d^2/ds^2 with these ends) and the Galerkin equations are

    z_k'' = -T+ (k pi)^2 z_k + 8 (T+ - mu) g_k,    g_k = 4 / (k pi) for odd k, 0 for even k,
    T* = S0 + (1/(2N)) sum_n [16/3 - 8 sum_k g_k z_{n,k} + sum_k (k pi)^2 z_{n,k}^2 / 2].

This is exact in space up to the modal truncation (no grid, no boundary rule): the only error is
the tail k > K, and z_k ~ k^-3 (the kinks that run in from the supports make Y_ss jump), so the
tension's truncation error falls like K^-3 and is estimated by comparing K and 2K modes. The
truncated system conserves its energy (MODEL.md section 3) exactly,

    E = sum_n [ sum_k z_k'^2 / 4 + 8 mu (-2/3 + sum_k g_k z_k / 2) ] + (N/2) T+^2,

so the energy drift of a run measures only the ODE solver's error. The static state is Z = 0 and
stays exactly steady. In slack (T* <= 0) every mode falls freely (z_k'' = -8 mu g_k): no division
by the wave speed anywhere. The kink of T+ at T* = 0 is located by an event and the integration
restarted there, so the solver never steps across it.

Limit of the method (and of the model) in slack: a slack span falls freely while its ends stay
put, so Y* at the ends becomes discontinuous (the continuous model has a boundary layer narrower
than any grid, MODEL.md section 4 and solver/schemes/upwind.py). Its sine coefficients then decay
only like k^-1, integral Z_s^2 grows with K, and the tension comes back sooner the more modes are
kept: in the slack cases the reference converges at about first order in K (thesis-6m, t* <= 10:
max |T_64 - T_128| = 0.09 in T*, against 7.6e-5 for thesis-8m). The K-vs-2K estimate reports it.

Time integration: scipy's solve_ivp (DOP853 by default) at a tight tolerance.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from solver.errors import InputError
from solver.model import cable as model
from solver.model.modes import ModalCable, mode_numbers, project_sines
from solver.model.statics import Statics, solve_statics
from solver.scenario import InitialShape, Scenario

#: Default number of sine modes per span.
DEFAULT_MODES = 256


def shape_coefficients(shape: InitialShape, statics: Statics, modes: int) -> np.ndarray:
    """Sine coefficients of Z0 = Y0* - P of one span's initial shape, exactly where it is analytic.

    A scaled static shape f P has Z0 = (f - 1) P with coefficients (f - 1) (-32 / (k pi)^3) for odd k.
    A user profile (the same cubic spline that the simulation samples) is projected by composite
    Gauss-Legendre quadrature (`solver.model.modes.project_sines`).
    """
    k = mode_numbers(modes)
    if shape.kind in ("factor", "min_sag"):
        f = shape.value if shape.kind == "factor" else shape.value / statics.params.sag
        odd = (np.rint(k).astype(int) % 2) == 1
        return np.where(odd, (f - 1.0) * (-32.0) / (k * math.pi) ** 3, 0.0)
    spline = CubicSpline(np.asarray(shape.x_m) / statics.params.span, np.asarray(shape.z_m) / statics.y_scale_m)
    return project_sines(lambda s: spline(s) - 4.0 * s * (s - 1.0), modes)


@dataclass
class ReferenceResult:
    """Reference history at the requested times. tension_star is T* from the tension law (negative
    while slack); the physical tension is max(T*, 0) * T_ref. truncation_star estimates the tension's
    modal-truncation error, max over t of |T_K - T_2K| (None if not estimated)."""

    t_star: np.ndarray
    tension_star: np.ndarray
    energy_star: np.ndarray
    z: np.ndarray  # (times, n_spans, K) coefficients of Z
    zt: np.ndarray  # (times, n_spans, K) their time derivatives
    system: ModalCable
    statics: Statics
    wall_s: float
    n_rhs: int
    truncation_star: float | None = None

    @property
    def tension_plus(self) -> np.ndarray:
        return np.maximum(self.tension_star, 0.0)

    @property
    def energy_drift(self) -> float:
        """max |E - E0| / |E0| over the output times."""
        return float(np.max(np.abs(self.energy_star - self.energy_star[0])) / abs(self.energy_star[0]))

    def shape(self, i: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Y*, v, w) at output i and points s, each (n_spans, len(s))."""
        return self.system.nodes(self.z[i], self.zt[i], s, float(self.t_star[i]))


def _integrate(
    system: ModalCable, z0: np.ndarray, t_out: np.ndarray, rtol: float, atol: float, method: str
) -> tuple[np.ndarray, np.ndarray, int]:
    """Integrate y = (z, z') to the times t_out, restarting at every zero of T* (the kink of T+).

    The step is capped at 2 / (K pi c_max), c_max from the largest tension the energy allows
    (model.tension_bound_star): a longer trial step is unstable for the top mode, and because the
    tension law feeds the mode amplitudes back into the frequency such a trial can overflow before
    the error control rejects it (harmless, but it would print warnings).
    """
    N, K = z0.shape
    E0 = system.energy(z0, np.zeros_like(z0))
    T_bound = model.tension_bound_star(E0, system.tension(z0), N, system.mu, system.S0)
    max_step = 2.0 / (K * math.pi * math.sqrt(max(T_bound, 1e-6)))
    n = N * K

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        z = y[:n].reshape(N, K)
        return np.concatenate([y[n:], system.acceleration(z, system.tension(z)).ravel()])

    def slack_event(t: float, y: np.ndarray) -> float:
        return system.tension(y[:n].reshape(N, K))

    slack_event.terminal = True  # type: ignore[attr-defined]
    y = np.concatenate([z0.ravel(), np.zeros(n)])
    out = np.empty((len(t_out), 2 * n))
    t, nfev = float(t_out[0]), 0
    t_end = float(t_out[-1])
    # A small first step at every (re)start: after a slack phase the system is non-stiff (c = 0)
    # and the default step guess would be far too long for the tension that comes back.
    first_step = min(1e-3, 0.01 / (K * math.pi), max(t_end - t, 1e-12))
    out[0], done = y, 1
    while done < len(t_out):
        sol = solve_ivp(
            rhs,
            (t, t_end),
            y,
            method=method,
            t_eval=t_out[done:],
            rtol=rtol,
            atol=atol,
            events=slack_event,
            first_step=first_step,
            max_step=max_step,
        )
        nfev += sol.nfev
        if sol.status < 0:
            raise InputError(f"reference integration failed at t* = {t:.4g}: {sol.message}")
        got = len(sol.t)
        if got:  # (solve_ivp leaves y a list when no output time fell before the event)
            out[done : done + got] = np.asarray(sol.y).T
            done += got
        if sol.status == 0:
            break
        # Step just past the zero of T* so the restarted solver sees the other side of the kink.
        t, y = float(sol.t_events[0][-1]), sol.y_events[0][-1]
        dt = max(1e-12, 1e-10 * max(abs(t), 1.0))
        y = y + dt * rhs(t, y)
        t += dt
        while done < len(t_out) and t_out[done] <= t:  # an output inside the 1e-10 nudge
            out[done] = y
            done += 1
    z = out[:, :n].reshape(-1, N, K)
    zt = out[:, n:].reshape(-1, N, K)
    return z, zt, nfev


def reference_run(
    scenario: Scenario,
    t_star_out: np.ndarray,
    modes: int = DEFAULT_MODES,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    method: str = "DOP853",
    estimate_truncation: bool = False,
) -> ReferenceResult:
    """Reference solution of a scenario at the times t_star_out (increasing, starting at >= 0).

    With estimate_truncation the run is repeated with 2K modes and truncation_star set to
    max |T_K - T_2K| (the K^-3 tail makes the 2K run about 8x more accurate than this estimate).
    """
    t_out = np.asarray(t_star_out, dtype=float)
    if t_out.ndim != 1 or len(t_out) == 0 or np.any(np.diff(t_out) <= 0) or t_out[0] < 0:
        raise InputError("reference times must be a non-empty increasing array of t* >= 0")
    if modes < 1:
        raise InputError(f"modes must be >= 1, got {modes}")
    statics = solve_statics(scenario.line)
    N = scenario.line.n_spans
    system = ModalCable(N, statics.mu, modes)
    z0 = np.stack([shape_coefficients(sh, statics, modes) for sh in scenario.initial])
    if t_out[0] > 0:
        t_full = np.concatenate([[0.0], t_out])
    else:
        t_full = t_out
    start = time.perf_counter()
    z, zt, nfev = _integrate(system, z0, t_full, rtol, atol, method)
    wall = time.perf_counter() - start
    if t_out[0] > 0:
        z, zt = z[1:], zt[1:]
    T = np.array([system.tension(zi) for zi in z])
    E = np.array([system.energy(zi, zti) for zi, zti in zip(z, zt, strict=True)])
    res = ReferenceResult(t_out, T, E, z, zt, system, statics, wall, nfev)
    if estimate_truncation:
        fine = reference_run(scenario, t_out, 2 * modes, rtol, atol, method)
        res.truncation_star = float(np.max(np.abs(fine.tension_plus - res.tension_plus)))
    return res
