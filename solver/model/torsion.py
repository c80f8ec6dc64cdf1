"""The twist of a conductor or bundle per length, in SI (issue 21; docs/torsion.md sections 1, 4, 5).

q = (y, z, theta): across (downwind +), up, and the twist theta, positive nose-up (the windward side rises). Per
length the twist obeys (docs/torsion.md section 1.2)

    S_y y_tt + S_z z_tt + I theta_tt = GJ theta_xx - c_th theta_t - k_g theta + (M - M_0)

and the cable rows gain -S_y theta_tt and -S_z theta_tt. `TorsionSection` holds the coefficients; `loads` is the
one force law of a twisting section (every run path and the linear stability take it); `ice_inertia` the polar
moment of an eccentric ice shell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from solver.model.aero import AeroSet, forces_moment

if TYPE_CHECKING:  # the model knows the scenario's type only
    from solver.scenario import Scenario


def ice_inertia(diameter_m: float, thickness_m: float, density: float, eccentricity_m: float) -> tuple[float, float]:
    """(m_i [kg/m], I_ice [kg m] about the conductor's axis) of ice between the conductor (radius R_c) and a circle of
    radius R_o = R_c + t offset so that the ice's centre of mass is at `eccentricity_m` (docs/torsion.md 1.2):
    m_i = rho pi (R_o^2 - R_c^2), I_ice = m_i [(R_o^2 + R_c^2) / 2 + e^2 (1 - R_c^2 / R_o^2)]."""
    Rc = 0.5 * diameter_m
    Ro = Rc + thickness_m
    m_i = density * math.pi * (Ro * Ro - Rc * Rc)
    e = eccentricity_m
    return m_i, m_i * (0.5 * (Ro * Ro + Rc * Rc) + e * e * (1.0 - Rc * Rc / (Ro * Ro)))


@dataclass(frozen=True)
class TorsionSection:
    """Twist coefficients per length of one conductor or bundle [SI] (docs/torsion.md sections 1.2, 4)."""

    GJ_own: float  # sum of the subconductors' own GJ_i [N m^2]
    r2: float  # sum r_i^2 / n [m^2]: the bundle's GJ_b = GJ_own + H r2 (0 for one conductor)
    I: float  # polar mass moment per length about the axis [kg m], ice and bundle included
    m: float  # mass per length [kg/m] (the cable's)
    S_y: float  # static moments of the ice [kg]: m_i e sin(beta), m_i e cos(beta) (n m_i e for a bundle)
    S_z: float
    k_g: float  # gravity's twist stiffness per length -m_i g e sin(beta) [N m / m per rad]
    ice_moment: float  # m_i g e cos(beta) [N m/m]: the ice's static moment, balanced by a prestress
    R_t: float  # Nigol's characteristic radius [m]
    d: float  # one (sub)conductor's iced diameter [m]: the aerodynamic reference
    offsets: tuple[tuple[float, float], ...]  # subconductors' (y, z) from the axis [m]; ((0, 0),) for one
    zeta: float  # damping ratio of the first torsional mode
    g: float = 9.81

    @staticmethod
    def build(sc: Scenario) -> TorsionSection:
        """The (one-conductor) scenario's twist coefficients; sc.torsion must be set."""
        t, sec, p = sc.torsion, sc.section, sc.line
        n = sc.bundle.subconductors if sc.bundle is not None else 1
        m_i, I_ice = 0.0, 0.0
        if sec.ice_thickness_m > 0.0:
            m_i, I_ice = ice_inertia(sec.diameter_m, sec.ice_thickness_m, sec.ice_density_kg_m3, t.ice_eccentricity_m)
        I_sub = t.inertia_kg_m + I_ice
        beta, e = math.radians(t.ice_angle_deg), t.ice_eccentricity_m
        d = sec.iced_diameter_m
        if sc.bundle is None:
            offsets, r2 = ((0.0, 0.0),), 0.0
            Rt = 0.5 * d if t.characteristic_radius_m is None else t.characteristic_radius_m
        else:
            r = sc.bundle.radius_m
            ang = [2.0 * math.pi * (k + 0.5) / n for k in range(n)]  # sides level and upright (a square: two windward)
            offsets = tuple((r * math.cos(a), r * math.sin(a)) for a in ang)
            r2 = r * r
            Rt = 0.0 if t.characteristic_radius_m is None else t.characteristic_radius_m
        m_sub = p.m / n
        return TorsionSection(
            GJ_own=n * t.GJ_N_m2, r2=r2, I=n * (I_sub + m_sub * r2), m=p.m, S_y=n * m_i * e * math.sin(beta),
            S_z=n * m_i * e * math.cos(beta), k_g=-n * m_i * p.g * e * math.sin(beta),
            ice_moment=n * m_i * p.g * e * math.cos(beta), R_t=Rt, d=d, offsets=offsets, zeta=t.damping_ratio, g=p.g,
        )  # fmt: skip

    def GJ(self, H_N: float) -> float:
        """Torsional stiffness at the horizontal tension H [N]: GJ_own + H sum r_i^2 / n (docs/torsion.md 4)."""
        return self.GJ_own + max(H_N, 0.0) * self.r2

    def wave_speed(self, H_N: float) -> float:
        """sqrt(GJ / I) [m/s]."""
        return math.sqrt(self.GJ(H_N) / self.I)


def loads(
    ts: TorsionSection,
    aero: AeroSet,
    U: float,
    rho: float,
    alpha0: float,
    ydot: np.ndarray,
    zdot: np.ndarray,
    theta: np.ndarray,
    thetadot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F_y, F_z [N/m], M [N m/m]) on a twisting section (docs/torsion.md 1.1, 4): each subconductor at its offset
    turned by theta sees the relative wind of its own velocity (the axis's, theta_dot (z_i, -y_i) from the rotation
    and R_t theta_dot upward) at alpha0 + theta, with the force law of `aero.forces`; M sums its moments C_M and the
    forces' moments about the axis, nose-up +. One conductor: offset 0, M = (1/2) rho U_r^2 d^2 C_M."""
    c, s = np.cos(theta), np.sin(theta)
    o = np.asarray(ts.offsets, dtype=float).reshape((-1, 2) + (1,) * np.ndim(c))  # subconductors first
    yi, zi = o[:, 0] * c + o[:, 1] * s, -o[:, 0] * s + o[:, 1] * c
    vy = ydot + thetadot * zi
    vz = zdot - thetadot * yi + ts.R_t * thetadot
    fy, fz, mi = forces_moment(aero, U, rho, ts.d, alpha0 + theta, vy, vz)
    return fy.sum(axis=0), fz.sum(axis=0), (mi + zi * fy - yi * fz).sum(axis=0)
