"""Scenarios: TOML files that describe a line, its initial shape, the numerics and the output.

A scenario is parsed into frozen dataclasses and validated; every problem is an InputError whose
one-line message names the key and what is allowed. The five thesis cases ship in
`solver/scenario/shipped/`; users pass their own file by path. See README.md for the format.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from solver.errors import InputError
from solver.model.statics import LineParams, sag_for_tension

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
PERTURB_KEYS = ("perturb_z_m", "perturb_y_m", "perturb_loops")
#: [line] (or [[line.section]]) keys of a section of unequal spans and of a section strung to a tension.
SPAN_KEYS = ("spans_m", "tension_N")
SECTION_KEYS = ("conductor", "diameter_m", "ice_thickness_m", "ice_density_kg_m3", "rated_strength_N")
WIND_KEYS = ("speed_m_s", "air_density_kg_m3", "aero", "alpha0_deg")
DAMPING_KEYS = ("ratio", "frequency_hz", "coefficient_N_s_per_m2")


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
        return replace(self, line=p, more_sections=(), initial=self.initial[first : first + p.n_spans])

    @property
    def forced(self) -> bool:
        """True when the run needs the 3-D state with sources (a [wind] or [damping] table)."""
        return self.wind is not None or self.damping is not None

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
        _validate_numerics(sc.numerics)
        _validate_output(sc.output)
        return sc


def _table(data: dict, key: str, where: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise InputError(f"[{key}] in {where} must be a table")
    return value


def _unknown(table: dict, allowed, section: str) -> None:
    for k in table:
        if k not in allowed:
            raise InputError(f"unknown key {k!r} in [{section}] (allowed: {', '.join(allowed)})")


def _number(table: dict, key: str, section: str, positive: bool = True) -> float | None:
    if key not in table:
        return None
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{section}.{key} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or (positive and x <= 0.0):
        raise InputError(f"{section}.{key} must be a finite number > 0, got {value!r}")
    return x


def _integer(table: dict, key: str, section: str, minimum: int) -> int | None:
    if key not in table:
        return None
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"{section}.{key} must be an integer >= {minimum}, got {value!r}")
    return value


def _one_of(values: dict[str, Any], section: str, required: bool) -> None:
    given = [k for k, v in values.items() if v is not None]
    if len(given) > 1:
        raise InputError(f"[{section}] takes only one of {', '.join(values)}, got {', '.join(given)}")
    if required and not given:
        raise InputError(f"[{section}] needs one of {', '.join(values)}")


def _validate_numerics(n: Numerics) -> None:
    from solver import schemes  # late import: the registry imports the schemes

    schemes.get(n.scheme)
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


def _shape(table: dict, section: str, span: float) -> InitialShape:
    _unknown(table, (*SHAPE_KEYS, "profile_z_m", *PERTURB_KEYS), section)
    pz = _number(table, "perturb_z_m", section, positive=False) or 0.0
    py = _number(table, "perturb_y_m", section, positive=False) or 0.0
    loops = _integer(table, "perturb_loops", section, 1) or 1
    shape = _base_shape(table, section, span)
    return replace(shape, perturb_z_m=pz, perturb_y_m=py, perturb_loops=loops)


def _base_shape(table: dict, section: str, span: float) -> InitialShape:
    given = [k for k in SHAPE_KEYS if k in table]
    if not given and ("profile_z_m" not in table):
        return InitialShape("equilibrium")
    if len(given) != 1:
        raise InputError(f"[{section}] needs exactly one of factor, min_sag_m, profile_x_m")
    key = given[0]
    if key == "factor":
        value = _number(table, "factor", section, positive=False)
        return InitialShape("factor", value)
    if key == "min_sag_m":
        value = _number(table, "min_sag_m", section, positive=False)
        if value < 0:
            raise InputError(f"{section}.min_sag_m must be >= 0 (metres below the supports), got {value}")
        return InitialShape("min_sag", value)
    xs, zs = table.get("profile_x_m"), table.get("profile_z_m")
    if not isinstance(xs, list) or not isinstance(zs, list) or len(xs) != len(zs) or len(xs) < 3:
        raise InputError(f"{section}: profile_x_m and profile_z_m must be lists of equal length >= 3")
    try:
        x = tuple(float(v) for v in xs)
        z = tuple(float(v) for v in zs)
    except (TypeError, ValueError):
        raise InputError(f"{section}: profile_x_m and profile_z_m must hold numbers") from None
    if not all(math.isfinite(v) for v in x + z):
        raise InputError(f"{section}: profile values must be finite")
    if any(b <= a for a, b in zip(x[:-1], x[1:], strict=True)):
        raise InputError(f"{section}.profile_x_m must increase strictly")
    if abs(x[0]) > 1e-9 or abs(x[-1] - span) > 1e-6 * span:
        raise InputError(f"{section}.profile_x_m must run from 0 to the span {span:g} m, got {x[0]:g}..{x[-1]:g}")
    if abs(z[0]) > 1e-9 or abs(z[-1]) > 1e-9:
        raise InputError(f"{section}.profile_z_m must start and end at 0 m (the supports), got {z[0]:g}, {z[-1]:g}")
    return InitialShape("profile", 1.0, x, z)


def parse_scenario(data: dict, name: str, source: str = "") -> Scenario:
    """Validate a parsed TOML document and build a Scenario."""
    where = source or name
    _unknown(data, ("name", "description", "line", "initial", "numerics", "run", "wind", "damping"), "top level")
    line_t = _table(data, "line", where)
    _unknown(line_t, (*LINE_KEYS, *SECTION_KEYS, *SPAN_KEYS, "section"), "line")
    kwargs: dict[str, Any] = {}
    for key, attr in LINE_KEYS.items():
        if key in line_t:
            kwargs[attr] = line_t[key]
    section, kwargs = _section(line_t, kwargs)
    sections = _tension_sections(line_t, kwargs)
    line = sections[0]
    n_total = sum(p.n_spans for p in sections)
    span_lengths = [float(x) for p in sections for x in p.span_lengths_m]
    wind = _wind(data["wind"]) if "wind" in data else None
    damping = _damping(data["damping"]) if "damping" in data else None
    if wind is not None and section.diameter_m <= 0.0:
        raise InputError("[wind] needs the conductor diameter: give [line] diameter_m or conductor")

    init_t = _table(data, "initial", where)
    spans = init_t.get("span")
    if spans is not None:
        if set(init_t) != {"span"}:
            raise InputError("[initial] takes either one shape for all spans or [[initial.span]] entries, not both")
        if not isinstance(spans, list) or len(spans) != n_total:
            got = len(spans) if isinstance(spans, list) else spans
            raise InputError(f"[[initial.span]] must have one entry per span ({n_total}), got {got}")
        shapes = tuple(_shape(t, f"initial.span[{i + 1}]", span_lengths[i]) for i, t in enumerate(spans))
    else:
        table = init_t or ({} if wind is not None else {"factor": 1.0})
        if "profile_x_m" in table and len(set(span_lengths)) > 1:
            raise InputError("[initial] profile_x_m needs spans of one length; give [[initial.span]] per span")
        shape = _shape(table, "initial", span_lengths[0])
        shapes = (shape,) * n_total

    num_t = _table(data, "numerics", where)
    _unknown(num_t, ("scheme", "cells_per_span", "dt_s", "dt_star", "cfl"), "numerics")
    scheme = num_t.get("scheme", "upwind")
    if not isinstance(scheme, str):
        raise InputError(f"numerics.scheme must be a string, got {scheme!r}")
    cells = _integer(num_t, "cells_per_span", "numerics", 4)
    numerics = Numerics(
        scheme=scheme,
        cells_per_span=100 if cells is None else cells,
        dt_s=_number(num_t, "dt_s", "numerics"),
        dt_star=_number(num_t, "dt_star", "numerics"),
        cfl=_number(num_t, "cfl", "numerics"),
    )
    if numerics.dt_s is None and numerics.dt_star is None and numerics.cfl is None:
        numerics = replace(numerics, cfl=0.9)
    _validate_numerics(numerics)

    run_t = _table(data, "run", where)
    _unknown(run_t, ("t_end_s", "t_end_star", "every_steps", "every_s"), "run")
    output = Output(
        t_end_s=_number(run_t, "t_end_s", "run"),
        t_end_star=_number(run_t, "t_end_star", "run"),
        every_steps=_integer(run_t, "every_steps", "run", 1),
        every_s=_number(run_t, "every_s", "run"),
    )
    _validate_output(output)
    desc = data.get("description", "")
    sc = Scenario(str(data.get("name", name)), str(desc), line, shapes, numerics, output, source)
    return replace(sc, section=section, wind=wind, damping=damping, more_sections=sections[1:])


def _span_list(t: dict, where: str) -> tuple[float, ...] | None:
    spans = t.get("spans_m")
    if spans is None:
        return None
    if "span_m" in t or "n_spans" in t:
        raise InputError(f"[{where}] takes spans_m or span_m with n_spans, not both")
    numbers = isinstance(spans, list) and all(isinstance(x, int | float) and not isinstance(x, bool) for x in spans)
    ok = numbers and len(spans) > 0
    if not ok or not all(math.isfinite(x) and x > 0 for x in spans):
        raise InputError(f"{where}.spans_m must be a non-empty list of span lengths > 0 in m, got {spans!r}")
    return tuple(float(x) for x in spans)


def _one_section(t: dict, kwargs: dict[str, Any], where: str) -> LineParams:
    """LineParams of one tension section from its keys (spans_m or span_m + n_spans; sag_m or
    tension_N) and the line's common ones."""
    kw = dict(kwargs)
    spans = _span_list(t, where)
    if spans is not None:
        kw["spans_m"], kw["n_spans"] = spans, len(spans)
    H = _number(t, "tension_N", where)
    if H is not None:
        if "sag_m" in t:
            raise InputError(f"[{where}] takes only one of sag_m, tension_N, got both")
        provisional = LineParams(**{**kw, "sag": 0.01 * (kw.get("span") or LineParams.span)})
        kw["sag"] = sag_for_tension(provisional, H)
    return LineParams(**kw)


def _tension_sections(line_t: dict, kwargs: dict[str, Any]) -> tuple[LineParams, ...]:
    """[line] alone (one section) or its [[line.section]] entries, which share the other [line] keys."""
    entries = line_t.get("section")
    if entries is None:
        return (_one_section(line_t, kwargs, "line"),)
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise InputError("[[line.section]] must be one or more tables (one per tension section)")
    own = [k for k in (*SPAN_KEYS, "span_m", "sag_m", "n_spans") if k in line_t]
    if own:
        raise InputError(f"[line] with [[line.section]] entries gives {', '.join(own)} per section, not in [line]")
    common = {k: v for k, v in kwargs.items() if k not in ("span", "sag", "n_spans")}
    out = []
    for i, e in enumerate(entries):
        where = f"line.section[{i + 1}]"
        _unknown(e, ("spans_m", "span_m", "n_spans", "sag_m", "tension_N"), where)
        kw = dict(common)
        for key, attr in (("span_m", "span"), ("sag_m", "sag"), ("n_spans", "n_spans")):
            if key in e:
                kw[attr] = e[key]
        if "sag_m" not in e and "tension_N" not in e:
            raise InputError(f"[{where}] needs sag_m or tension_N")
        if "spans_m" not in e and "span_m" not in e:
            raise InputError(f"[{where}] needs spans_m, or span_m with n_spans")
        out.append(_one_section(e, kw, where))
    return tuple(out)


def _section(line_t: dict, kwargs: dict[str, Any]) -> tuple[Section, dict[str, Any]]:
    """Fill m and EA from [line] conductor (explicit keys win) and apply the ice."""
    from solver.model import conductors

    name = line_t.get("conductor", "")
    if not isinstance(name, str):
        raise InputError(f"line.conductor must be a string, got {name!r}")
    d = _number(line_t, "diameter_m", "line")
    rated = _number(line_t, "rated_strength_N", "line")
    ice = _number(line_t, "ice_thickness_m", "line", positive=False) or 0.0
    if ice < 0.0:
        raise InputError(f"line.ice_thickness_m must be >= 0, got {ice!r}")
    rho_ice = _number(line_t, "ice_density_kg_m3", "line") or conductors.GLAZE_ICE_DENSITY
    if name:
        c = conductors.get(name)
        kwargs.setdefault("m", c.mass_kg_per_m)
        kwargs.setdefault("EA", c.EA_N)
        d = c.diameter_m if d is None else d
        rated = c.rated_strength_N if rated is None else rated
    if ice > 0.0 and d is None:
        raise InputError("line.ice_thickness_m needs the bare diameter: give [line] diameter_m or conductor")
    bare_m = kwargs.get("m", LineParams.m)
    if ice > 0.0:
        if isinstance(bare_m, bool) or not isinstance(bare_m, int | float):
            raise InputError(f"line.mass_kg_per_m must be a number, got {bare_m!r}")
        kwargs["m"] = conductors.iced(d, float(bare_m), ice, rho_ice)[1]
    sec = Section(name.lower(), d or 0.0, bare_m, ice, rho_ice, rated or 0.0)
    return sec, kwargs


def _wind(t: Any) -> Wind:
    if not isinstance(t, dict):
        raise InputError("[wind] must be a table")
    _unknown(t, WIND_KEYS, "wind")
    if "speed_m_s" not in t:
        raise InputError("[wind] needs speed_m_s (m/s, >= 0)")
    speed = _number(t, "speed_m_s", "wind", positive=False)
    if speed < 0.0:
        raise InputError(f"wind.speed_m_s must be >= 0 (the wind blows along +y), got {speed!r}")
    aero = t.get("aero", Wind.aero)
    if not isinstance(aero, str) or not aero:
        raise InputError(f"wind.aero must be the name of a coefficient set or a .toml path, got {aero!r}")
    from solver.model.aero import load_aero

    load_aero(aero)  # fail at parse time, with the set's own message
    rho = _number(t, "air_density_kg_m3", "wind")
    alpha0 = _number(t, "alpha0_deg", "wind", positive=False)
    return Wind(speed, Wind.air_density_kg_m3 if rho is None else rho, aero, 0.0 if alpha0 is None else alpha0)


def _damping(t: Any) -> Damping:
    if not isinstance(t, dict):
        raise InputError("[damping] must be a table")
    _unknown(t, DAMPING_KEYS, "damping")
    ratio = _number(t, "ratio", "damping", positive=False)
    freq = _number(t, "frequency_hz", "damping")
    coef = _number(t, "coefficient_N_s_per_m2", "damping", positive=False)
    if coef is not None:
        if ratio is not None or freq is not None:
            raise InputError("[damping] takes either ratio and frequency_hz or coefficient_N_s_per_m2, not both")
        if coef < 0.0:
            raise InputError(f"damping.coefficient_N_s_per_m2 must be >= 0, got {coef!r}")
        return Damping(coefficient_N_s_per_m2=coef)
    if ratio is None or freq is None:
        raise InputError("[damping] needs ratio and frequency_hz (or coefficient_N_s_per_m2)")
    if not 0.0 <= ratio < 1.0:
        raise InputError(f"damping.ratio must be in [0, 1), got {ratio!r}")
    return Damping(ratio=ratio, frequency_hz=freq)


def shipped_names() -> list[str]:
    """Names of the scenarios that ship with the package."""
    folder = resources.files("solver.scenario") / "shipped"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name or a user's TOML file by path."""
    text_name = str(name_or_path)
    path = Path(text_name)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise InputError(f"scenario file {text_name} does not exist")
        raw = path.read_bytes()
        source, name = str(path), path.stem
    elif text_name in shipped_names():
        raw = (resources.files("solver.scenario") / "shipped" / f"{text_name}.toml").read_bytes()
        source, name = f"shipped:{text_name}", text_name
    else:
        raise InputError(f"unknown scenario {text_name!r}: give a .toml path or one of {', '.join(shipped_names())}")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"scenario {source} is not valid TOML: {exc}") from None
    return parse_scenario(data, name, source)


# -- writing a scenario back (recordings store the scenario they ran, enough to re-run it) -------


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The TOML document (as a dict) that `parse_scenario` turns back into an equal Scenario."""
    line = {key: getattr(sc.line, attr) for key, attr in LINE_KEYS.items()}
    own = ("span_m", "sag_m", "n_spans")

    def section_keys(p: LineParams) -> dict[str, Any]:
        if p.spans_m:
            return {"spans_m": list(p.spans_m), "sag_m": p.sag}
        return {"span_m": p.span, "sag_m": p.sag, "n_spans": p.n_spans}

    if sc.more_sections:
        line = {k: v for k, v in line.items() if k not in own}
        line["section"] = [section_keys(p) for p in sc.sections]
    elif sc.line.spans_m:
        line = {k: v for k, v in line.items() if k not in own} | section_keys(sc.line)

    sec = sc.section
    if sec.conductor:
        line["conductor"] = sec.conductor
    if sec.diameter_m > 0.0:
        line["diameter_m"] = sec.diameter_m
    if sec.ice_thickness_m > 0.0:
        line["mass_kg_per_m"] = sec.bare_mass_kg_per_m
        line["ice_thickness_m"] = sec.ice_thickness_m
        line["ice_density_kg_m3"] = sec.ice_density_kg_m3
    if sec.rated_strength_N > 0.0:
        line["rated_strength_N"] = sec.rated_strength_N

    def shape(s: InitialShape) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if s.kind == "factor":
            out = {"factor": s.value}
        elif s.kind == "min_sag":
            out = {"min_sag_m": s.value}
        elif s.kind == "profile":
            out = {"profile_x_m": list(s.x_m), "profile_z_m": list(s.z_m)}
        for key in PERTURB_KEYS:
            if getattr(s, key) != InitialShape.__dataclass_fields__[key].default:
                out[key] = getattr(s, key)
        return out

    if all(s == sc.initial[0] for s in sc.initial):
        initial: dict[str, Any] = shape(sc.initial[0])
    else:
        initial = {"span": [shape(s) for s in sc.initial]}
    num = {"scheme": sc.numerics.scheme, "cells_per_span": sc.numerics.cells_per_span}
    num.update({k: v for k in ("dt_s", "dt_star", "cfl") if (v := getattr(sc.numerics, k)) is not None})
    run = {k: v for k, v in vars(sc.output).items() if v is not None}
    doc = {"name": sc.name, "description": sc.description, "line": line, "initial": initial}
    doc |= {"numerics": num, "run": run}
    if sc.wind is not None:
        doc["wind"] = dict(vars(sc.wind))
    if sc.damping is not None:
        doc["damping"] = {k: v for k, v in vars(sc.damping).items() if v is not None}
    return doc


def _toml_value(v: Any) -> str:
    import json

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest repr: reads back to the same double
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_to_toml(sc: Scenario) -> str:
    """TOML text of a scenario; `gallop run` on this text reproduces the run bit for bit."""
    d = scenario_to_dict(sc)
    out = [f"name = {_toml_value(d['name'])}", f"description = {_toml_value(d['description'])}", ""]

    def table(header: str, t: dict[str, Any]) -> None:
        out.append(header)
        out.extend(f"{k} = {_toml_value(v)}" for k, v in t.items())
        out.append("")

    table("[line]", {k: v for k, v in d["line"].items() if k != "section"})
    for sec in d["line"].get("section", ()):
        table("[[line.section]]", sec)
    if "span" in d["initial"]:
        for s in d["initial"]["span"]:
            table("[[initial.span]]", s)
    else:
        table("[initial]", d["initial"])
    table("[numerics]", d["numerics"])
    table("[run]", d["run"])
    for key in ("wind", "damping"):
        if key in d:
            table(f"[{key}]", d[key])
    return "\n".join(out)
