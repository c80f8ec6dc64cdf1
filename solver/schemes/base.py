"""The interface every cable scheme implements.

A scheme owns its representation of (v, w) on each span's grid (node values, cell averages, ...)
and exposes what the simulation needs: the tension integral, a step, and node values for output.
It never names towers, strings or frames; the model (tension law, boundary data v = 8 mu t at every
span end) enters through the arguments.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from solver.errors import InputError
from solver.model.cable import end_slopes as model_end_slopes


class CableScheme(ABC):
    name: str = ""
    #: Largest stable c dt / ds.
    cfl_limit: float = 1.0
    #: One-line description for help texts.
    summary: str = ""
    #: Largest c dt / ds through slack phases and snaps (`solver.run.step_choice`): a run cuts its step to
    #: it at the first slack step.
    slack_cfl: float = 0.3
    #: False: the scheme makes energy beyond 1 % of the motion's energy when a cable released slack snaps
    #: taut, at any step (bench/slack_energy.py); a run that starts slack refuses it and names the others.
    slack_start: bool = True

    #: True: the scheme can carry the wind's and damping's sources (`source_points`/`add_at_points`)
    #: and rows with their own boundary data (`vb_rate`, `tension_spans`).
    supports_forcing: bool = False
    #: True: the scheme carries a mass per length per row, rho times the reference mass (`set_rho`,
    #: docs/ice_shedding.md); the others refuse rho != 1.
    supports_rho: bool = False
    #: How a forced run applies the sources: "strang" (operator splitting, `solver.model.forcing.kick`;
    #: second order in time) or "predictor" (inside the scheme's step, `step_forced`).
    source_method: str = "strang"

    def __init__(self, n_spans: int, cells: int, mu: float) -> None:
        self.n_spans = n_spans
        self.cells = cells
        self.ds = 1.0 / cells
        self.mu = mu
        #: Rows of the state are spans; a 3-D run has 2 N rows (N vertical, then N across the line) and
        #: sets tension_spans = N, the N of the tension law T* = S0 + (1/(2N)) sum int w^2; with spans
        #: of different lengths it is Lambda, the sum of the tension rows' lengths (a float).
        self.tension_spans: float = n_spans
        #: Boundary data v = vb_rate t* at every span end: 8 mu for the vertical (gravity); a 3-D run
        #: gives one value per row (shape (rows,)), see `solver.model.forcing`.
        self.vb_rate: float | np.ndarray = 8.0 * mu
        #: Length of every row's span in reference units (span / reference span; 1 for equal spans)
        #: and its cell size; `set_lengths` changes them. A section of unequal spans (MODEL.md
        #: section 8) solves every span in the reference coordinate x* in [0, length].
        self.lengths = np.ones(n_spans)
        self.ds_rows = self.lengths / cells
        #: Mass per length of every row's span over the reference mass (docs/ice_shedding.md): the row's wave
        #: speed is sqrt(T*/rho), its sources are divided by rho; `set_rho` changes it, at any step.
        self.rho = np.ones(n_spans)
        #: 1 / sqrt(rho) per row: the factor of the row's wave speed.
        self.rho_rs = np.ones(n_spans)

    def set_rho(self, rho) -> None:
        """Mass ratios per row (shape (rows,); a 3-D run's across rows repeat the vertical ones), before
        `init_state` or between two steps (a shedding: the state (v, w) carries over, docs/ice_shedding.md
        section 7). A compiled run takes them when its step is built (`compiled`): call it again after this."""
        rho = np.array(rho, dtype=float)
        if rho.shape != (self.n_spans,) or not np.all(np.isfinite(rho)) or not np.all(rho > 0.0):
            raise InputError(f"rho must be {self.n_spans} finite numbers > 0, got {rho!r}")
        if not self.supports_rho and np.any(rho != 1.0):
            raise InputError(f"scheme {self.name} does not carry a mass per span (ice shedding)")
        self.rho = rho
        self.rho_rs = 1.0 / np.sqrt(rho)
        self._rho_changed()

    def shift_v(self, dv) -> None:
        """Add dv[row] to v on every row (`shedding.jump(...).dv`: a shedding in wind changes a row's boundary
        rate b, and v = Y*_t + b t* must move with it so that the velocity Y*_t carries over); between steps."""
        dv = np.asarray(dv, dtype=float).reshape(-1)
        if dv.shape != (self.n_spans,):
            raise InputError(f"dv must be {self.n_spans} numbers, got {dv.shape[0]}")
        if np.any(dv != 0.0):
            self._add_to_v(dv)

    def _add_to_v(self, dv: np.ndarray) -> None:
        """v += dv per row in the scheme's own representation (node values or cell averages: the same shift)."""
        self.v += dv[:, None]

    def _rho_changed(self) -> None:
        """What a scheme caches from rho (its compiled tables)."""
        return None

    def set_lengths(self, lengths: np.ndarray) -> None:
        """Span lengths per row in reference units (shape (rows,)); call before `init_state`."""
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (self.n_spans,) or not np.all(lengths > 0.0):
            raise ValueError(f"lengths must be {self.n_spans} positive numbers")
        self.lengths = lengths.copy()
        self.ds_rows = self.lengths / self.cells

    @property
    def ds_col(self) -> np.ndarray:
        """ds_rows as a column (rows, 1), for numpy expressions over (rows, points)."""
        return self.ds_rows[:, None]

    @property
    def ds_min(self) -> float:
        """The smallest cell size over the wave speed's factor, ds sqrt(rho): the one that limits the time step
        (c dt / ds_min with c = sqrt(T*) is the largest Courant number of the rows)."""
        return float((self.ds_rows * np.sqrt(self.rho)).min())

    def _rates(self) -> np.ndarray:
        """vb_rate as one float per row, cached while vb_rate is the same object (assign a new value or
        array to change it; an array changed in place is not seen)."""
        # shared by the compiled kernels of upwind and ADER (rows are self.v's first axis)
        cached = getattr(self, "_rates_of", None)
        if cached is None or cached[0] is not self.vb_rate:
            arr = np.broadcast_to(np.asarray(self.vb_rate, dtype=float), (self.v.shape[0],)).copy()
            self._rates_of = cached = (self.vb_rate, arr)
        return cached[1]

    @abstractmethod
    def init_state(self, Y0: np.ndarray, v0: np.ndarray) -> None:
        """Set the state from node values Y*(s_j) and v(s_j) at t* = 0, s_j = j / cells, shape
        (n_spans, cells + 1). Y0 is zero at both ends of every span."""

    @abstractmethod
    def w2_per_span(self) -> np.ndarray:
        """integral w^2 over each row's span (x* in [0, length]), shape (n_spans,), as the scheme
        represents w."""

    @abstractmethod
    def step(self, T: float, t_star: float, dt_star: float) -> None:
        """Advance from t* to t* + dt* with the tension T* = T*(t*) of the current state."""

    @abstractmethod
    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """(v, w) at the nodes s_j = j / cells, shape (n_spans, cells + 1) each."""

    # -- sources (wind, damping), applied by operator splitting in `solver.model.forcing` ----------------
    def source_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(v at the scheme's source points, shape (rows, P); weights (P,) of integral_0^1 ds)."""
        raise NotImplementedError(f"scheme {self.name} does not carry sources")

    def add_at_points(self, dv: np.ndarray) -> None:
        """Add increments of v given at the source points (shape (rows, P))."""
        raise NotImplementedError(f"scheme {self.name} does not carry sources")

    def step_forced(self, T: float, t_star: float, dt_star: float, forcing) -> tuple[float, float]:
        """A step with the sources of `forcing` (a `solver.model.forcing.Forcing`) inside it (source_method
        "predictor"); returns (work of the dynamic aerodynamic force, damping loss) over the step."""
        raise NotImplementedError(f"scheme {self.name} has no source-coupled step")

    # -- output and the compiled run loop ---------------------------------------------------------
    #: "numpy" or "numba": the kernels this scheme runs (`solver.schemes.kernels.choice()`).
    kernels: str = "numpy"

    def end_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The end slopes w~ at s = 0 and s = 1 of every row (shape (rows,) each) that the support pull and the
        unloaded-string flag take: measured over the strips next to the supports on the node values `nodes()`
        gives (`solver.model.cable.end_slopes`), so the flag and the frames' pull are one quantity."""
        return model_end_slopes(self.nodes()[1])

    def compiled(self, forcing, dt_star: float, S0: float) -> tuple | None:
        """(step, nodes, state, prm) for the compiled run driver (`solver.run.compiled_loop.run`): the
        scheme's compiled functions and its arrays and constants, for a run with the tension law
        T* = S0 + sum int w^2 / (2 Lambda), time step dt_star and the sources of `forcing` (None: none).
        None where the run steps in Python: numpy kernels, no compiled step for this source method, or a
        subclass that changed a method the compiled step replaces (`_own`)."""
        return None

    def after_run(self, t_star: float) -> None:
        """The compiled driver left the state (in place) at t* = t_star: forget what depends on the state."""
        return None

    def _own(self, klass: type, *names: str) -> bool:
        """numba kernels, and the methods `names` those of `klass` (not changed by a subclass)."""
        return self.kernels == "numba" and all(getattr(type(self), n) is getattr(klass, n) for n in names)
