"""Linear stability of a line in wind (issue 21, item 5; docs/torsion.md section 6), in SI.

The model (docs/torsion.md 1.2, MODEL.md 2) is linearised about its static state under the mean wind (theta = 0,
velocities 0, horizontal tension H = T_ref * `Forcing.equilibrium_tension()`, the state a run starts from). On every
span n of a tension section (unstretched length L_n) y, z and theta are expanded in the same sines
phi_k = sin(k pi x / L_n), k = 1..K; with q = (y, z, theta) per mode the Galerkin system is M q_tt + C q_t + K q = 0:

- mass (L_n / 2) [[m, 0, S_y], [0, m, S_z], [S_y, S_z, I]] per mode, plus the pendulums' J_p phi_j(x_p) phi_k(x_p)
  in the twist rows (docs section 5: they couple the twist modes of a span);
- stiffness (L_n / 2) diag(m omega_k^2, m omega_k^2, GJ(H) (k pi / L_n)^2 + k_g), omega_k = k pi sqrt(H / m) / L_n,
  plus the pendulums' k_p phi_j phi_k, plus the tension's rank-one coupling of the odd modes of all spans (below);
- damping (L_n / 2) diag(c, c, c_th): c from [damping] (force -c (y_t, z_t) per length), c_th = 2 zeta I omega_th1
  mass-proportional (docs 1.2) with omega_th1 = (pi / L_max) sqrt(GJ(H) / I) the first torsional mode of the
  section's longest span at the static tension without pendulums (nor k_g: the time run's definition,
  `solver.run.twist_run`); the pendulums' inertia damped alike (gamma M);
- the aerodynamic damping and stiffness (L_n / 2) C_a, K_a of the linearised force law F = F0 - C_a q_t - K_a q,
  taken by central differences of `solver.model.torsion.loads` (without [torsion]: `solver.model.aero.forces`) at
  the static state, so the tool and the time run share one force law (docs section 6 has them in closed form).

**Tension coupling (SI).** The reduced model's tension is uniform over the section,
H = H0 + (EA / L_tot) sum_n integral (z0_x z_x + y0_x y_x) dx (L_tot = sum L_n, unstretched; T_ref T* of
MODEL.md 2 with x = L s, z = eps L Y*), and the static shapes have z0_xx = p_z / H0, y0_xx = -p_y / H0 with the
static loads p_z = m g - F_z0 (down), p_y = F_y0 (downwind). By parts, dH = (EA / (L_tot H0)) sum integral
(p_y y - p_z z) dx, and the perturbed tension acting on the static curvature, dH (y0_xx, z0_xx), projected on phi_j,
adds the symmetric rank-one stiffness

    K_tension = EA / (L_tot H0^2) v v^T,   v = (p_y iota_{n,k} on y_{n,k},  -p_z iota_{n,k} on z_{n,k}),
    iota_{n,k} = integral_0^L_n phi_k dx = 2 L_n / (k pi) for odd k, 0 for even k

(the scaled form of docs section 6 is 64 / (Lambda T0*^2) q_i q_j iota iota'): odd modes of all spans couple; even
modes are the 3-DOF problem of one mode. The system falls apart into independent blocks (even modes one by one,
the odd family of a section, a span with pendulums), solved each as the eigenproblem of [[0, 1], [-M^-1 K, -M^-1 C]]:
lambda = sigma + i omega, growth rate sigma [1/s], frequency omega / 2 pi [Hz], damping ratio -sigma / |lambda|.

**Mechanism** of an unstable eigenvalue (docs section 6): its DOF shares (energy (|lambda|^2 M_ii + K0_ii) |q_i|^2
per DOF, summed over y, z, theta) and re-solves with couplings off: the dominant DOF's row alone unstable is Den
Hartog (z), torsional / Nigol (theta) or along-wind (y); otherwise the coupling whose removal stabilises it names it:
the inertial one (S_y, S_z off the mass matrix's diagonal), or the aerodynamic cross terms of a DOF pair (z-theta,
y-z, y-theta).

Not included: interphase spacers (each conductor alone), ice sheddings, the suspension strings' swing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from solver.model.aero import AeroSet, forces
from solver.model.forcing import Forcing
from solver.model.statics import solve_statics
from solver.model.torsion import TorsionSection, loads

if TYPE_CHECKING:
    from solver.scenario import Scenario

#: Sine modes per span and DOF (`gallop stability --modes`).
DEFAULT_MODES = 8
DOF_NAMES = ("y", "z", "theta")
#: Relative step of the central differences (of U for velocities, radians for theta).
FD_STEP = 1e-5
#: A growth rate above this [1/s] counts as unstable (round-off of an undamped system's zero sits far below).
UNSTABLE_TOL = 1e-9
Y, Z, TH = 0, 1, 2


# -- the pointwise (per length) linearised force law ---------------------------------------------------------------


def aero_matrices(
    ts: TorsionSection | None, aero: AeroSet | None, U: float, rho: float, alpha0: float, d: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(C_a, K_a), 3 x 3 (2 x 2 without a twist: ts None, diameter d) per length: F = F0 - C_a q_t - K_a q with
    q = (y, z, theta) and F = (F_y, F_z, M), by central differences of `torsion.loads` (`aero.forces`) at the
    static state (theta = 0, velocities 0)."""
    n = 2 if ts is None else 3
    if aero is None or U <= 0.0:
        return np.zeros((n, n)), np.zeros((n, n))
    hv = FD_STEP * U  # velocity step [m/s]
    if ts is None:
        yd, zd = np.array([hv, -hv, 0.0, 0.0]), np.array([0.0, 0.0, hv, -hv])
        F = np.stack(forces(aero, U, rho, d, alpha0, yd, zd))  # (2, 4)
        C = -(F[:, 0::2] - F[:, 1::2]) / (2.0 * hv)
        return C, np.zeros((2, 2))
    reach = max([ts.R_t, ts.d] + [math.hypot(a, b) for a, b in ts.offsets])
    hth, htd = FD_STEP, hv / reach  # twist [rad], twist rate [rad/s]: the section's points move by ~hv
    z8 = np.zeros(8)
    yd, zd, th, thd = z8.copy(), z8.copy(), z8.copy(), z8.copy()
    yd[0:2], zd[2:4], th[4:6], thd[6:8] = (hv, -hv), (hv, -hv), (hth, -hth), (htd, -htd)
    F = np.stack(loads(ts, aero, U, rho, alpha0, yd, zd, th, thd))  # (3, 8)
    dF = (F[:, 0::2] - F[:, 1::2]) / (2.0 * np.array([hv, hv, hth, htd]))  # dF_i / d(ydot, zdot, theta, thetadot)
    C = -dF[:, [0, 1, 3]]
    K = np.zeros((3, 3))
    K[:, TH] = -dF[:, 2]
    return C, K


def eigen(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and displacement eigenvectors of M q_tt + C q_t + K q = 0, the eigenvalues of
    [[0, 1], [-M^-1 K, -M^-1 C]]: one of each complex-conjugate pair (Im > 0) and every real one, vectors as columns."""
    return eigen_stack(M[None], C[None], K[None])[0]


def eigen_stack(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """`eigen` of a stack of systems (b, n, n) in one call of numpy's batched solvers."""
    b, n = M.shape[0], M.shape[1]
    Minv = np.linalg.inv(M)
    A = np.zeros((b, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -Minv @ K
    A[:, n:, n:] = -Minv @ C
    lam, V = np.linalg.eig(A)
    out = []
    for i in range(b):
        keep = _kept(lam[i])
        out.append((lam[i][keep], V[i][:n, keep]))
    return out


def _kept(lam: np.ndarray) -> np.ndarray:
    """One of each complex-conjugate pair (Im > 0) and every real eigenvalue."""
    pair = np.abs(lam.imag) > 1e-12 * np.abs(lam)
    return ~pair | (lam.imag > 0.0)


def single_mode(
    m: float, I: float, S_y: float, S_z: float, omega: float, omega_th: float, c: float, c_th: float, k_g: float,
    C_a: np.ndarray, K_a: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Eigenvalues of one mode's 3-DOF system per length (docs section 6): M of section 1.2, C = diag(c, c, c_th)
    + C_a, K = diag(m omega^2, m omega^2, I omega_th^2 + k_g) + K_a."""
    M = np.array([[m, 0.0, S_y], [0.0, m, S_z], [S_y, S_z, I]])
    C = np.diag([c, c, c_th]) + C_a
    K = np.diag([m * omega**2, m * omega**2, I * omega_th**2 + k_g]) + K_a
    return eigen(M, C, K)[0]


# -- one tension section of one conductor -------------------------------------------------------------------------


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of a section: where it lives (conductor, section from 1, the span (numbered along the line, from
    1) and sine number k of its largest energy; `spans` > 1 for an odd mode spread over several spans of its section),
    what it does, and why if it grows."""

    conductor: str
    section: int
    span: int
    k: int
    spans: int
    eigenvalue: complex
    shares: tuple[float, ...]  # energy shares of y, z (and theta)
    mechanism: str = ""

    @property
    def growth_rate(self) -> float:
        return float(self.eigenvalue.real)

    @property
    def frequency_hz(self) -> float:
        return float(self.eigenvalue.imag) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        a = abs(self.eigenvalue)
        return -self.growth_rate / a if a > 0.0 else 0.0

    @property
    def unstable(self) -> bool:
        return self.growth_rate > UNSTABLE_TOL

    @property
    def dominant(self) -> str:
        return DOF_NAMES[int(np.argmax(self.shares))]

    @property
    def label(self) -> str:
        where = f"span {self.span}" + (f" (of {self.spans})" if self.spans > 1 else "")
        return f"{where} k={self.k}"


@dataclass
class SectionSystem:
    """The Galerkin matrices of one tension section (module docstring) split into the parts that the mechanism
    switches off: M = M0 + M_S (inertial coupling), C = C0 + C_a, K = K0 + K_a (aerodynamic), K0 with the tension."""

    dof: np.ndarray  # DOF type of each unknown (Y, Z, TH)
    span: np.ndarray  # span index (from 0)
    k: np.ndarray  # sine number
    M0: np.ndarray
    M_S: np.ndarray
    C0: np.ndarray
    C_a: np.ndarray
    K0: np.ndarray
    K_a: np.ndarray
    H_N: float = 0.0
    info: dict = field(default_factory=dict)

    @cached_property
    def blocks(self) -> list[np.ndarray]:
        """Index sets of the independent blocks: the connected components of the matrices' pattern (label
        propagation: each unknown takes its neighbours' smallest label until none changes)."""
        pattern = (np.abs(self.M0) + np.abs(self.M_S) + np.abs(self.C0) + np.abs(self.C_a) + np.abs(self.K0)
                   + np.abs(self.K_a)) > 0.0  # fmt: skip
        pattern |= pattern.T  # the aerodynamic matrices are not symmetric: a link either way joins
        n = pattern.shape[0]
        labels = np.arange(n)
        while True:
            new = np.where(pattern, labels[None, :], n).min(axis=1)
            new = np.minimum(new, labels)
            new = new[new]  # jump along the chain
            if np.array_equal(new, labels):
                break
            labels = new
        return [np.flatnonzero(labels == i) for i in np.unique(labels)]

    def matrices(self, idx: np.ndarray, inertial: bool = True, drop_pair: tuple[int, int] | None = None):
        ix = np.ix_(idx, idx)
        M = self.M0[ix] + (self.M_S[ix] if inertial else 0.0)
        Ca, Ka = self.C_a[ix].copy(), self.K_a[ix].copy()
        if drop_pair is not None:
            t = self.dof[idx]
            a, b = drop_pair
            cross = ((t[:, None] == a) & (t[None, :] == b)) | ((t[:, None] == b) & (t[None, :] == a))
            Ca[cross] = 0.0
            Ka[cross] = 0.0
        return M, self.C0[ix] + Ca, self.K0[ix] + Ka

    def solve(self, idx: np.ndarray, **kw) -> tuple[np.ndarray, np.ndarray]:
        return eigen(*self.matrices(idx, **kw))


def section_system(sc: Scenario, modes: int = DEFAULT_MODES) -> SectionSystem:
    """The Galerkin system of a one-section scenario (`Scenario.section_scenario`) about its static state in wind."""
    p = sc.line
    st = solve_statics(p)
    fo = Forcing.build(sc, st)
    H = fo.equilibrium_tension() * st.T_ref
    Ls = np.asarray(st.lengths, dtype=float) * st.L  # unstretched span lengths [m]
    N, K = p.n_spans, modes
    m = p.m
    ts = TorsionSection.build(sc) if sc.torsion is not None else None
    nd = 2 if ts is None else 3
    c = sc.damping.coefficient(m) if sc.damping is not None else 0.0
    Ca, Ka = aero_matrices(ts, fo.aero, fo.U, fo.rho, fo.alpha0, fo.d)
    local_M = np.diag([m, m]) if ts is None else np.array([[m, 0.0, ts.S_y], [0.0, m, ts.S_z], [ts.S_y, ts.S_z, ts.I]])
    dof = np.tile(np.arange(nd), N * K)
    span = np.repeat(np.arange(N), K * nd)
    kk = np.tile(np.repeat(np.arange(1, K + 1), nd), N)
    GJ, gamma = 0.0, 0.0
    if ts is not None:
        GJ = ts.GJ(H)
        gamma = 2.0 * ts.zeta * math.pi / Ls.max() * math.sqrt(GJ / ts.I)  # c_th = gamma I (as solver.run.twist_run)
    cab = math.sqrt(H / m)
    L_of = Ls[span]  # each unknown's span length
    half = np.diag(np.repeat(0.5 * Ls, K))  # the modal mass factor integral phi_k^2 = L_n / 2, per (span, k)
    wave2 = (kk * math.pi / L_of) ** 2
    stiff = np.where(dof == TH, GJ * wave2 + (ts.k_g if ts is not None else 0.0), m * cab * cab * wave2)
    damp = np.where(dof == TH, gamma * (ts.I if ts is not None else 0.0), c)
    diag_M = np.diag(np.diag(local_M))
    M0 = np.diag(0.5 * L_of * np.tile(np.diag(local_M), N * K))
    M_S = np.kron(half, local_M - diag_M)
    K0 = np.diag(0.5 * L_of * stiff)
    C0 = np.diag(0.5 * L_of * damp)
    C_a, K_a = np.kron(half, Ca), np.kron(half, Ka)
    iota = np.where((kk % 2 == 1) & (dof != TH), 2.0 * L_of / (kk * math.pi), 0.0)
    # the tension's rank-one coupling of the odd modes: v = (p_y iota on y, -p_z iota on z)
    F_y0 = fo.fy0 / fo.force_scale
    F_z0 = fo.fz0 / fo.force_scale
    p_z = m * p.g - F_z0
    v = iota * np.where(dof == Y, F_y0, np.where(dof == Z, -p_z, 0.0))
    K0 += p.EA / (Ls.sum() * H * H) * np.outer(v, v)
    if ts is not None:
        for q in sc.pendulums:
            s = q.span - 1
            phi = np.sin(np.arange(1, K + 1) * math.pi * q.position_m / float(p.span_lengths_m[s]))
            idx = (s * K + np.arange(K)) * nd + TH
            J, kp = q.mass_kg * q.arm_m**2, q.mass_kg * p.g * q.arm_m
            M0[np.ix_(idx, idx)] += J * np.outer(phi, phi)
            K0[np.ix_(idx, idx)] += kp * np.outer(phi, phi)
            C0[np.ix_(idx, idx)] += gamma * J * np.outer(phi, phi)
    info = {"H_N": H, "c": c, "gamma": gamma, "GJ": GJ, "wave_speed": cab, "lengths_m": Ls, "C_a": Ca, "K_a": Ka}
    return SectionSystem(dof, span, kk, M0, M_S, C0, C_a, K0, K_a, H, info)


def _nearest_unstable(lam: complex, others: np.ndarray) -> bool:
    """Whether the eigenvalue of `others` nearest lam grows."""
    if others.size == 0:
        return False
    j = int(np.argmin(np.abs(others - lam)))
    return bool(others[j].real > UNSTABLE_TOL)


def mechanism(sys: SectionSystem, idx: np.ndarray, lam: complex, dominant: int, cache: dict) -> str:
    """Name the mechanism of a growing eigenvalue lam of block idx (module docstring)."""
    types = [t for t in (Y, Z, TH) if np.any(sys.dof[idx] == t)]

    def variant(key, **kw) -> np.ndarray:
        if key not in cache:
            if key[0] == "alone":
                sub = idx[sys.dof[idx] == key[1]]
                cache[key] = sys.solve(sub, **kw)[0] if sub.size else np.zeros(0, complex)
            else:
                cache[key] = sys.solve(idx, **kw)[0]
        return cache[key]

    alone = {t: variant(("alone", t)) for t in types}
    if _nearest_unstable(lam, alone[dominant]):
        lam_a = alone[dominant][int(np.argmin(np.abs(alone[dominant] - lam)))]
        if dominant == Z:
            return "Den Hartog (vertical row alone unstable)"
        if dominant == TH:
            kind = "divergence" if abs(lam_a.imag) <= 1e-9 else "Nigol"
            return f"torsional ({kind}: twist row alone unstable)"
        return "along-wind (horizontal row alone unstable)"
    has_S = bool(np.any(sys.M_S[np.ix_(idx, idx)] != 0.0))
    no_inertial = has_S and not _nearest_unstable(lam, variant(("inertial",), inertial=False))
    pairs = [(Z, TH), (Y, Z), (Y, TH)]
    aero_names = []
    for a, b in pairs:
        if a in types and b in types and not _nearest_unstable(lam, variant(("drop", a, b), drop_pair=(a, b))):
            aero_names.append(f"{DOF_NAMES[a]}-{DOF_NAMES[b]}")
    if no_inertial and aero_names:
        return f"inertial coupling (S_y, S_z with aerodynamic {aero_names[0]}; either off: stable)"
    if no_inertial:
        return "inertial coupling (eccentric ice S_y, S_z)"
    if aero_names:
        return f"aerodynamic {aero_names[0]} coupling"
    others = [DOF_NAMES[t] for t in types if t != dominant and _nearest_unstable(lam, alone[t])]
    if others:
        return f"coupled ({others[0]} row alone unstable)"
    return "coupled (no single coupling)"


#: Which growing modes get their mechanism named (each costs a few small re-solves).
NAMING = ("all", "top", "none")


def section_modes(
    sc: Scenario,
    modes: int = DEFAULT_MODES,
    conductor: str = "",
    section: int = 1,
    names: str = "all",
    top_only: bool = False,
    first_span: int = 0,
) -> tuple[list[Mode], float, int]:
    """Every eigenvalue of a one-section scenario (top_only: the least stable alone), with DOF shares, its span and
    sine number, and the mechanism of the growing ones (names: "all", only the fastest "top", or "none"), the least
    stable first; the static horizontal tension under wind [N]; how many modes grow. Spans are numbered along the
    line: the section's first is first_span + 1."""
    sys = section_system(sc, modes)
    by_size: dict[int, list[np.ndarray]] = {}
    for idx in sys.blocks:
        by_size.setdefault(idx.size, []).append(idx)
    solved = []
    for group in by_size.values():  # blocks of one size in one stacked eigen-solve (the even modes: many alike)
        ix = np.stack(group)
        ix = (ix[:, :, None], ix[:, None, :])
        stack = eigen_stack(sys.M0[ix] + sys.M_S[ix], sys.C0[ix] + sys.C_a[ix], sys.K0[ix] + sys.K_a[ix])
        solved += [(idx, lam, V) for idx, (lam, V) in zip(group, stack, strict=True)]
    n_unstable = sum(int(np.sum(lam.real > UNSTABLE_TOL)) for _, lam, _ in solved)
    if top_only:
        b = max(range(len(solved)), key=lambda i: float(solved[i][1].real.max()))
        idx, lam, V = solved[b]
        j = int(np.argmax(lam.real))
        solved = [(idx, lam[j : j + 1], V[:, j : j + 1])]
    m0, k0 = np.diag(sys.M0), np.abs(np.diag(sys.K0))
    n_types = int(sys.dof.max()) + 1
    out: list[tuple[Mode, np.ndarray, int, dict]] = []
    for idx, lam, V in solved:
        cache: dict = {}
        e = 0.5 * (np.abs(lam)[None, :] ** 2 * m0[idx, None] + k0[idx, None]) * np.abs(V) ** 2  # (unknowns, modes)
        e /= np.maximum(e.sum(axis=0), 1e-300)
        t = sys.dof[idx]
        shares = np.stack([e[t == j].sum(axis=0) for j in range(n_types)], axis=1)
        spans = sys.span[idx]
        spread = np.stack([e[spans == j].sum(axis=0) for j in np.unique(spans)], axis=1)
        spread = np.sum(spread > 0.1, axis=1)
        top = np.argmax(e, axis=0)
        for j in range(lam.size):
            where = first_span + int(spans[top[j]]) + 1
            mode = Mode(conductor, section, where, int(sys.k[idx][top[j]]), int(spread[j]), complex(lam[j]),
                        tuple(float(x) for x in shares[j]))  # fmt: skip
            out.append((mode, idx, int(np.argmax(shares[j])), cache))
    out.sort(key=lambda t: (-t[0].growth_rate, t[0].frequency_hz))
    named = []
    for i, (mode, idx, dom, cache) in enumerate(out):
        if mode.unstable and (names == "all" or (names == "top" and i == 0)):
            mode = Mode(**{**mode.__dict__, "mechanism": mechanism(sys, idx, mode.eigenvalue, dom, cache)})
        named.append(mode)
    return named, sys.H_N, n_unstable


@dataclass(frozen=True)
class Stability:
    """Every mode of every conductor and tension section of a line, the least stable first."""

    modes: tuple[Mode, ...]
    #: the static horizontal tension under wind of every conductor's every section [N], in order
    static_tension_N: tuple[float, ...] = ()
    #: how many modes grow (all of them counted, also when `modes` holds the least stable alone)
    n_unstable: int = 0

    @property
    def max_growth_rate(self) -> float:
        return self.modes[0].growth_rate if self.modes else -math.inf

    @property
    def least_stable(self) -> Mode:
        return self.modes[0]

    @property
    def unstable(self) -> bool:
        return bool(self.modes) and self.modes[0].unstable

    def verdict(self) -> str:
        m = self.least_stable
        where = f"{m.conductor + ', ' if m.conductor else ''}section {m.section}, {m.label}, {m.frequency_hz:.4g} Hz"
        if self.unstable:
            return (f"UNSTABLE: largest growth rate {m.growth_rate:+.4g} 1/s ({where}: {m.mechanism}); "
                    f"{self.n_unstable} growing mode(s)")  # fmt: skip
        if m.growth_rate >= -UNSTABLE_TOL:  # no damping and nothing feeding: the undamped zero, to round-off
            return f"stable (neutral: undamped): largest growth rate 0 1/s ({where})"
        return f"stable: largest growth rate {m.growth_rate:.4g} 1/s ({where})"


def line_stability(sc: Scenario, modes: int = DEFAULT_MODES, names: str = "all", top_only: bool = False) -> Stability:
    """The linear stability of every conductor and tension section of a scenario (module docstring); `names`: which
    growing modes get a mechanism ("all", the fastest of each section "top", "none"); top_only: keep only the least
    stable mode of each section (a sweep's columns: fewer objects; the growing ones are still counted)."""
    from solver.errors import InputError

    if isinstance(modes, bool) or not isinstance(modes, int) or modes < 1:
        raise InputError(f"modes must be an integer >= 1, got {modes!r}")
    if names not in NAMING:
        raise InputError(f"names must be one of {', '.join(NAMING)}, got {names!r}")
    conductors = [c.name for c in sc.conductors] or [""]
    found: list[Mode] = []
    tensions: list[float] = []
    growing = 0
    for name, one in zip(conductors, sc.conductor_scenarios, strict=True):
        for k in range(len(one.sections)):
            first = sum(p.n_spans for p in one.sections[:k])
            got, H, n = section_modes(one.section_scenario(k), modes, name, k + 1, names, top_only, first)
            found += got
            tensions.append(H)
            growing += n
    found.sort(key=lambda x: (-x.growth_rate, x.frequency_hz))
    return Stability(tuple(found), tuple(tensions), growing)
