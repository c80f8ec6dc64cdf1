"""What the solver hands out: static line geometry once, then a Frame on every output step.

All values are SI (metres, newtons, seconds, joules) in the drawing frame of MODEL.md section 7:
right-handed, z up, x along the line, y across it (downwind; 0 without wind), z = 0 at the attachment
level. Towers stand at x = k S; the end towers hold the cable directly at z = 0, the inner ones
through a suspension string hanging from a cross-arm pivot at z = a.
Scaled quantities are carried alongside with a `_star` suffix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Drawing choice: ground level below the attachment level [m].
GROUND_DEPTH_M = 30.0
#: Drawing choice: half-length of the cross-arms [m].
CROSS_ARM_HALF_M = 4.0


@dataclass(frozen=True)
class ConductorPlace:
    """Where one conductor of a line of several hangs on the towers: attach_y_m across the line from the tower
    axis (downwind +), attach_z_m above the reference attachment level [m]; its string length [m] and
    (iced) diameter [m]; earth_wire: drawn thinner."""

    name: str
    attach_y_m: float
    attach_z_m: float
    string_length_m: float
    diameter_m: float = 0.0
    earth_wire: bool = False


@dataclass(frozen=True)
class LineGeometry:
    """What never moves. tower_base/tower_top: (N + 1, 3); the tops of the end and strain (dead-end)
    towers are the cable's attachment points, the suspension towers' tops the string pivots.
    cross_arms: (N + 1, 2, 3) segment end points. ground_z: height of the ground [m].
    span_m: the (first) span; span_lengths_m: every span's length (N,) [m]; strain: (N + 1,) True at
    the towers that hold the cable directly (the two ends and the strain towers between tension
    sections), False at suspension towers (None in recordings made before sections: ends only).
    conductors: several conductors on the same towers (empty: one, at the reference point); a frame's rows
    (`cable_xyz`'s first axis) are then conductor by conductor, n_spans rows each (`n_rows`), its strings
    likewise; cross_arms then holds every arm segment (any number of them, (A, 2, 3))."""

    n_spans: int
    span_m: float
    string_length_m: float
    tower_base: np.ndarray
    tower_top: np.ndarray
    cross_arms: np.ndarray
    ground_z: float
    span_lengths_m: np.ndarray | None = None
    strain: np.ndarray | None = None
    conductors: tuple[ConductorPlace, ...] = ()

    @property
    def n_conductors(self) -> int:
        return max(1, len(self.conductors))

    @property
    def n_rows(self) -> int:
        """Rows of a frame's cable_xyz: n_spans for each conductor."""
        return self.n_conductors * self.n_spans

    @property
    def row_span(self) -> np.ndarray:
        """(n_rows,) the span (0-based along the line) of each row of a frame's cable_xyz."""
        return np.tile(np.arange(self.n_spans), self.n_conductors)

    @property
    def row_conductor(self) -> np.ndarray:
        """(n_rows,) the conductor (0-based) of each row of a frame's cable_xyz."""
        return np.repeat(np.arange(self.n_conductors), self.n_spans)

    @property
    def row_offset_m(self) -> np.ndarray:
        """(n_rows, 3) each row's attachment point relative to the reference one (0, y, z) [m]."""
        places = self.conductors or (ConductorPlace("", 0.0, 0.0, self.string_length_m),)
        off = np.array([[0.0, c.attach_y_m, c.attach_z_m] for c in places], dtype=float)
        return np.repeat(off, self.n_spans, axis=0)

    @property
    def row_lengths_m(self) -> np.ndarray:
        """(n_rows,) the span length of each row [m]."""
        spans = self.span_lengths_m if self.span_lengths_m is not None else np.full(self.n_spans, self.span_m)
        return np.tile(np.asarray(spans, dtype=float), self.n_conductors)

    def row_label(self, row: int) -> str:
        """How a row of cable_xyz is named to a user: "span 2", or "A span 2" on a line of several conductors."""
        span = f"span {row % self.n_spans + 1}"
        return f"{self.conductors[row // self.n_spans].name} {span}" if self.conductors else span

    @property
    def length_m(self) -> float:
        """Length of the line from the first to the last tower [m]."""
        return float(self.tower_top[-1, 0] - self.tower_top[0, 0])

    @property
    def strain_towers(self) -> np.ndarray:
        """(N + 1,) bool: towers holding the cable directly (ends and strain towers)."""
        if self.strain is not None:
            return np.asarray(self.strain, dtype=bool)
        out = np.zeros(self.n_spans + 1, dtype=bool)
        out[[0, -1]] = True
        return out

    @property
    def string_towers(self) -> np.ndarray:
        """Indices of the suspension towers, in the order of a frame's strings."""
        return np.flatnonzero(~self.strain_towers)

    @staticmethod
    def build(n_spans: int, span_m: float, string_length_m: float) -> LineGeometry:
        return LineGeometry.from_spans(np.full(n_spans, float(span_m)), string_length_m)

    @staticmethod
    def from_spans(
        spans_m: np.ndarray,
        string_length_m: float,
        strain: np.ndarray | None = None,
        ground_depth_m: float = GROUND_DEPTH_M,
        conductors: tuple[ConductorPlace, ...] = (),
    ) -> LineGeometry:
        """Towers at the cumulative span lengths; `strain` (N + 1,) marks dead-end towers (default: the
        two ends only, a single tension section); the ground `ground_depth_m` below the attachment level.
        With `conductors`, each tower reaches its highest arm and carries an arm at every conductor's level
        (the pivot of its string at a suspension tower, its attachment at a strain tower)."""
        spans = np.asarray(spans_m, dtype=float)
        n_spans = spans.size
        x = np.concatenate([[0.0], np.cumsum(spans)])
        if np.all(spans == spans[0]):
            x = np.arange(n_spans + 1) * spans[0]  # the same numbers as before sections existed
        if strain is None:
            strain = (np.arange(n_spans + 1) == 0) | (np.arange(n_spans + 1) == n_spans)
        strain = np.asarray(strain, dtype=bool)
        top_z = np.where(strain, 0.0, string_length_m)
        base = np.stack([x, np.zeros_like(x), np.full_like(x, -ground_depth_m)], axis=1)
        top = np.stack([x, np.zeros_like(x), top_z], axis=1)
        arms = np.stack([top + [0.0, -CROSS_ARM_HALF_M, 0.0], top + [0.0, CROSS_ARM_HALF_M, 0.0]], axis=1)
        if conductors:
            top, arms = _arms(x, strain, conductors)
        ground, places = -ground_depth_m, tuple(conductors)
        return LineGeometry(n_spans, float(spans[0]), string_length_m, base, top, arms, ground, spans, strain, places)


def _arms(x: np.ndarray, strain: np.ndarray, conductors: tuple[ConductorPlace, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Tower tops (N + 1, 3) and arm segments (A, 2, 3) of a line of several conductors: at every tower one arm
    per level at which conductors hang, reaching 1 m past the furthest of them on each side of the axis."""
    tops, arms = [], []
    for xk, dead in zip(x.tolist(), strain.tolist(), strict=True):
        levels: dict[float, list[float]] = {}
        for c in conductors:
            z = c.attach_z_m + (0.0 if dead else c.string_length_m)
            levels.setdefault(round(z, 6), []).append(c.attach_y_m)
        for z, ys in levels.items():
            lo, hi = min(min(ys), 0.0) - 1.0, max(max(ys), 0.0) + 1.0
            arms.append([[xk, lo, z], [xk, hi, z]])
        tops.append([xk, 0.0, max(levels)])
    return np.array(tops, dtype=float), np.array(arms, dtype=float)


@dataclass(frozen=True)
class Frame:
    """One output instant.

    cable_xyz: (N, M + 1, 3) each span's cable polyline [m];
    string_pivot_xyz, string_end_xyz: (K, 3) suspension strings (pivot on the cross-arm, lower end
    holding the cable) [m], one per suspension tower (`LineGeometry.string_towers`; K = N - 1 on a
    line of one tension section); string_swing_deg: (K,) swing from vertical, positive towards +x;
    support_pull_N: (K,) net downward pull of the cable on each string [N] (negative: the string is
    unloaded, outside the model);
    tension_N: horizontal tension, uniform along the line [N]; energy_J: the model's energy
    invariant (MODEL.md section 3) in joules; slack: T* <= 0 at this instant;
    y_drift_star: largest |integral_0^1 w| over the spans (the scheme's error in Y*(1) = 0).
    """

    step: int
    t_s: float
    t_star: float
    tension_N: float
    tension_star: float
    energy_J: float
    energy_star: float
    slack: bool
    cable_xyz: np.ndarray
    string_pivot_xyz: np.ndarray
    string_end_xyz: np.ndarray
    string_swing_deg: np.ndarray
    support_pull_N: np.ndarray
    y_drift_star: float
    #: Cumulative work of the aerodynamic forces since t = 0 [J] and energy removed by structural
    #: damping [J]: energy_J - energy_J(t = 0) = work_in_J - damping_loss_J up to the scheme's error.
    work_in_J: float = 0.0
    damping_loss_J: float = 0.0
    #: A line of several tension sections (docs/sections.md): each section's horizontal tension [N]
    #: and T* (its own scales); tension_N above is then the largest of them. None for one section.
    section_tension_N: np.ndarray | None = None
    section_tension_star: np.ndarray | None = None
    #: (towers, 3) the cable's load on each tower [N]: vertical (down +), longitudinal (+x), transverse (+y,
    #: downwind) (`solver.model.cable.tower_loads_N`); on a line of several sections a strain tower carries both.
    tower_load_N: np.ndarray | None = None
    #: A line of several conductors: each pair's smallest distance [m] (`solver.run.clearance.pair_clearance`,
    #: pairs in `pairs` order); None for one conductor.
    clearance_m: np.ndarray | None = None
    #: Interphase spacers (`RunInfo.spacers`): each one's axial force [N] (tension +); None without spacers.
    spacer_force_N: np.ndarray | None = None
    #: A run with the conductor's twist ([torsion], docs/torsion.md): (twist_max_deg, twist_mid_deg), the largest
    #: |twist| of any point of any conductor and the twist at mid-span of span 1 (of the line's first conductor)
    #: [deg], nose-up +; None without [torsion].
    twist_deg: np.ndarray | None = None

    @property
    def twist_max_deg(self) -> float:
        return float("nan") if self.twist_deg is None else float(self.twist_deg[0])

    @property
    def twist_mid_deg(self) -> float:
        return float("nan") if self.twist_deg is None else float(self.twist_deg[1])

    @property
    def scalars(self) -> np.ndarray:
        """(11,) float64: the frame's numbers in SCALARS order (step and slack as 0/1 too), what a
        FrameBatch's `scalars` row holds."""
        return np.array([getattr(self, name) for name in SCALARS], dtype=float)


#: The numbers of a frame in a FrameBatch's `scalars` row, in this order (steps < 2**53 are exact).
SCALARS = (
    "step",
    "slack",
    "t_s",
    "t_star",
    "tension_N",
    "tension_star",
    "energy_J",
    "energy_star",
    "y_drift_star",
    "work_in_J",
    "damping_loss_J",
)


#: The per-frame arrays a FrameBatch holds, by Frame field name.
BLOCK_FIELDS = ("cable_xyz", "string_pivot_xyz", "string_end_xyz", "string_swing_deg", "support_pull_N")


@dataclass(frozen=True)
class SectionInfo:
    """One tension section of a line of several (docs/sections.md): spans first_span ..
    first_span + n_spans - 1 between two strain towers, with their lengths [m], the ruling span and its
    static sag [m], the static horizontal tension [N] and the section's own scales (T* = T / T_ref_N,
    t* = omega_ref t, dt_star its time step in t*)."""

    first_span: int
    n_spans: int
    spans_m: tuple[float, ...]
    ruling_span_m: float
    sag_m: float
    static_tension_N: float
    T_ref_N: float
    omega_ref: float
    dt_star: float
    static_tension_wind_N: float = 0.0
    #: On a line of several conductors: the conductor's name and the section's number along the line (from 1).
    conductor: str = ""
    number: int = 0

    @property
    def label(self) -> str:
        """How the section is named to a user (`section_name`)."""
        return section_name(self.conductor, self.number)


def section_name(conductor: str, number: int) -> str:
    """A tension section's name: "section 2", "A" (a conductor of one section), "A section 2" (number 0: the line's
    only section)."""
    if not conductor:
        return f"section {number}" if number else "section"
    return conductor if number == 0 else f"{conductor} section {number}"


def section_label(sec: SectionInfo, k: int) -> str:
    """The name of entry k of `RunInfo.sections` ("section 2", "A", "A section 2"; from recordings made before
    sections had labels, "section k + 1")."""
    return sec.label if sec.conductor or sec.number else f"section {k + 1}"


def section_key(sec: SectionInfo, k: int) -> str:
    """The name of entry k of `RunInfo.sections` in column names: "section_2", "A", "A_section_2"."""
    if sec.conductor:
        return sec.conductor + (f"_section_{sec.number}" if sec.number else "")
    return f"section_{k + 1}"


@dataclass(frozen=True)
class ConductorInfo:
    """One conductor of a line of several: its place (`ConductorPlace` fields), its data and static state -
    mass per length (iced) [kg/m], EA [N], static horizontal tension at rest and under the mean wind [N]
    (largest of its sections), the static sag of its (ruling) span [m], and its sections' entries in
    `RunInfo.sections` (first_section .. first_section + n_sections - 1)."""

    name: str
    attach_y_m: float
    attach_z_m: float
    earth_wire: bool
    mass_kg_per_m: float
    EA_N: float
    diameter_m: float
    sag_m: float
    static_tension_N: float
    static_tension_wind_N: float
    first_section: int
    n_sections: int
    conductor: str = ""
    #: Swing of the conductor's sag plane under the mean wind [deg] from vertical, downwind + (0 in still air):
    #: atan(transverse / vertical) of its static load on the first tower.
    swing_deg: float = 0.0


@dataclass(frozen=True)
class SpacerInfo:
    """An interphase spacer of the run (`solver.run.spacers`): between conductors a and b, in span `span` (from 1)
    at `position_m` from its first tower; the length it holds [m] (the distance there at the start)."""

    a: str
    b: str
    span: int
    position_m: float
    length_m: float

    @property
    def label(self) -> str:
        return f"{self.a}-{self.b} span {self.span} at {self.position_m:g} m"


@dataclass(frozen=True)
class RunInfo:
    """The header of a run: what a sink needs to know before the first frame (and what a
    recording stores to describe and re-run it). Numbers in SI, scaled ones with `_star`."""

    scenario_name: str
    description: str
    scenario_source: str
    scheme: str
    cells_per_span: int
    dt_s: float
    dt_star: float
    t_end_s: float
    n_steps: int
    every_steps: int
    n_spans: int
    span_m: float
    sag_m: float
    string_length_m: float
    unstretched_length_m: float
    eps: float
    mu: float
    S0: float
    T_ref_N: float
    omega_ref: float
    static_tension_N: float
    static_energy_J: float
    initial_energy_J: float
    tension_bound_N: float
    cfl_max: float
    geometry: LineGeometry
    # -- wind and damping (issue 6); defaults describe a free-vibration run ------------------------
    wind_speed_m_s: float = 0.0
    air_density_kg_m3: float = 1.225
    #: Diameter the wind sees (iced when ice is given) [m]; 0 = not given.
    conductor_diameter_m: float = 0.0
    #: Rated tensile strength [N]; 0 = unknown.
    rated_strength_N: float = 0.0
    conductor: str = ""
    aero_set: str = ""
    #: Structural damping as a ratio at the line's lowest in-plane antisymmetric frequency
    #: (2 pi sqrt(T0*) omega_ref): c / (2 m omega); 0 = none.
    damping_ratio: float = 0.0
    #: Tension of the static state under the mean wind [N]; 0 = no wind (then static_tension_N).
    static_tension_wind_N: float = 0.0
    #: Lines of several tension sections: one entry per section (the scalar fields above then describe
    #: the first section, static tensions the largest); empty for a line of one section.
    sections: tuple[SectionInfo, ...] = ()
    #: Static mid-span sag of every span [m] (spans of different lengths sag differently); empty in
    #: recordings made before sections existed: then every span sags sag_m.
    span_sags_m: tuple[float, ...] = ()
    #: The elastic catenary of the (ruling) span with the same span, sag, EA and weight
    #: (`solver.model.catenary`): its horizontal tension [N], its strain at the supports, and the reduced
    #: model's static tension against it, static_tension_N / catenary_tension_N - 1 (0: not computed, as in
    #: recordings made before it was).
    catenary_tension_N: float = 0.0
    catenary_strain: float = 0.0
    statics_error: float = 0.0
    #: Loads on each tower in the static state [N], ((vertical, longitudinal, transverse), ...) as
    #: `Frame.tower_load_N`: at rest in still air, and under the mean wind (empty: no wind, or a recording
    #: made before tower loads existed).
    static_tower_load_N: tuple[tuple[float, float, float], ...] = ()
    static_tower_load_wind_N: tuple[tuple[float, float, float], ...] = ()
    #: Several conductors on the same towers: one entry each (then `sections` has an entry per conductor and
    #: section, conductor by conductor, span_sags_m one per row of a frame, static tower loads are summed over
    #: the conductors and the scalar fields above describe the first conductor); empty for one conductor.
    conductors: tuple[ConductorInfo, ...] = ()
    #: Interphase spacers between the conductors (empty: none).
    spacers: tuple[SpacerInfo, ...] = ()
    #: Ice sheddings (`solver.run.shedding_run.SheddingInfo`, one per [[ice_shedding]]; empty: none).
    sheddings: tuple = ()
    #: The run carries the conductor's twist ([torsion], docs/torsion.md): its frames have `twist_deg`.
    twist: bool = False
