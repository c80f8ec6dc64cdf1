"""A run composed from its parts: line and statics, initial shape, scheme, time step, schedule.

    sim = Simulation(load_scenario("thesis-8m"))
    for frame in sim.frames():      # a generator: a long run streams, nothing is kept
        ...
    sim.stats                        # step-resolved extremes, slack intervals, wall time

Algorithm 1 of the thesis: statics (step 1), initial (v, w) (steps 2-3), then per step the
tension from the current w (eq 3.18 generalised to N spans), the scheme's update of every span
(step 4-5), and at output times Y*, X* and the suspension strings (steps 6-8).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from solver import schemes
from solver.errors import InputError, StabilityError
from solver.model import cable as model
from solver.model.catenary import catenary_fields
from solver.model.forcing import Forcing, energy_star_3d
from solver.model.statics import Statics, solve_statics, static_Y
from solver.run import compiled_loop, frame_nb, shedding_run, step_choice, twist_run
from solver.run.batch import FrameBatch, batched
from solver.run.frames import Frame, LineGeometry, RunInfo
from solver.run.stats import RunStats  # noqa: F401 - re-exported (it lived here)
from solver.scenario import InitialShape, Scenario

#: Default output cadence when a scenario gives none [s of simulated time].
DEFAULT_EVERY_S = 0.02
#: Forced runs (wind) gain energy, so the energy bound on the tension does not hold: their time step
#: is taken at this multiple of the static tension under wind (or at the energy bound if larger).
FORCED_TENSION_HEADROOM = 2.0


def initial_Y(shape: InitialShape, s: np.ndarray, statics: Statics, span: int = 0) -> np.ndarray:
    """Scaled initial shape Y*(s) of span `span` from its description (without its perturbation).
    A span of length lambda (reference units, docs/sections.md) hangs in lambda^2 Y0*(s)."""
    lam = float(statics.lengths[span])
    static = static_Y(s) if lam == 1.0 else lam * lam * static_Y(s)
    if shape.kind == "equilibrium":  # without wind: the static shape (with wind: `solver.model.forcing`)
        return static
    if shape.kind == "factor":
        return shape.value * static
    if shape.kind == "min_sag":
        return (shape.value / statics.params.sag) * static_Y(s)
    span_m = float(statics.params.span_lengths_m[span])
    from scipy.interpolate import CubicSpline  # only a profile shape needs scipy

    spline = CubicSpline(np.asarray(shape.x_m) / span_m, np.asarray(shape.z_m) / statics.y_scale_m)
    Y = spline(s)
    Y[0] = Y[-1] = 0.0
    return Y


def perturbation(amplitude_m: float, loops: int, s: np.ndarray, statics: Statics) -> np.ndarray:
    """Scaled perturbation amplitude sin(loops pi s) of an initial shape (zero at the span ends)."""
    mode = np.sin(loops * math.pi * s)
    mode[[0, -1]] = 0.0
    return (amplitude_m / statics.y_scale_m) * mode


class Simulation:
    """One run of a scenario of one tension section. Build it, then iterate `batches()` or `frames()`
    once. A line of several tension sections runs as `solver.run.sections.LineSimulation` (same
    interface); `solver.simulate(scenario)` builds whichever the scenario needs."""

    def __init__(self, scenario: Scenario) -> None:
        if scenario.more_sections:
            raise InputError(
                f"scenario {scenario.name} has {len(scenario.sections)} tension sections: "
                "build its run with solver.simulate(scenario)"
            )
        self.scenario = scenario
        p = scenario.line
        self.statics = st = solve_statics(p)
        self.geometry = LineGeometry.from_spans(
            p.span_lengths_m, p.string_length, ground_depth_m=scenario.attachment_height_m
        )
        num = scenario.numerics
        cls = schemes.get(num.scheme)
        self.forcing: Forcing | None = None
        self.ds = 1.0 / num.cells_per_span
        self.s = np.linspace(0.0, 1.0, num.cells_per_span + 1)
        #: Spans of different lengths (docs/sections.md): each solved on x* in [0, lambda_n] with
        #: cell size lambda_n ds; dsr is that per span as a column (the scalar ds for equal spans).
        self.lengths = st.lengths
        self.Lambda = st.Lambda if not st.equal_spans else p.n_spans
        self.dsr = self.ds if st.equal_spans else (self.lengths * self.ds)[:, None]
        self._sec = {} if st.equal_spans else {"lengths": st.lengths, "sigma": st.sigma}
        #: an across-line perturbation needs the 3-D state even in still air (no wind, no damping)
        across = any(sh.perturb_y_m != 0.0 for sh in scenario.initial)
        if scenario.forced or across:
            if not cls.supports_forcing:
                what = "wind or damping sources" if scenario.forced else "out-of-plane motion (perturb_y_m)"
                raise InputError(
                    f"scheme {num.scheme} does not carry {what}; use one of "
                    + ", ".join(n for n in schemes.names() if schemes.get(n).supports_forcing)
                )
            self.forcing = Forcing.build(scenario, st)
            self.scheme = cls(2 * p.n_spans, num.cells_per_span, st.mu)
            self.scheme.tension_spans = self.Lambda
            if not st.equal_spans:
                self.scheme.set_lengths(np.tile(self.lengths, 2))
            self.scheme.vb_rate = self.forcing.vb_rate
            Y0, Z0 = self._initial_3d()
            self.scheme.init_state(np.concatenate([Y0, Z0]), np.zeros((2 * p.n_spans, self.s.size)))
        else:
            self.scheme = cls(p.n_spans, num.cells_per_span, st.mu)
            if not st.equal_spans:
                self.scheme.set_lengths(self.lengths)
                self.scheme.tension_spans = self.Lambda
            Y0 = np.stack([initial_Y(sh, self.s, st, n) for n, sh in enumerate(scenario.initial)])
            Y0 += np.stack([perturbation(sh.perturb_z_m, sh.perturb_loops, self.s, st) for sh in scenario.initial])
            self.scheme.init_state(Y0, np.zeros_like(Y0))
        self.work_star = 0.0  # dynamic aerodynamic work since t = 0 (scaled)
        self.loss_star = 0.0  # damping loss since t = 0 (scaled)
        self.T0 = self._tension()
        v, w = self.scheme.nodes()
        if self.forcing is None:
            Y, _ = model.reconstruct_Y(w, self.dsr)
            self.E0 = model.energy_star(v, Y, self.T0, st.mu, 0.0, self.dsr, self.Lambda)
        else:
            self.E0, self._YZ0 = self._energy_3d(0.0, self.T0)
        lengths = None if st.equal_spans else self.lengths
        self.tension_bound_star = model.tension_bound_star(self.E0, self.T0, p.n_spans, st.mu, st.S0, lengths)
        if self.forcing is not None and self.forcing.U > 0.0:
            headroom = FORCED_TENSION_HEADROOM * self.forcing.equilibrium_tension()
            self.tension_bound_star = max(self.tension_bound_star, headroom)
        self.dt_star = self._time_step()
        self.t_end_star = self._t_end()
        self.n_steps = max(1, math.ceil(self.t_end_star / self.dt_star - 1e-9))
        self.every_steps = self._every()
        self.stats = RunStats()
        self.dt_first_star = self.dt_star  # the step chosen at the start (`step_choice` may cut it)
        if self.T0 <= 0.0:  # released slack: refused by a scheme that makes energy at the snap, else the slack step
            if not cls.slack_start:
                ok = ", ".join(n for n in schemes.names() if schemes.get(n).slack_start)
                raise InputError(
                    f"scheme {num.scheme} is not offered for a cable released slack (T* = {self.T0:.3g} at t = 0): "
                    f"it makes energy when the cable snaps taut (bench/slack_energy.py); use one of {ok}"
                )
            step_choice.on_slack(self, 0)
        self.sheddings = shedding_run.Sheddings(self)  # [[ice_shedding]] of this section (none: inert)
        self.twist = twist_run.build(self)  # [torsion]: the twist per span (None: none)

    # -- set-up ---------------------------------------------------------------------------------
    def _initial_3d(self) -> tuple[np.ndarray, np.ndarray]:
        """(Y*, Z*) at the nodes of every span: the shape (the static state under wind for kind
        "equilibrium", else the given vertical shape with Z* = 0) plus the perturbations."""
        st, f, s = self.statics, self.forcing, self.s
        Ys, Zs = [], []
        for n, sh in enumerate(self.scenario.initial):
            if sh.kind == "equilibrium":
                Y, Z = f.equilibrium(s, float(self.lengths[n]))
            else:
                Y, Z = initial_Y(sh, s, st, n), np.zeros_like(s)
            Ys.append(Y + perturbation(sh.perturb_z_m, sh.perturb_loops, s, st))
            Zs.append(Z + perturbation(sh.perturb_y_m, sh.perturb_loops, s, st))
        return np.stack(Ys), np.stack(Zs)

    def _tension(self) -> float:
        return model.tension_star(self.statics.S0, self.scheme.w2_per_span(), self.Lambda)

    def _energy_3d(
        self, t_star: float, T: float, v: np.ndarray | None = None, YZ: np.ndarray | None = None
    ) -> tuple[float, tuple[np.ndarray, np.ndarray]]:
        """The 3-D energy of the current state and its (Y*, Z*) (drift-corrected, as drawn); v and YZ: the
        node values of v and the reconstructed rows of all 2 N rows, when the caller has them."""
        N = self.scenario.line.n_spans
        if v is None:
            v, w = self.scheme.nodes()
            dsr = self.dsr if np.ndim(self.dsr) == 0 else np.tile(self.dsr, (2, 1))
            YZ, _ = model.reconstruct_Y(w, dsr)
        vel = v - np.asarray(self.scheme.vb_rate)[:, None] * t_star  # the forcing's (a shedding in wind: its own)
        E = energy_star_3d(vel[:N], vel[N:], YZ[:N], T, self.statics.mu, self.dsr, self.Lambda, self.scheme.rho[:N])
        return E, (YZ[:N], YZ[N:])

    def _time_step(self) -> float:
        num, st = self.scenario.numerics, self.statics
        c_max = math.sqrt(max(self.tension_bound_star, 0.0))
        limit = self.scheme.cfl_limit
        if num.cfl is not None:
            if num.cfl > limit:
                raise InputError(f"cfl must be <= {limit:g} for scheme {num.scheme}, got {num.cfl:g}")
            return num.cfl * self.scheme.ds_min / max(c_max, 1e-12)
        dt = num.dt_star if num.dt_star is not None else st.t_star(num.dt_s)
        cfl = c_max * dt / self.scheme.ds_min
        if cfl > limit:
            dt_ok = limit * self.scheme.ds_min / c_max
            raise StabilityError(
                f"time step {st.seconds(dt):.4g} s (dt* = {dt:.4g}) breaks the {num.scheme} stability limit: "
                f"c dt/ds = {cfl:.3g} > {limit:g} at the largest tension the energy allows "
                f"({self.tension_bound_star * st.T_ref:.5g} N); use dt <= {st.seconds(dt_ok):.4g} s or --cfl"
            )
        return dt

    def _t_end(self) -> float:
        out = self.scenario.output
        return out.t_end_star if out.t_end_star is not None else self.statics.t_star(out.t_end_s)

    def _every(self) -> int:
        out = self.scenario.output
        if out.every_steps is not None:
            return out.every_steps
        every_s = out.every_s if out.every_s is not None else DEFAULT_EVERY_S
        return max(1, round(self.statics.t_star(every_s) / self.dt_star))

    @property
    def dt_s(self) -> float:
        return self.statics.seconds(self.dt_star)

    @property
    def cfl_max(self) -> float:
        """c dt / ds at the largest tension the energy allows."""
        return math.sqrt(max(self.tension_bound_star, 0.0)) * self.dt_star / self.scheme.ds_min

    def info(self) -> RunInfo:
        """The run's header for sinks and recordings."""
        st, sc, p = self.statics, self.scenario, self.scenario.line
        # the static state's energy with the same quadrature as the frames' (exact: -16/3 mu + mu^2/2 per span)
        Ys = np.tile(static_Y(self.s), (p.n_spans, 1)) * (self.lengths**2)[:, None]
        e_static = model.energy_star(np.zeros_like(Ys), Ys, st.mu, st.mu, 0.0, self.dsr, self.Lambda)
        return RunInfo(
            scenario_name=sc.name,
            description=sc.description,
            scenario_source=sc.source,
            scheme=sc.numerics.scheme,
            cells_per_span=sc.numerics.cells_per_span,
            dt_s=self.dt_s,
            dt_star=self.dt_star,
            t_end_s=st.seconds(self.n_steps * self.dt_star),
            n_steps=self.n_steps,
            every_steps=self.every_steps,
            n_spans=p.n_spans,
            span_m=p.span,
            sag_m=p.sag,
            string_length_m=p.string_length,
            unstretched_length_m=st.L,
            eps=st.eps,
            mu=st.mu,
            S0=st.S0,
            T_ref_N=st.T_ref,
            omega_ref=st.omega_ref,
            static_tension_N=st.static_tension_N,
            static_energy_J=e_static * st.energy_scale_J,
            initial_energy_J=self.E0 * st.energy_scale_J,
            tension_bound_N=self.tension_bound_star * st.T_ref,
            cfl_max=self.cfl_max,
            span_sags_m=tuple(float(x) for x in p.sag * self.lengths**2),
            geometry=self.geometry,
            **self._wind_info(),
            **catenary_fields(p.span, p.sag, p.EA, p.m * p.g, st.static_tension_N),
            **self._static_tower_loads(),
            sheddings=self.sheddings.infos(),
            twist=self.twist is not None,
        )

    def static_tower_loads(self, wind: bool = False) -> np.ndarray:
        """(towers, 3) the tower loads of the static state [N] (`model.tower_loads_N`): at rest in still air (T* = mu,
        w = lambda (8 s - 4) per span), or under the mean wind (`Forcing.equilibrium`); the strings hang plumb."""
        st, lam = self.statics, self.lengths[:, None]
        scale = st.T_ref * st.eps
        zeros = np.zeros(self.scenario.line.n_spans - 1)
        if not wind:
            return model.tower_loads_N(lam * (8.0 * self.s - 4.0), None, st.mu, zeros, st.T_ref, scale)
        f = self.forcing
        slopes = [
            [np.gradient(Y, h, edge_order=2) for Y in f.equilibrium(self.s, float(x))]  # exact: parabolas
            for x, h in zip(self.lengths, self.lengths * self.ds, strict=True)
        ]
        w, wy = (np.stack([sl[i] for sl in slopes]) for i in (0, 1))
        return model.tower_loads_N(w, wy, f.equilibrium_tension(), zeros, st.T_ref, scale)

    def _static_tower_loads(self) -> dict:
        out = {"static_tower_load_N": tuple(map(tuple, self.static_tower_loads().tolist()))}
        if self.forcing is not None and self.forcing.U > 0.0:
            out["static_tower_load_wind_N"] = tuple(map(tuple, self.static_tower_loads(wind=True).tolist()))
        return out

    def _wind_info(self) -> dict:
        sc, f = self.scenario, self.forcing
        out: dict = {
            "conductor": sc.section.conductor,
            "conductor_diameter_m": sc.section.iced_diameter_m,
            "rated_strength_N": sc.section.rated_strength_N * (sc.bundle.subconductors if sc.bundle else 1),
        }
        if sc.wind is not None:
            out |= {"wind_speed_m_s": sc.wind.speed_m_s, "air_density_kg_m3": sc.wind.air_density_kg_m3}
            out["aero_set"] = sc.wind.aero
            if f is not None:
                out["static_tension_wind_N"] = f.equilibrium_tension() * self.statics.T_ref
        if f is not None and f.c_star > 0.0:
            dmp = sc.damping
            if dmp.ratio is not None:
                out["damping_ratio"] = dmp.ratio
            else:  # at the lowest antisymmetric in-plane mode of a span, omega* = 2 pi sqrt(T0*)
                out["damping_ratio"] = f.c_star / (2.0 * 2.0 * math.pi * math.sqrt(max(self.T0, 1e-300)))
        return out

    # -- output ---------------------------------------------------------------------------------
    def frame(self, step: int, t_star: float, T: float) -> Frame:
        """Build the output frame of the current state (Algorithm 1 steps 6-8), in SI units; with the twist's
        (`solver.run.twist_run`)."""
        out = self._frame_nb(step, t_star, T) if self.scheme.kernels == "numba" else self._frame_np(step, t_star, T)
        return out if self.twist is None else self.twist.dress(out)

    def _frame_np(self, step: int, t_star: float, T: float) -> Frame:
        st, p, g = self.statics, self.scenario.line, self.geometry
        N = p.n_spans
        v, w = self.scheme.nodes()
        dsr = self.dsr if np.ndim(self.dsr) == 0 or self.forcing is None else np.tile(self.dsr, (2, 1))
        Y, drift = model.reconstruct_Y(w, dsr)
        v_all, YZ = v, Y
        if self.forcing is not None:
            Z, (v, w, w_across), Y = Y[N:], (v[:N], w[:N], w[N:]), Y[:N]
            X = model.reconstruct_X(w, self.dsr, T, st.S0, w_across, **self._sec)
        else:
            X = model.reconstruct_X(w, self.dsr, T, st.S0, **self._sec)
        a = p.string_length
        delta = st.x_scale_m * X[1:, 0]  # attachment offset of string k along the line [m]
        lift = a - np.sqrt(np.maximum(a * a - delta * delta, 0.0))
        end_z = np.concatenate([[0.0], lift, [0.0]])
        x = g.tower_top[:-1, 0][:, None] + st.L * self.lengths[:, None] * self.s[None, :] + st.x_scale_m * X
        z = st.y_scale_m * Y + end_z[:-1, None] * (1.0 - self.s) + end_z[1:, None] * self.s
        y = np.zeros_like(x) if self.forcing is None else st.y_scale_m * Z
        cable = np.stack([x, y, z], axis=-1)
        pivots = g.tower_top[1:-1]
        ends = np.stack([pivots[:, 0] + delta, np.zeros(N - 1), lift], axis=1)
        swing = np.degrees(np.arcsin(np.clip(delta / a, -1.0, 1.0)))
        across = w_across if self.forcing is not None else None
        towers = model.tower_loads_N(w, across, T, swing, st.T_ref, st.T_ref * st.eps)  # N: dz/dx = eps w (MODEL.md 2a)
        pull = towers[1:-1, 0].copy()  # the support pull is an inner tower's vertical load
        extra = {}
        if self.forcing is None:
            E = model.energy_star(v, Y, T, st.mu, t_star, self.dsr, self.Lambda, self.scheme.rho)
            if self.loss_star:  # the energy the shed ice took (`solver.run.shedding_run`)
                extra = {"damping_loss_J": self.loss_star * st.energy_scale_J}
        else:
            E, (Yn, Zn) = self._energy_3d(t_star, T, v_all, YZ)
            work = self.work_star + self.forcing.static_work(Yn, Zn, *self._YZ0, self.dsr)
            extra = {"work_in_J": work * st.energy_scale_J, "damping_loss_J": self.loss_star * st.energy_scale_J}
        return Frame(
            step=step,
            t_s=st.seconds(t_star),
            t_star=t_star,
            tension_N=max(T, 0.0) * st.T_ref,
            tension_star=T,
            energy_J=E * st.energy_scale_J,
            energy_star=E,
            slack=T <= 0.0,
            cable_xyz=cable,
            string_pivot_xyz=pivots.copy(),
            string_end_xyz=ends,
            string_swing_deg=swing,
            support_pull_N=pull,
            tower_load_N=towers,
            y_drift_star=float(np.max(np.abs(drift))),
            **extra,
        )

    def _frame_nb(self, step: int, t_star: float, T: float) -> Frame:
        """`frame` with the arrays and numbers built in one compiled call (`solver.run.frame_nb`, same formulas)."""
        head, tail, units = self._frame_constants()
        v, w = self.scheme.nodes()
        N = self.scenario.line.n_spans
        b = FrameBatch.empty(1, N, self.s.size, N - 1, self.geometry.tower_top[1:-1])
        frame_nb.frame_arrays(
            np.ascontiguousarray(v), np.ascontiguousarray(w), T, t_star, self.work_star, self.loss_star, step, head,
            tail, units, b.cable_xyz[0], b.string_end_xyz[0], b.string_swing_deg[0], b.support_pull_N[0],
            b.tower_load_N[0], b.scalars[0],
        )  # fmt: skip
        return b.frame(0)

    def _frame_constants(self) -> tuple[tuple, tuple, np.ndarray]:
        """What does not change during a run: the head, tail and units arguments of `frame_nb.frame_arrays`
        (units: T_ref [N], omega_ref [1/s], Lambda, the energy scale [J], the pull scale T_ref eps [N]); computed
        once a run."""
        consts = self.__dict__.get("_frame_consts")
        if consts is None:
            consts = self._frame_consts = self._frame_constants_now()
        return consts

    def _frame_constants_now(self) -> tuple[tuple, tuple, np.ndarray]:
        st, p, g = self.statics, self.scenario.line, self.geometry
        N = p.n_spans
        forced = self.forcing is not None
        if forced:
            Y0, Z0, fz0, fy0, rate = *self._YZ0, self.forcing.fz0, self.forcing.fy0, np.asarray(self.scheme.vb_rate)
        else:
            Y0 = Z0 = np.zeros((1, 1))
            fz0 = fy0 = 0.0
            rate = np.full(N, 8.0 * st.mu)
        head = (N, forced, np.ascontiguousarray(self.scheme.ds_rows[:N]), st.sigma, self.lengths, self.s, st.L)
        head += (st.x_scale_m, st.y_scale_m, p.string_length, np.ascontiguousarray(g.tower_top[:, 0]), rate, st.mu)
        units = np.array([st.T_ref, st.omega_ref, self.Lambda, st.energy_scale_J, st.T_ref * st.eps], dtype=float)
        return head, (Y0, Z0, fz0, fy0, np.ascontiguousarray(self.scheme.rho[:N])), units

    def _kick(self, t_star: float, tau: float, twist=None) -> None:
        work, loss = self.forcing.kick(self.scheme, t_star, tau, twist)
        self.work_star += work
        self.loss_star += loss

    # -- the run --------------------------------------------------------------------------------
    def batches(self, size: int = 256) -> Iterator[FrameBatch]:
        """The run's frames in batches of at most `size` (struct of arrays, `solver.run.batch`): with compiled
        kernels built natively by the compiled run (`solver.run.compiled_loop`), else grouped from `frames`.
        Raises SimulationError (after the last good frames) on non-finite values."""
        kernel = compiled_loop.kernel(self)
        if kernel is None:
            return batched(self._frames(), size)
        return compiled_loop.batches(self, kernel, size)

    def frames(self) -> Iterator[Frame]:
        """Step to the end time, yielding a frame at step 0, every `every_steps` steps and at the last
        step (the frames of `batches`, as views of their rows). Raises SimulationError (after the last
        good frame) on non-finite values."""
        kernel = compiled_loop.kernel(self)
        if kernel is None:
            yield from self._frames()
            return
        for batch in compiled_loop.batches(self, kernel, 256):
            yield from batch.frames()

    def _frames(self) -> Iterator[Frame]:
        """The per-step loop in Python: numpy kernels (the reference), or a scheme without a compiled step
        (`solver.run.step_loop`)."""
        from solver.run.step_loop import frames

        return frames(self)
