"""Wind and structural damping in the scaled model: the 3-D state and its sources (issue 6, items 1-5).

Out-of-plane motion. Z*(s, t) is the displacement across the line (drawn as y, downwind positive),
scaled like the vertical Y*: y = eps L Z*. Each direction obeys the same wave operator (eq 3.10) with
its own force, and the tension feels both (X*_s + (1/2)(Y*_s^2 + Z*_s^2) = T*):

    Y*_tt = T* Y*_ss - 8 mu + f_z,    Z*_tt = T* Z*_ss + f_y,
    T*(t) = S0 + (1/(2N)) sum_n int_0^1 (Y*_s^2 + Z*_s^2) ds.

A force per length F [N/m] is the scaled acceleration f = 8 mu F / (m g): gravity g is 8 mu, since
eps L omega_ref^2 = eps^3 EA / (m L) and 8 mu = m g L / (eps^3 EA). Velocities: y_dot = eps L omega_ref Z*_t.
Damping -c (y_dot, z_dot) per length is f = -c* (Z*_t, Y*_t) with c* = c / (m omega_ref).

Static state under wind. At rest the section feels the constant aerodynamic force F0 = F(0, 0) (mean
drag and the lift at alpha0); it joins gravity: q_z = mu - f_z0 / 8, q_y = -f_y0 / 8, and every span hangs
in the tilted parabola Y* = (4 q_z / T) s (s - 1), Z* = (4 q_y / T) s (s - 1) with T the root of
T^2 (T - S0) = (8/3)(q_z^2 + q_y^2) (the tension law for these shapes); without wind T = mu.

State and well-balancing. Each direction is written as the thesis's system (eq 3.12) with
v = Y*_t + b t, b = 8 q (the static load), w = Y*_s, so v_t = T* w_s + (f - f0), w_t = v_s and the
span ends hold v = b t. A 3-D run stacks 2 N rows (N vertical, N across) with one b per row (scheme
`vb_rate`); the dynamic source f - f0 vanishes for a section at rest, so the span ends need no
source and the static state under wind is as steady as the still-air one is.

Sources in the schemes, two methods (scheme attribute `source_method`):
- "predictor" (every ADER scheme, the default): the sources sit inside the ADER step. The local
  space-time predictor solves v_t = T* w_s + S by a Picard iteration of its time series, and the
  finite-volume update adds the space-time Gauss average of S (`schemes/ader_source.py`, `point_source`
  below). Order m is kept in forced runs: bench/forced_orders.py, tests/test_wind_orders.py.
- "strang" (upwind; ADER on request): Strang splitting, a half step of the source ODE, the scheme's
  step, a half step (Strang 1968), with the clock advanced in the transport step only (the source ODE
  is autonomous in the velocities Y*_t = v - b t). The source ODE is pointwise (no derivatives in s):
  it is integrated by classical RK4 at the scheme's own source points (upwind: nodes; ADER: the m Gauss
  points of each cell). The splitting error is second order in time: upwind stays first order, an ADER
  scheme run this way becomes second order in forced runs. The aerodynamic time scale 1/|sigma|
  (10 .. 100 s) is long against dt, so the splitting constant is small unless the damping is strong.

Energy balance. E = sum_n int ((1/2)(Y*_t^2 + Z*_t^2) + 8 mu Y*) ds + (N/2) T+^2 (MODEL.md section 3 with
Z*) changes by the work of the forces: dE/dt = sum_n int (f_z Y*_t + f_y Z*_t) ds. The work of the
dynamic part and the damping loss are integrated with the same quadrature as the velocities (the RK4
stages; the predictor's space-time Gauss rule); the work of the constant F0 is F0 times the
displacement, sum_n int (f_z0 (Y* - Y*(0)) + f_y0 (Z* - Z*(0))) ds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from solver.model.aero import AeroSet, forces, load_aero
from solver.model.cable import trapezoid_total
from solver.model.statics import Statics

if TYPE_CHECKING:  # the model knows the scenario's type only (no import of the layer above)
    from solver.scenario import Scenario


@dataclass(frozen=True)
class Forcing:
    """Wind and damping of a run in scaled units (see the module docstring)."""

    n_spans: int
    mu: float
    S0: float
    aero: AeroSet | None
    U: float
    rho: float
    d: float
    alpha0: float  # [rad]
    c_star: float  # scaled damping coefficient c / (m omega_ref)
    vel_scale: float  # m/s per unit of Y*_t
    force_scale: float  # scaled acceleration per N/m: 8 mu / (m g)
    fy0: float  # static aerodynamic acceleration across the line (scaled)
    fz0: float  # ... and vertical
    #: sum lambda^3 / Lambda over the section's span lengths (docs/sections.md); 1 for equal spans.
    r3: float = 1.0

    @staticmethod
    def build(sc: Scenario, st: Statics) -> Forcing:
        p = st.params
        vel_scale = st.y_scale_m * st.omega_ref
        force_scale = 8.0 * st.mu / (p.m * p.g)
        n_sub = sc.bundle.subconductors if sc.bundle is not None else 1  # a bundle: n subconductors' drag
        aero, U, rho, d, alpha0 = None, 0.0, 1.225, sc.section.iced_diameter_m * n_sub, 0.0
        if sc.wind is not None:
            aero, U, rho = load_aero(sc.wind.aero), sc.wind.speed_m_s, sc.wind.air_density_kg_m3
            alpha0 = math.radians(sc.wind.alpha0_deg)
        c = sc.damping.coefficient(p.m) if sc.damping is not None else 0.0
        fy0 = fz0 = 0.0
        if aero is not None and U > 0.0:
            Fy, Fz = forces(aero, U, rho, d, alpha0, np.zeros(1), np.zeros(1))
            fy0, fz0 = float(Fy[0]) * force_scale, float(Fz[0]) * force_scale
        r3 = 1.0 if st.equal_spans else float(np.sum(st.lengths**3) / st.Lambda)
        return Forcing(p.n_spans, st.mu, st.S0, aero, U, rho, d, alpha0, c / (p.m * st.omega_ref), vel_scale,
                       force_scale, fy0, fz0, r3)  # fmt: skip

    # -- statics ---------------------------------------------------------------------------------
    @property
    def q(self) -> tuple[float, float]:
        """Static loads (q_z, q_y) in units of the scaled weight: b = 8 q per direction."""
        return self.mu - self.fz0 / 8.0, -self.fy0 / 8.0

    @cached_property
    def vb_rate(self) -> np.ndarray:
        """Boundary rates b of the 2 N rows: v = b t* at every span end (one array per Forcing: the
        schemes' compiled loops key their cached tables on its identity; do not change it in place)."""
        qz, qy = self.q
        out = np.repeat([8.0 * qz, 8.0 * qy], self.n_spans)
        out.flags.writeable = False
        return out

    def equilibrium_tension(self) -> float:
        """Root of T^2 (T - S0) = (8/3)(q_z^2 + q_y^2): the tension of the static state under wind
        (times sum lambda^3 / Lambda on a section of unequal spans)."""
        qz, qy = self.q
        rhs = (8.0 / 3.0) * (qz * qz + qy * qy) * self.r3
        if qy == 0.0 and qz == self.mu:
            return self.mu
        from scipy.optimize import brentq  # a wind run's own import (a run without wind returns above)

        lo = max(self.S0, 0.0)
        hi = lo + 1.0
        while hi * hi * (hi - self.S0) < rhs:
            hi *= 2.0
        return float(brentq(lambda T: T * T * (T - self.S0) - rhs, lo, hi, xtol=1e-14, rtol=1e-15))

    def equilibrium(self, s: np.ndarray, length: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(Y*, Z*) of the static state under wind at s (one span of `length` reference units)."""
        T = self.equilibrium_tension()
        qz, qy = self.q
        base = s * (s - 1.0) if length == 1.0 else length * length * s * (s - 1.0)
        return 4.0 * qz / T * base, 4.0 * qy / T * base

    # -- the source ODE --------------------------------------------------------------------------
    def accelerations(
        self, yt: np.ndarray, zt: np.ndarray, twist=None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Dynamic aerodynamic (f_y - f_y0, f_z - f_z0) and damping accelerations (scaled), for the
        scaled velocities Z*_t = yt (across) and Y*_t = zt (vertical); with `twist` (a `solver.run.twist_run.Frozen`
        at the same points) the forces of the twisting section (`solver.model.torsion.loads`)."""
        if self.aero is not None and self.U > 0.0 and twist is not None:
            from solver.model.torsion import loads

            vy, vz = self.vel_scale * yt, self.vel_scale * zt
            Fy, Fz, _ = loads(twist.section, self.aero, self.U, self.rho, self.alpha0, vy, vz, twist.theta,
                              twist.theta_t)  # fmt: skip
            ay, az = Fy * self.force_scale - self.fy0, Fz * self.force_scale - self.fz0
        elif self.aero is not None and self.U > 0.0:
            Fy, Fz = forces(self.aero, self.U, self.rho, self.d, self.alpha0, self.vel_scale * yt, self.vel_scale * zt)
            ay, az = Fy * self.force_scale - self.fy0, Fz * self.force_scale - self.fz0
        else:
            ay, az = np.zeros_like(yt), np.zeros_like(zt)
        return ay, az, -self.c_star * yt, -self.c_star * zt

    def point_source(self, t_star: float, rate=None) -> Callable[[np.ndarray, np.ndarray], tuple]:
        """The sources as `solver.schemes.ader_source` takes them: v at points (2N rows first, any
        trailing shape) at times t_star + tau (tau broadcast against v's last axis) -> (S of every row,
        power density of the dynamic aerodynamic force, damping loss density; N rows each)."""
        N = self.n_spans

        def source(v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            b = (self.vb_rate if rate is None else np.asarray(rate)).reshape((-1,) + (1,) * (v.ndim - 1))
            vel = v - b * (t_star + tau)
            zt, yt = vel[:N], vel[N:]
            ay, az, dy, dz = self.accelerations(yt, zt)
            return np.concatenate([az + dz, ay + dy]), ay * yt + az * zt, -(dy * yt + dz * zt)

        return source

    def kick(self, scheme, t_star: float, tau: float, twist=None) -> tuple[float, float]:
        """Advance the velocities at the scheme's source points by the source ODE over tau (RK4).
        The clock is t_star (v = Y*_t + b t*). A span of mass ratio rho (`scheme.rho`, docs/ice_shedding.md)
        takes the accelerations over rho; the work and loss are the forces' (no rho). Returns (work of the
        dynamic aerodynamic force, damping loss) over tau, scaled, summed over the spans. With the scheme's
        numba kernels the ODE runs compiled (`solver.model.forcing_nb`, same arithmetic). With `twist` (the twist at
        mid-step at the source points, `solver.run.twist_run.Frozen`; numpy) the forces are the twisting section's
        and the ice's inertial coupling -S theta_tt joins the accelerations (not the work: docs/torsion.md 2)."""
        v, wq = scheme.source_points()
        N = self.n_spans
        rho = np.asarray(getattr(scheme, "rho", np.ones(N)), dtype=float)[:N]  # mass ratios (docs/ice_shedding.md)
        own = getattr(scheme, "vb_rate", None)  # a shedding in wind sets the scheme's (`solver.run.shedding_run`)
        rate = own if np.ndim(own) else self.vb_rate
        if scheme.kernels == "numba" and twist is None:
            from solver.model import forcing_nb

            v = np.ascontiguousarray(v)
            dv, ks = np.empty_like(v), np.empty((12, N, v.shape[1]))
            wp = np.ascontiguousarray(wq[:N])
            work, loss = forcing_nb.kick_rho(v, wp, rate * t_star, N, tau, *self._nb_args, dv, ks, 1.0 / rho)
            scheme.add_at_points(dv)
            return work, loss
        b = rate[:, None] * t_star
        zt0, yt0 = v[:N] - b[:N], v[N:] - b[N:]
        ir = (1.0 / rho)[:, None]
        iy = iz = 0.0
        if twist is not None:  # the ice's inertial coupling, per length -S theta_tt (scaled: times 8 mu / (m g))
            iy = -self.force_scale * twist.section.S_y * twist.theta_tt
            iz = -self.force_scale * twist.section.S_z * twist.theta_tt

        def rhs(yt: np.ndarray, zt: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
            ay, az, dy, dz = self.accelerations(yt, zt, twist)
            power = float(np.sum((ay * yt + az * zt) * wq[:N]))
            loss = float(np.sum(-(dy * yt + dz * zt) * wq[:N]))
            return (ay + dy + iy) * ir, (az + dz + iz) * ir, power, loss

        k1 = rhs(yt0, zt0)
        k2 = rhs(yt0 + 0.5 * tau * k1[0], zt0 + 0.5 * tau * k1[1])
        k3 = rhs(yt0 + 0.5 * tau * k2[0], zt0 + 0.5 * tau * k2[1])
        k4 = rhs(yt0 + tau * k3[0], zt0 + tau * k3[1])
        c = tau / 6.0
        dyt = c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        dzt = c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        work = c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        loss = c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        scheme.add_at_points(np.concatenate([dzt, dyt]))
        return work, loss

    @cached_property
    def _nb_args(self) -> tuple[tuple, tuple]:
        """The aero set and the parameters as the compiled kernels take them (`physics_nb.forces`)."""
        from solver.model import physics_nb

        a, none1, none2 = self.aero, np.zeros(1), np.zeros((4, 1))
        if a is None:
            aero = (physics_nb.NONE, none1, none2, none2, none1, none1)
        elif a.kind == "polynomial":
            aero = (physics_nb.POLYNOMIAL, none1, none2, none2, np.asarray(a.cl, float), np.asarray(a.cd, float))
        else:
            sp = a._splines
            aero = (physics_nb.TABLE, np.asarray(sp["cl"].x, float), np.ascontiguousarray(sp["cl"].c),
                    np.ascontiguousarray(sp["cd"].c), none1, none1)  # fmt: skip
            assert np.array_equal(sp["cl"].x, sp["cd"].x)
        ref = a.alpha_ref_rad if a is not None else 0.0
        prm = (ref, self.U, self.rho, self.d, self.alpha0, self.c_star, self.vel_scale, self.force_scale, self.fy0,
               self.fz0)  # fmt: skip
        return aero, tuple(float(x) for x in prm)

    def static_work(self, Y: np.ndarray, Z: np.ndarray, Y0: np.ndarray, Z0: np.ndarray, ds) -> float:
        """Work of the constant force F0 since t = 0: sum_n int (f_z0 (Y - Y0) + f_y0 (Z - Z0)) ds."""
        dens = self.fz0 * (Y - Y0) + self.fy0 * (Z - Z0)
        return trapezoid_total(dens, ds)


def energy_star_3d(
    Yt: np.ndarray,
    Zt: np.ndarray,
    Y: np.ndarray,
    T: float,
    mu: float,
    ds,
    Lambda: float | None = None,
    rho: np.ndarray | None = None,
) -> float:
    """E = sum_n int ((1/2)(Y*_t^2 + Z*_t^2) + 8 mu Y*) ds + (N/2) T+^2, trapezoid rule on the nodes
    (ds per row and N -> Lambda for spans of different lengths, docs/sections.md; rho per span: its kinetic and
    potential energy times rho_n, docs/ice_shedding.md)."""
    dens = 0.5 * (Yt * Yt + Zt * Zt) + 8.0 * mu * Y
    if rho is not None:
        dens = np.asarray(rho, dtype=float)[:, None] * dens
    integral = trapezoid_total(dens, ds)
    Tp = max(T, 0.0)
    n = Y.shape[0] if Lambda is None else Lambda
    return float(integral + 0.5 * n * Tp * Tp)


def den_hartog(aero: AeroSet, alpha0_deg: float) -> float:
    """Den Hartog's H = dC_L/dalpha + C_D at alpha0 (per radian)."""
    return aero.den_hartog_H(math.radians(alpha0_deg))
