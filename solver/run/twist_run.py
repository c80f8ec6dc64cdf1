"""The twist of one simulation's spans in the per-step loop (issue 21; docs/torsion.md sections 1-3, 5).

A run with [torsion] steps as A(h/2) B(h) A(h/2) (Strang 1968):
- A: every span's twist modes (`solver.model.twist_modes.SpanModes`) advance exactly with the cable frozen. The
  source is the aerodynamic moment less the static one (`solver.model.torsion.loads`, nonlinear in the twist and
  the cable's velocities at the scheme's source points) and the ice's inertial coupling -S_y y_tt - S_z z_tt. It is
  taken linear in time over the half step: its value at the start and, from a predictor step with it held, at the
  end. The cable's acceleration is the mean over the step just taken in the second half, and its linear
  extrapolation from the last two steps in the first.
- B: the cable's step as a Strang-split forced run (`Forcing.kick`, the source ODE, at the scheme's source points),
  with the twist frozen at mid-step: theta and theta_t enter the force law, -S theta_tt (theta_tt the modal
  accelerations at mid-step) the cable rows.
The twist works in SI (seconds, radians, metres) on each span's unstretched length L_n = lambda_n L. Its energy,
the work of the moment and the torsional damping's loss join the frames' (joules), with the coupling term
integral (S_y y_t + S_z z_t) theta_t dx of the kinetic energy (docs/torsion.md section 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solver.errors import InputError
from solver.model import torsion
from solver.model.twist_modes import Pendulum, SpanModes, step_exact
from solver.run.frames import Frame
from solver.scenario.torsion_list import NO_SHEDDING


@dataclass(frozen=True)
class Frozen:
    """The twist at the scheme's source points at mid-step, as the cable's step B takes it (`Forcing.kick`): theta
    [rad], theta_t [rad/s], theta_tt [rad/s^2], shape (N, P) each, and the section's coefficients."""

    section: torsion.TorsionSection
    theta: np.ndarray
    theta_t: np.ndarray
    theta_tt: np.ndarray


class Twist:
    """Twist modes a_k (sine amplitudes) and their rates per span of one conductor's tension section."""

    def __init__(self, sim) -> None:
        sc, st, scheme, f = sim.scenario, sim.statics, sim.scheme, sim.forcing
        if sc.ice_shedding:
            raise InputError(NO_SHEDDING)  # a Scenario built in code, not parsed
        self.sim, self.ts = sim, torsion.TorsionSection.build(sc)
        ts = self.ts
        N = self.N = sc.line.n_spans
        cells = sc.numerics.cells_per_span
        self.K = sc.torsion.modes or cells - 1
        self.L_m = st.L * np.asarray(st.lengths, dtype=float)  # each span's unstretched length [m]
        v, wq = scheme.source_points()
        P = v.shape[1]
        self.weights = st.L * np.broadcast_to(wq, v.shape)[:N]  # of integral dx [m] at the points
        frac = _point_fractions(scheme, P, cells)  # along each span, in [0, 1]
        self.x_points = self.L_m[:, None] * frac[None, :]
        self.x_nodes = self.L_m[:, None] * np.linspace(0.0, 1.0, cells + 1)[None, :]
        self.spans = []
        for n in range(N):
            hung = tuple(Pendulum(q.position_m * float(st.lengths[n] * st.L) / float(sc.line.span_lengths_m[n]),
                                  q.mass_kg * q.arm_m**2, q.mass_kg * st.params.g * q.arm_m)
                         for q in sc.pendulums if q.span == n + 1)  # fmt: skip
            self.spans.append(SpanModes(float(self.L_m[n]), self.K, ts.I, hung))
        self.phi_points = [m.shape(self.x_points[n]) for n, m in enumerate(self.spans)]  # (K, P) each
        self.phi_nodes = [m.shape(self.x_nodes[n]) for n, m in enumerate(self.spans)]
        self.phi_mid = self.spans[0].shape(np.array([0.5 * self.L_m[0]]))[:, 0]
        self.T_ref, self.omega_ref, self.vel_scale = st.T_ref, st.omega_ref, st.y_scale_m * st.omega_ref
        self.energy_scale_J = st.energy_scale_J
        H0 = sim.T0 * st.T_ref
        # damping: the first torsional mode of the section's longest span at the static tension (docs section 1.2)
        self.gamma = 2.0 * ts.zeta * math.pi / float(self.L_m.max()) * ts.wave_speed(H0)
        self.forcing = f
        self.aero_on = f is not None and f.aero is not None and f.U > 0.0
        self.M0 = self._moment_at_rest()
        self.a = np.zeros((N, self.K))
        self.a_t = np.zeros((N, self.K))
        self.a_tt = np.zeros((N, self.K))
        for n, sh in enumerate(sc.initial):
            self.a[n, 0] = math.radians(sh.perturb_twist_deg)
        self.acc_last = np.zeros((2, N, P))  # the cable's mean acceleration (y, z) over the last step [m/s^2]
        self.acc_before = np.zeros((2, N, P))  # ... and over the step before
        self.work_J = 0.0
        self.loss_J = 0.0

    # -- the state at points ----------------------------------------------------------------------
    def _points(self, a: np.ndarray) -> np.ndarray:
        """Modal amplitudes (N, K) -> values at the source points (N, P)."""
        return np.stack([a[n] @ self.phi_points[n] for n in range(self.N)])

    def velocities(self, t_star: float) -> tuple[np.ndarray, np.ndarray]:
        """The cable's (y_dot, z_dot) at the source points [m/s], shape (N, P) each."""
        sch = self.sim.scheme
        v = sch.source_points()[0]
        rate = np.asarray(sch._rates(), dtype=float)[:, None]
        vel = (v - rate * t_star) * self.vel_scale
        return vel[self.N :], vel[: self.N]

    def _moment(self, theta: np.ndarray, theta_t: np.ndarray, ydot: np.ndarray, zdot: np.ndarray) -> np.ndarray:
        if not self.aero_on:
            return np.zeros_like(theta)
        f = self.forcing
        return torsion.loads(self.ts, f.aero, f.U, f.rho, f.alpha0, ydot, zdot, theta, theta_t)[2]

    def _moment_at_rest(self) -> float:
        zero = np.zeros(1)
        return float(self._moment(zero, zero, zero, zero)[0])

    # -- the step ---------------------------------------------------------------------------------
    def step(self, t_star: float, dt_star: float, T: float) -> None:
        """One step A(h/2) B(h) A(h/2) of the twist and the cable (module docstring); T = T*(t_star)."""
        sim = self.sim
        h = dt_star / self.omega_ref
        y0, z0 = self.velocities(t_star)
        last, before = self.acc_last, self.acc_before
        self._half(0.5 * h, y0, z0, last + 0.5 * (last - before), last + (last - before), T)
        frozen = Frozen(self.ts, self._points(self.a), self._points(self.a_t), self._points(self.a_tt))
        sim._kick(t_star, 0.5 * dt_star, frozen)
        sim.scheme.step(T, t_star, dt_star)
        sim._kick(t_star + dt_star, 0.5 * dt_star, frozen)
        y1, z1 = self.velocities(t_star + dt_star)
        mean = np.stack([(y1 - y0) / h, (z1 - z0) / h])
        self.acc_before, self.acc_last = last, mean
        self._half(0.5 * h, y1, z1, mean, mean + 0.5 * (mean - last), sim._tension())

    def _half(self, h: float, ydot, zdot, acc0: np.ndarray, acc1: np.ndarray, T: float) -> None:
        """A: the modes over h with the cable frozen at (ydot, zdot), its acceleration going from acc0 to acc1."""
        ts = self.ts
        GJ = ts.GJ(T * self.T_ref)
        th0, tht0 = self._points(self.a), self._points(self.a_t)
        aero0 = self._moment(th0, tht0, ydot, zdot) - self.M0
        q0 = aero0 - ts.S_y * acc0[0] - ts.S_z * acc0[1]
        a1, at1, att = np.empty_like(self.a), np.empty_like(self.a), np.empty_like(self.a)
        modal = []
        for n, span in enumerate(self.spans):
            w2, V = span.modes(GJ, ts.k_g)
            eta, eta_t = V.T @ (span.M @ self.a[n]), V.T @ (span.M @ self.a_t[n])
            G0 = V.T @ (self.phi_points[n] @ (q0[n] * self.weights[n]))
            e, et = step_exact(eta, eta_t, w2, self.gamma, G0, np.zeros_like(G0), h)  # predictor: held source
            a1[n], at1[n] = V @ e, V @ et
            modal.append((w2, V, eta, eta_t, G0))
        th1, tht1 = self._points(a1), self._points(at1)
        aero1 = self._moment(th1, tht1, ydot, zdot) - self.M0
        q1 = aero1 - ts.S_y * acc1[0] - ts.S_z * acc1[1]
        loss = 0.0
        for n, (w2, V, eta, eta_t, G0) in enumerate(modal):
            G1 = V.T @ (self.phi_points[n] @ (q1[n] * self.weights[n]))
            e, et = step_exact(eta, eta_t, w2, self.gamma, G0, (G1 - G0) / h, h)
            a1[n], at1[n] = V @ e, V @ et
            att[n] = V @ (G1 - self.gamma * et - w2 * e)
            loss += 0.5 * h * self.gamma * (float(eta_t @ eta_t) + float(et @ et))
        tht_end = self._points(at1)
        self.work_J += 0.5 * h * float(np.sum(self.weights * (aero0 * tht0 + aero1 * tht_end)))
        self.loss_J += loss
        self.a, self.a_t, self.a_tt = a1, at1, att

    # -- output -----------------------------------------------------------------------------------
    def energy_J(self, t_star: float, T: float) -> float:
        """The twist's kinetic and potential energy and the coupling term of the kinetic energy [J], at t_star with
        the tension T* (a bundle's GJ_b follows it)."""
        ts, GJ = self.ts, self.ts.GJ(T * self.T_ref)
        E = 0.0
        for n, span in enumerate(self.spans):
            E += 0.5 * float(self.a_t[n] @ span.M @ self.a_t[n])
            E += 0.5 * float(self.a[n] @ span.stiffness(GJ, ts.k_g) @ self.a[n])
        if ts.S_y or ts.S_z:
            ydot, zdot = self.velocities(t_star)
            E += float(np.sum(self.weights * (ts.S_y * ydot + ts.S_z * zdot) * self._points(self.a_t)))
        return E

    def twist_deg(self) -> np.ndarray:
        """(largest |twist| at the nodes of any span, twist at mid-span of span 1) [deg]."""
        peak = max(float(np.max(np.abs(self.a[n] @ self.phi_nodes[n]))) for n in range(self.N))
        return np.degrees(np.array([peak, float(self.a[0] @ self.phi_mid)]))

    def dress(self, frame: Frame) -> Frame:
        """The frame with the twist's energy, work and loss added and its twist_deg."""
        E = self.energy_J(frame.t_star, frame.tension_star)
        return replace(
            frame,
            energy_J=frame.energy_J + E,
            energy_star=frame.energy_star + E / self.energy_scale_J,
            work_in_J=frame.work_in_J + self.work_J,
            damping_loss_J=frame.damping_loss_J + self.loss_J,
            twist_deg=self.twist_deg(),
        )


def _point_fractions(scheme, P: int, cells: int) -> np.ndarray:
    """Where the scheme's P source points lie along a span, as fractions in [0, 1]: the nodes, or m Gauss points
    of every cell (as `solver.run.spacers` reads them)."""
    if P == cells + 1:
        return np.linspace(0.0, 1.0, cells + 1)
    if P % cells == 0:
        from solver.schemes.ader_core import gauss

        xq = gauss(P // cells)[0]
        return ((np.arange(cells)[:, None] + xq[None, :]) / cells).reshape(-1)
    raise InputError(f"scheme {scheme.name} gives no source points the twist can act at")


def build(sim) -> Twist | None:
    """The simulation's twist, or None without [torsion]."""
    return Twist(sim) if sim.scenario.torsion is not None else None
