"""The scenario's schema: frozen dataclasses of a line, its initial shape, wind, damping, numerics and
output, the keys of each TOML table, and the checks of values that the dataclasses themselves imply.

`solver.scenario.parse` turns a TOML document into these; `solver.scenario.write` turns them back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from solver.errors import InputError
from solver.model.statics import LineParams

LINE_KEYS = {
    "mass_kg_per_m": "m",
    "g_m_per_s2": "g",
    "EA_N": "EA",
    "span_m": "span",
    "sag_m": "sag",
    "n_spans": "n_spans",
    "string_length_m": "string_length",
}
SHAPE_KEYS = ("factor", "min_sag_m", "profile_x_m")
PERTURB_KEYS = ("perturb_z_m", "perturb_y_m", "perturb_loops", "perturb_twist_deg")
#: [line] (or [[line.section]]) keys of a section of unequal spans and of a section strung to a tension.
SPAN_KEYS = ("spans_m", "tension_N")
SECTION_KEYS = ("conductor", "diameter_m", "ice_thickness_m", "ice_density_kg_m3", "rated_strength_N")
WIND_KEYS = ("speed_m_s", "air_density_kg_m3", "aero", "alpha0_deg")
DAMPING_KEYS = ("ratio", "frequency_hz", "coefficient_N_s_per_m2")
#: [[conductor]] keys: where the conductor hangs on the towers, whether it is an earth wire, and the keys of
#: [line], [initial] and [wind] it may give for itself (the others are the line's: spans, sections, towers).
CONDUCTOR_KEYS = ("name", "attach_y_m", "attach_z_m", "earth_wire")
CONDUCTOR_LINE_KEYS = (
    "conductor", "mass_kg_per_m", "EA_N", "diameter_m", "sag_m", "tension_N", "ice_thickness_m", "ice_density_kg_m3",
    "rated_strength_N", "string_length_m",
)  # fmt: skip
CONDUCTOR_WIND_KEYS = ("aero", "alpha0_deg")
#: [[spacer]] keys: an interphase spacer between two conductors at a point of a span.
SPACER_KEYS = ("between", "span", "position_m")
#: [[ice_shedding]] keys (`solver.scenario.shedding_list`).
SHEDDING_KEYS = ("conductor", "spans", "t_s", "fraction")
#: [torsion] keys (`solver.scenario.torsion_list`, docs/torsion.md), [line] bundle's and [[pendulum]]'s.
TORSION_KEYS = ("GJ_N_m2", "inertia_kg_m", "ice_eccentricity_m", "ice_angle_deg", "damping_ratio",
                "characteristic_radius_m", "modes")  # fmt: skip
BUNDLE_KEYS = ("subconductors", "spacing_m")
PENDULUM_KEYS = ("conductor", "span", "position_m", "mass_kg", "arm_m")
#: At most this many conductors on one line (pairs grow as n^2: 12 give 66 clearance columns).
MAX_CONDUCTORS = 12
#: Height of the conductor's attachment points above the ground [m] ([line] attachment_height_m): where the
#: ground is, for the ground clearance (and the drawing).
ATTACHMENT_HEIGHT_M = 30.0


@dataclass(frozen=True)
class InitialShape:
    """Initial shape of one span, at rest.

    kind "factor": Y*(s) = value * Y0*(s) (the static parabola scaled);
    kind "min_sag": the static shape scaled so its lowest point is `value` metres below the
    supports (the thesis's "minimum at X m"), i.e. factor = value / D;
    kind "profile": z [m] (negative down) given at distances x [m] from the span's first tower,
    interpolated by a cubic spline; it must start and end at 0 m;
    kind "equilibrium": the static state under the mean wind load (the static shape without wind).
    A perturbation perturb_z_m sin(k pi s) (vertical) and perturb_y_m sin(k pi s) (across, +y
    downwind), k = perturb_loops, is added to any of them [m].
    """

    kind: str
    value: float = 1.0
    x_m: tuple[float, ...] = ()
    z_m: tuple[float, ...] = ()
    perturb_z_m: float = 0.0
    perturb_y_m: float = 0.0
    perturb_loops: int = 1
    #: a twist of the first torsional mode of the span at the start [deg] (needs [torsion])
    perturb_twist_deg: float = 0.0

    def describe(self) -> str:
        extra = ""
        if self.perturb_z_m or self.perturb_y_m:
            extra = f" + ({self.perturb_y_m:g}, {self.perturb_z_m:g}) m x sin({self.perturb_loops} pi s)"
        return self._describe() + extra

    def _describe(self) -> str:
        if self.kind == "equilibrium":
            return "static state under the mean wind"
        if self.kind == "factor":
            return f"{self.value:g} x static shape"
        if self.kind == "min_sag":
            return f"lowest point {self.value:g} m below the supports"
        return f"profile of {len(self.x_m)} points"


@dataclass(frozen=True)
class Numerics:
    """Scheme and resolution. Exactly one of dt_s, dt_star, cfl sets the time step; cfl is taken
    at the largest tension the initial energy allows (so the step is stable for the whole run)."""

    scheme: str = "upwind"
    cells_per_span: int = 100
    dt_s: float | None = None
    dt_star: float | None = None
    cfl: float | None = None


@dataclass(frozen=True)
class Output:
    """When the run ends and how often it hands out a frame (exactly one of every_steps, every_s)."""

    t_end_s: float | None = None
    t_end_star: float | None = None
    every_steps: int | None = None
    every_s: float | None = None


@dataclass(frozen=True)
class Section:
    """The conductor's cross-section (what the wind sees) and strength. conductor: name in the table
    (`solver.model.conductors`), "" if none; diameter_m and bare_mass_kg_per_m: bare values after the table
    and explicit keys (0: not given); ice: radial thickness [m] and density; rated_strength_N: 0 = unknown."""

    conductor: str = ""
    diameter_m: float = 0.0
    bare_mass_kg_per_m: float = 0.0
    ice_thickness_m: float = 0.0
    ice_density_kg_m3: float = 900.0
    rated_strength_N: float = 0.0

    @property
    def iced_diameter_m(self) -> float:
        return self.diameter_m + 2.0 * self.ice_thickness_m if self.diameter_m > 0 else 0.0


@dataclass(frozen=True)
class Wind:
    """A steady wind across the line (+y). aero: a coefficient set's name or a .toml path
    (`solver.model.aero`); alpha0_deg: the mean angle of attack on the (iced) section."""

    speed_m_s: float
    air_density_kg_m3: float = 1.225
    aero: str = "iced-crescent-illustrative"
    alpha0_deg: float = 0.0


@dataclass(frozen=True)
class Damping:
    """Structural (viscous) damping: either a ratio at a frequency, c = 4 pi m ratio frequency_hz,
    or the coefficient c per length directly [N s / m^2]; force -c (y_dot, z_dot) per length."""

    ratio: float | None = None
    frequency_hz: float | None = None
    coefficient_N_s_per_m2: float | None = None

    def coefficient(self, mass_kg_per_m: float) -> float:
        if self.coefficient_N_s_per_m2 is not None:
            return self.coefficient_N_s_per_m2
        return 4.0 * math.pi * mass_kg_per_m * self.ratio * self.frequency_hz


@dataclass(frozen=True)
class Conductor:
    """One conductor (a phase or an earth wire) of a line of several on the same towers ([[conductor]]):
    its name, where it hangs - attach_y_m across the line from the tower axis (downwind +), attach_z_m above
    the line's reference attachment level [m] -, the keys it gives for itself (`keys`, as written, for
    writing the scenario back) and `scenario`: the conductor alone, a one-conductor Scenario with those keys
    applied to the line's (its own statics, tension, ice, aerodynamics; the same spans, wind and numerics)."""

    name: str
    attach_y_m: float
    attach_z_m: float
    earth_wire: bool
    keys: tuple[tuple[str, Any], ...]
    scenario: Scenario


@dataclass(frozen=True)
class Spacer:
    """An interphase spacer ([[spacer]]): a link between conductors `a` and `b` (names) in span `span` (from 1) at
    `position_m` from the span's first tower, holding their distance there at its length at the start (a rigid
    link, `solver.run.spacers`)."""

    a: str
    b: str
    span: int
    position_m: float


@dataclass(frozen=True)
class IceShedding:
    """An ice shedding ([[ice_shedding]], `solver.scenario.shedding_list`): at t_s [s] the spans `spans` (from 1)
    of conductor `conductor` ("" on a line of one) lose `fraction` of their ice (docs/ice_shedding.md)."""

    conductor: str
    spans: tuple[int, ...]
    t_s: float
    fraction: float


@dataclass(frozen=True)
class Torsion:
    """The conductor's twist ([torsion], docs/torsion.md): torsional stiffness GJ [N m^2] and polar mass moment per
    length without ice [kg m] (of one subconductor of a bundle), the ice's centre of mass at ice_eccentricity_m from
    the axis at ice_angle_deg from the windward direction (-y), positive upward; the torsional damping ratio of the
    first torsional mode; Nigol's characteristic radius R_t [m] (None: half the iced diameter, 0 for a bundle); the
    twist modes per span (None: cells_per_span - 1)."""

    GJ_N_m2: float
    inertia_kg_m: float
    ice_eccentricity_m: float = 0.0
    ice_angle_deg: float = 0.0
    damping_ratio: float = 0.0
    characteristic_radius_m: float | None = None
    modes: int | None = None


@dataclass(frozen=True)
class Bundle:
    """[line] bundle: `subconductors` (2 .. 8) on a regular polygon of side `spacing_m` (docs/torsion.md section 4).
    The [line] conductor keys are one subconductor's; the bundle's mass, EA, drag and rated strength are n times."""

    subconductors: int
    spacing_m: float

    @property
    def radius_m(self) -> float:
        """r, the subconductors' distance from the bundle's axis: spacing / (2 sin(pi / n))."""
        return self.spacing_m / (2.0 * math.sin(math.pi / self.subconductors))


@dataclass(frozen=True)
class Pendulum:
    """A detuning pendulum ([[pendulum]]): mass_kg at arm_m below the axis, clamped at position_m from the first tower
    of span `span` (from 1, along the line) of conductor `conductor` ("" on a line of one)."""

    conductor: str
    span: int
    position_m: float
    mass_kg: float
    arm_m: float


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    line: LineParams
    initial: tuple[InitialShape, ...]
    numerics: Numerics = field(default_factory=Numerics)
    output: Output = field(default_factory=Output)
    source: str = ""
    section: Section = field(default_factory=Section)
    wind: Wind | None = None
    damping: Damping | None = None
    #: Tension sections after the first (`line`), each between two strain towers (docs/sections.md).
    more_sections: tuple[LineParams, ...] = ()
    #: Height of the attachment points above the ground [m] (`ATTACHMENT_HEIGHT_M` unless given).
    attachment_height_m: float = ATTACHMENT_HEIGHT_M
    #: Several conductors on the same towers ([[conductor]]); empty: the line's one conductor is the scenario.
    conductors: tuple[Conductor, ...] = ()
    #: Interphase spacers between conductors ([[spacer]]).
    spacers: tuple[Spacer, ...] = ()
    #: Ice sheddings ([[ice_shedding]]); on each conductor's own scenario its own, spans of the line.
    ice_shedding: tuple[IceShedding, ...] = ()
    #: The twist of the conductor ([torsion]); None: no twist (GJ -> infinity).
    torsion: Torsion | None = None
    #: A bundle of subconductors ([line] bundle); None: one conductor.
    bundle: Bundle | None = None
    #: Detuning pendulums ([[pendulum]]); on each conductor's own scenario its own.
    pendulums: tuple[Pendulum, ...] = ()

    @property
    def conductor_scenarios(self) -> tuple[Scenario, ...]:
        """Each conductor alone (a one-conductor scenario each); (self,) for a line of one conductor."""
        return tuple(c.scenario for c in self.conductors) or (self,)

    @property
    def sections(self) -> tuple[LineParams, ...]:
        """Every tension section of the line, in order along it."""
        return (self.line, *self.more_sections)

    @property
    def n_spans_total(self) -> int:
        return sum(p.n_spans for p in self.sections)

    def section_scenario(self, k: int) -> Scenario:
        """The scenario of tension section k alone (its spans' initial shapes, the same everything else)."""
        first = sum(p.n_spans for p in self.sections[:k])
        p = self.sections[k]
        own = (replace(e, spans=tuple(s - first for s in e.spans if 0 < s - first <= p.n_spans))
               for e in self.ice_shedding)  # fmt: skip
        hung = tuple(replace(q, span=q.span - first) for q in self.pendulums if 0 < q.span - first <= p.n_spans)
        return replace(self, line=p, more_sections=(), initial=self.initial[first : first + p.n_spans],
                       ice_shedding=tuple(e for e in own if e.spans), pendulums=hung)  # fmt: skip

    @property
    def forced(self) -> bool:
        """True when the run needs the 3-D state with sources (a [wind], [damping] or [torsion] table)."""
        return self.wind is not None or self.damping is not None or self.torsion is not None

    def with_overrides(self, **kw: Any) -> Scenario:
        """Copy with numerics/output fields replaced (None values are ignored). Setting one of the
        time-step keys clears the others, likewise for t_end and the output cadence."""
        num, out = {}, {}
        groups = {
            "dt": ("dt_s", "dt_star", "cfl"),
            "end": ("t_end_s", "t_end_star"),
            "every": ("every_steps", "every_s"),
        }
        for key, value in kw.items():
            if value is None:
                continue
            target = num if key in Numerics.__dataclass_fields__ else out
            if key not in Numerics.__dataclass_fields__ and key not in Output.__dataclass_fields__:
                raise TypeError(f"unknown override {key}")
            for group in groups.values():
                if key in group:
                    target.update({k: None for k in group})
            target[key] = value
        sc = replace(self, numerics=replace(self.numerics, **num), output=replace(self.output, **out))
        if sc.conductors:
            alone = tuple(replace(c, scenario=c.scenario.with_overrides(**kw)) for c in sc.conductors)
            sc = replace(sc, conductors=alone)
        _validate_numerics(sc.numerics)
        _validate_output(sc.output)
        return within_run(sc)  # a shorter run drops the sheddings after its end


def t_end_s(sc: Scenario) -> float:
    """The run's end time [s] (t_end_star through the line's statics)."""
    if sc.output.t_end_s is not None:
        return sc.output.t_end_s
    from solver.model.statics import solve_statics

    return solve_statics(sc.line).seconds(sc.output.t_end_star)


def own_sheddings(sc: Scenario, events: tuple[IceShedding, ...], name: str) -> Scenario:
    """sc with the sheddings of conductor `name` among `events`."""
    return replace(sc, ice_shedding=tuple(e for e in events if e.conductor == name))


def within_run(sc: Scenario) -> Scenario:
    """sc without the sheddings at or after its run's end (a run shortened by `Scenario.with_overrides`: they do
    not happen, and the scenario written back parses to the same)."""
    if not sc.ice_shedding:
        return sc
    t_end = t_end_s(sc)
    if all(e.t_s < t_end for e in sc.ice_shedding):
        return sc
    keep = tuple(e for e in sc.ice_shedding if e.t_s < t_end)
    alone = tuple(replace(c, scenario=own_sheddings(c.scenario, keep, c.name)) for c in sc.conductors)
    return replace(sc, ice_shedding=keep, conductors=alone)


def unknown_keys(table: dict, allowed, where: str) -> None:
    """One line naming the first key of `table` not in `allowed` (`where`: how the table is named to a user)."""
    for k in table:
        if k not in allowed:
            raise InputError(f"unknown key {k!r} in {where} (allowed: {', '.join(allowed)})")


def entry_conductor(e: dict, names: list[str], where: str) -> str:
    """An entry's `conductor` key ("" on a line of one): one of the line's [[conductor]] names, or one line saying
    what it must be."""
    name = e.get("conductor", "")
    if names and name not in names:
        raise InputError(f"{where}.conductor must name one of the conductors {', '.join(names)}, got {name!r}")
    if not names and "conductor" in e:
        raise InputError(f"{where}.conductor: the line has one conductor (no [[conductor]] entries): omit it")
    return name


def array_of_tables(entries: Any, key: str, each: str) -> list[dict]:
    """A document's [[key]] entries (a TOML array of tables), or one line saying what they must be."""
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise InputError(f"[[{key}]] must be one or more tables (one per {each})")
    return entries


def _one_of(values: dict[str, Any], section: str, required: bool) -> None:
    given = [k for k, v in values.items() if v is not None]
    if len(given) > 1:
        raise InputError(f"[{section}] takes only one of {', '.join(values)}, got {', '.join(given)}")
    if required and not given:
        raise InputError(f"[{section}] needs one of {', '.join(values)}")


def _validate_numerics(n: Numerics) -> None:
    # the scheme's name is checked against the registry where the run is built (`solver.schemes.get`)
    if not isinstance(n.scheme, str) or not n.scheme:
        raise InputError(f"scheme must be a scheme's name, got {n.scheme!r}")
    if isinstance(n.cells_per_span, bool) or not isinstance(n.cells_per_span, int):
        raise InputError(f"cells_per_span must be an integer >= 4, got {n.cells_per_span!r}")
    if n.cells_per_span < 4:
        raise InputError(f"cells_per_span must be an integer >= 4, got {n.cells_per_span}")
    for key in ("dt_s", "dt_star", "cfl"):
        value = getattr(n, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"{key} must be a finite number > 0, got {value!r}")
    _one_of({"dt_s": n.dt_s, "dt_star": n.dt_star, "cfl": n.cfl}, "numerics", required=True)


def _validate_output(o: Output) -> None:
    for key in ("t_end_s", "t_end_star", "every_s"):
        value = getattr(o, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"{key} must be a finite number > 0, got {value!r}")
    if o.every_steps is not None and o.every_steps < 1:
        raise InputError(f"every_steps must be an integer >= 1, got {o.every_steps!r}")
    _one_of({"t_end_s": o.t_end_s, "t_end_star": o.t_end_star}, "run", required=True)
    _one_of({"every_steps": o.every_steps, "every_s": o.every_s}, "run", required=False)
