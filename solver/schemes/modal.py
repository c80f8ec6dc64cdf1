"""The reference method as a scheme: sine-series Galerkin per span, classical RK4 in time.

The spatial part is `solver.model.modes.ModalCable` (see `solver/verification/reference.py` for the equations):
Y* = P + sum_k z_k sin(k pi s), P = 4 s (s - 1), with K = cells modes per span, exact in space
up to the K^-3 tail of the kinks that run in from the supports. No grid, no boundary rule: the
sines vanish at every span end, and the boundary data v = 8 mu t is built into v = Y*_t + 8 mu t.

Time: one classical Runge-Kutta step (order 4) of y = (z, z') per call, with the tension law
evaluated at every stage from the modes themselves, so T*(t) moves inside the step at full order
(the thesis's open problem for ADER, MODEL.md section 5, does not arise). Slack is T+ = 0 in the
acceleration - free fall of every mode, no division by c. Mode K has frequency K pi c, so with
ds = 1/K the RK4 stability interval on the imaginary axis (2 sqrt 2) gives c dt / ds <= 0.9.

init_state gets node values: Z = Y0 - P at the nodes is interpolated by a not-a-knot cubic spline
(exact for the thesis's scaled parabolas) and projected on the sines by Gauss quadrature per cell.
"""

from __future__ import annotations

import numpy as np

from solver.errors import InputError
from solver.model.cable import strip_nodes, strip_weights, tension_law
from solver.model.modes import ModalCable
from solver.schemes import kernels
from solver.schemes.base import CableScheme

#: Gauss-Legendre points per cell for projecting node data on the sines.
_GAUSS = 8
#: Up to this many cells node values come from matrix products, above it from DST-I / DCT-I.
_DIRECT_MAX = 200


class Modal(CableScheme):
    name = "modal"
    cfl_limit = 0.9
    summary = "sine-series Galerkin per span (K = cells modes, exact in space), RK4 in time"
    supports_rho = True

    def __init__(self, n_spans: int, cells: int, mu: float) -> None:
        super().__init__(n_spans, cells, mu)
        self.system = sys_ = ModalCable(n_spans, mu, cells)
        self.z = np.zeros((n_spans, cells))
        self.zt = np.zeros((n_spans, cells))
        self.t_star = 0.0
        self._s = s = np.linspace(0.0, 1.0, cells + 1)
        kp = sys_.k_pi
        if cells <= _DIRECT_MAX:  # small grids: a matrix product beats the FFT's call overhead
            self._sin = np.sin(np.outer(kp, s))
            self._kcos = kp[:, None] * np.cos(np.outer(kp, s))
        # Flat copies for the stage loop (small arrays: numpy call overhead dominates).
        self._k2 = np.tile(sys_.k_pi2, n_spans)
        self._g = np.tile(sys_.g, n_spans)
        self._g8 = 8.0 * self._g
        self._w2_static = n_spans * 16.0 / 3.0
        #: 1 / rho per coefficient (span-major, `set_rho`): span n's modes feel T+ / rho_n.
        self._ir = np.ones(n_spans * cells)
        self._nodes: tuple[np.ndarray, np.ndarray] | None = None
        self.kernels = kernels.choice()
        if self.kernels == "numba":
            from solver.schemes import modal_nb

            self._nb = modal_nb

    def _project(self, values: np.ndarray) -> np.ndarray:
        """Sine coefficients 2 integral f sin(k pi s) of the spline through node values (n_spans, M + 1)."""
        from scipy.interpolate import CubicSpline  # scipy is loaded by the runs that use modal

        x, wq = np.polynomial.legendre.leggauss(_GAUSS)
        h = self.ds
        sq = (self._s[:-1, None] + 0.5 * h * (x[None, :] + 1.0)).ravel()
        weights = np.tile(0.5 * h * wq, self.cells)
        fq = CubicSpline(self._s, values, axis=1, bc_type="not-a-knot")(sq) * weights
        out = np.zeros((values.shape[0], self.cells))
        for a in range(0, len(sq), 4096):  # blocks keep the sine table small on fine grids
            out += fq[:, a : a + 4096] @ (2.0 * np.sin(np.outer(sq[a : a + 4096], self.system.k_pi)))
        return out

    def set_lengths(self, lengths: np.ndarray) -> None:
        if not np.allclose(lengths, 1.0, rtol=0.0, atol=1e-12):
            raise InputError("scheme modal needs spans of equal length; use upwind or an ADER scheme")
        super().set_lengths(lengths)

    def init_state(self, Y0: np.ndarray, v0: np.ndarray) -> None:
        P = 4.0 * self._s * (self._s - 1.0)
        self.z = self._project(Y0 - P[None, :])
        self.zt = self._project(v0)  # Y*_t = v at t* = 0
        self.t_star = 0.0
        self._nodes = None

    def w2_per_span(self) -> np.ndarray:
        return self.system.w2_per_span(self.z)

    def _add_to_v(self, dv: np.ndarray) -> None:
        raise InputError("scheme modal carries no wind: its v needs no shift")

    def _rho_changed(self) -> None:
        self._ir = np.repeat(1.0 / self.rho, self.cells)

    def _accel(self, z: np.ndarray) -> np.ndarray:
        """z'' of the flat coefficients: tension law, then the modal equations with T+ (T+ / rho_n on span n,
        docs/ice_shedding.md: rho_n Y*_tt = T* Y*_ss - 8 mu rho_n)."""
        w2 = self._w2_static - 8.0 * float(np.dot(z, self._g)) + 0.5 * float(np.dot(z * z, self._k2))
        T = tension_law(self.system.S0, w2, self.n_spans)
        Tp = (T if T > 0.0 else 0.0) * self._ir
        return (Tp - self.mu) * self._g8 - Tp * self._k2 * z

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        h = dt_star
        if self.kernels == "numba":
            self.z, self.zt = np.ascontiguousarray(self.z), np.ascontiguousarray(self.zt)
            z, zt = self.z.ravel(), self.zt.ravel()  # views: the kernel updates the state in place
            self._nb.step(z, zt, h, self._k2, self._g, self._g8, self._w2_static, self.system.S0, self.n_spans, self.mu,
                          self._ir)  # fmt: skip
            self.t_star = t_star + h
            self._nodes = None
            return
        z, zt = self.z.ravel(), self.zt.ravel()
        a1 = self._accel(z)
        v2 = zt + 0.5 * h * a1
        a2 = self._accel(z + 0.5 * h * zt)
        v3 = zt + 0.5 * h * a2
        a3 = self._accel(z + 0.5 * h * v2)
        v4 = zt + h * a3
        a4 = self._accel(z + h * v3)
        shape = self.z.shape
        self.z = (z + (h / 6.0) * (zt + 2.0 * (v2 + v3) + v4)).reshape(shape)
        self.zt = (zt + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)).reshape(shape)
        self.t_star = t_star + h
        self._nodes = None

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        if self._nodes is None:
            s = self._s
            vb = 8.0 * self.mu * self.t_star
            if self.cells <= _DIRECT_MAX:
                v = self.zt @ self._sin + vb
                w = (8.0 * s - 4.0)[None, :] + self.z @ self._kcos
            else:
                v, w = self._nodes_fft()
                v += vb
                w += (8.0 * s - 4.0)[None, :]
            # The sines vanish at the ends up to round-off; the boundary data is exact there.
            v[:, 0] = v[:, -1] = vb
            self._nodes = (v, w)
        return self._nodes

    def _nodes_fft(self) -> tuple[np.ndarray, np.ndarray]:
        """Series parts of v and w at s_j = j / M in O(M log M): with K = M modes,
        sum_k a_k sin(k pi j / M) is a DST-I over k < M (mode M vanishes at the nodes) and
        sum_k b_k cos(k pi j / M) a DCT-I with b_0 = 0 and the end term b_M counted once."""
        from scipy.fft import dct, dst  # scipy is loaded by the runs that use modal

        M, kp = self.cells, self.system.k_pi
        v = np.zeros((self.n_spans, M + 1))
        v[:, 1:M] = 0.5 * dst(self.zt[:, : M - 1], type=1, axis=1)
        x = np.zeros((self.n_spans, M + 1))
        x[:, 1:M] = 0.5 * self.z[:, : M - 1] * kp[: M - 1]
        x[:, M] = self.z[:, M - 1] * kp[M - 1]
        return v, dct(x, type=1, axis=1)

    # -- compiled kernels (`modal_nb.py`) -----------------------------------------------------------
    def _end_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The end slopes w~(0) = -4 + z . kc0 and w~(1) = 4 + z . kc1 per span (`cable.end_slopes` of the node
        values `nodes` gives: exact for the linear 8 s - 4, so the constants stay -4 and 4): kc0, kc1 the strips'
        weights applied to the nodes' k pi cos(k pi s_j)."""
        out = self.__dict__.get("_ends")
        if out is None:
            q = strip_weights(strip_nodes(self.cells))
            kp, s = self.system.k_pi, self._s
            near0, near1 = s[: q.size], s[::-1][: q.size]
            kc0 = (kp[:, None] * np.cos(np.outer(kp, near0))) @ q
            out = self._ends = (kc0, (kp[:, None] * np.cos(np.outer(kp, near1))) @ q)
        return out[0].copy(), out[1].copy()

    def end_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The support pull's end slopes over the strips next to the supports (`cable.end_slopes`) of the nodes."""
        kc0, kc1 = self._end_weights()
        return -4.0 + self.z @ kc0, 4.0 + self.z @ kc1

    def after_run(self, t_star: float) -> None:
        self.t_star = t_star
        self._nodes = None

    def compiled(self, forcing, dt_star: float, S0: float) -> tuple | None:
        """`modal_nb.run_step` and the node tables (see `base.CableScheme.compiled`; forced runs: none)."""
        if forcing is not None or not self._own(Modal, "step"):
            return None
        self.z, self.zt = np.ascontiguousarray(self.z), np.ascontiguousarray(self.zt)
        kp, s = self.system.k_pi, self._s
        if self.cells <= _DIRECT_MAX:
            sin, kcos = self._sin, self._kcos
        else:  # the numpy nodes use DST/DCT here; the compiled ones sum the tables
            sin, kcos = np.sin(np.outer(kp, s)), kp[:, None] * np.cos(np.outer(kp, s))
        prm = (self._k2, self._g, self._g8, self._w2_static, self.system.S0, self.n_spans, self.mu, sin, kcos,
               *self._end_weights(), s, self._ir.copy())  # fmt: skip
        nb = self._nb
        return nb.run_step, nb.run_nodes, (self.z.ravel(), self.zt.ravel()), prm
