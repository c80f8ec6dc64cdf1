"""Scenarios: TOML files that describe a line, its initial shape, the numerics and the output.

A scenario is parsed into frozen dataclasses and validated; every problem is an InputError whose
one-line message names the key and what is allowed. The five thesis cases ship in
`solver/scenario/shipped/`; users pass their own file by path. See README.md for the format.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

from solver.errors import InputError
from solver.model.statics import MAX_SAG_RATIO, LineParams, sag_for_tension
from solver.scenario.conductor_list import parse_conductors, parse_spacers
from solver.scenario.schema import (
    ATTACHMENT_HEIGHT_M,
    DAMPING_KEYS,
    LINE_KEYS,
    PERTURB_KEYS,
    SECTION_KEYS,
    SHAPE_KEYS,
    SPAN_KEYS,
    WIND_KEYS,
    Damping,
    InitialShape,
    Numerics,
    Output,
    Scenario,
    Section,
    Wind,
    _validate_numerics,
    _validate_output,
    array_of_tables,
    unknown_keys,
)  # fmt: skip
from solver.scenario.shedding_list import parse_sheddings
from solver.scenario.torsion_list import NO_SHEDDING, bundle_sections, parse_bundle, parse_pendulums, parse_torsion

#: The strongest winds measured (gusts of ~110 m/s); a steady wind beyond this is not a storm but a typo.
MAX_WIND_M_S = 100.0
#: Static strain at the supports beyond which no conductor holds (aluminium and steel strands break at 1-5 %).
MAX_STATIC_STRAIN = 0.05
#: Below this static strain at the supports no conductor is meant (real ones: 1e-5 to 1e-3): EA or the mass
#: is off by orders of magnitude, and a release snaps with a tension of ~EA x the release's strain.
MIN_STATIC_STRAIN = 1e-7


def _table(data: dict, key: str, where: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise InputError(f"[{key}] in {where} must be a table")
    return value


def _unknown(table: dict, allowed, section: str) -> None:
    unknown_keys(table, allowed, f"[{section}]")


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


def _shape(table: dict, section: str, span: float) -> InitialShape:
    _unknown(table, (*SHAPE_KEYS, "profile_z_m", *PERTURB_KEYS), section)
    pz = _number(table, "perturb_z_m", section, positive=False) or 0.0
    py = _number(table, "perturb_y_m", section, positive=False) or 0.0
    loops = _integer(table, "perturb_loops", section, 1) or 1
    twist = _number(table, "perturb_twist_deg", section, positive=False) or 0.0
    if abs(twist) > 30.0:
        raise InputError(f"{section}.perturb_twist_deg = {twist:g}: the twist model is linear in the ice's offset "
                         "(docs/torsion.md); give at most 30 deg")  # fmt: skip
    shape = _base_shape(table, section, span)
    return replace(shape, perturb_z_m=pz, perturb_y_m=py, perturb_loops=loops, perturb_twist_deg=twist)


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
    top = ("name", "description", "line", "initial", "numerics", "run", "wind", "damping", "conductor", "spacer",
           "ice_shedding", "torsion", "pendulum")  # fmt: skip
    _unknown(data, top, "top level")
    line_t = _table(data, "line", where)
    _unknown(line_t, (*LINE_KEYS, *SECTION_KEYS, *SPAN_KEYS, "section", "attachment_height_m", "bundle"), "line")
    kwargs: dict[str, Any] = {}
    for key, attr in LINE_KEYS.items():
        if key in line_t:
            kwargs[attr] = line_t[key]
    section, kwargs = _section(line_t, kwargs)
    bundle = parse_bundle(line_t)
    sections = bundle_sections(_tension_sections(line_t, kwargs), bundle)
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
    _check_in_range(sections, shapes, section, bundle.subconductors if bundle else 1)
    height = _attachment_height(line_t, sections)
    desc = data.get("description", "")
    sc = Scenario(str(data.get("name", name)), str(desc), line, shapes, numerics, output, source)
    sc = replace(sc, section=section, wind=wind, damping=damping, more_sections=sections[1:])
    sc = parse_torsion(data, replace(sc, attachment_height_m=height, bundle=bundle))
    sc = replace(sc, conductors=parse_conductors(data, sc, parse_scenario))
    sc = parse_sheddings(data, replace(parse_pendulums(data, sc), spacers=parse_spacers(data, sc)))
    if sc.torsion is not None and sc.ice_shedding:
        raise InputError(NO_SHEDDING)
    return sc


def _attachment_height(line_t: dict, sections: tuple[LineParams, ...]) -> float:
    """[line] attachment_height_m: a finite height above the ground [m] that the cable at rest stays above."""
    h = _number(line_t, "attachment_height_m", "line")
    if h is None:
        return ATTACHMENT_HEIGHT_M
    if not h > 0.0:
        raise InputError(f"line.attachment_height_m must be a height > 0 in m, got {h:g}")
    sag = max(p.sag * (float(x) / p.span) ** 2 for p in sections for x in p.span_lengths_m)
    if sag >= h:
        raise InputError(
            f"line.attachment_height_m = {h:g} m: the cable at rest would reach the ground (its deepest sag is "
            f"{sag:.4g} m)"
        )
    return float(h)


def _check_in_range(
    sections: tuple[LineParams, ...], shapes: tuple[InitialShape, ...], section: Section, n_sub: int = 1
) -> None:
    """Inputs the reduced model cannot mean, each a one-line InputError with its limit: a release (or a
    perturbation) further than MAX_SAG_RATIO x span from the supports, a static strain at the supports
    beyond MAX_STATIC_STRAIN (the elastic catenary of each section's ruling span), a static tension at
    the clamps above the conductor's rated strength."""
    from solver.model.catenary import elastic_catenary

    n = 0
    for k, p in enumerate(sections):
        for span in p.span_lengths_m:
            sh, limit = shapes[n], MAX_SAG_RATIO * float(span)
            sag = p.sag * (float(span) / p.span) ** 2
            depth = {"factor": sh.value * sag, "min_sag": sh.value, "equilibrium": sag}.get(sh.kind)
            if depth is None:  # a profile
                depth = -min(sh.z_m) if max(sh.z_m) <= -min(sh.z_m) else -max(sh.z_m)
            where = f"initial (span {n + 1})"
            if abs(depth) > limit:
                side = "below" if depth > 0 else "above"
                raise InputError(
                    f"{where}: a release {abs(depth):g} m {side} the supports is outside the shallow-cable model "
                    f"(at most {MAX_SAG_RATIO:g} x span = {limit:g} m)"
                )
            for key in ("perturb_z_m", "perturb_y_m"):
                if abs(getattr(sh, key)) > limit:
                    raise InputError(
                        f"{where}: {key} = {getattr(sh, key):g} m is beyond {MAX_SAG_RATIO:g} x span = {limit:g} m"
                    )
            n += 1
        shortest = min(float(x) for x in p.span_lengths_m)
        if p.string_length > MAX_SAG_RATIO * shortest:
            raise InputError(
                f"line.string_length_m = {p.string_length:g} m is beyond {MAX_SAG_RATIO:g} x the shortest span "
                f"= {MAX_SAG_RATIO * shortest:g} m: a suspension string that long is outside the model"
            )
        cat = elastic_catenary(p.span, p.sag, p.EA, p.m * p.g)
        name = f"section {k + 1}" if len(sections) > 1 else "line"
        if cat.strain_max > MAX_STATIC_STRAIN:
            raise InputError(
                f"{name}: the static strain at the supports would be {100 * cat.strain_max:.3g} % (tension "
                f"{cat.support_tension_N:.6g} N on EA = {p.EA:g} N), beyond any conductor's breaking strain "
                f"({100 * MAX_STATIC_STRAIN:g} %): check EA_N, mass_kg_per_m and sag_m"
            )
        if cat.strain_max < MIN_STATIC_STRAIN:
            raise InputError(
                f"{name}: the static strain at the supports would be {cat.strain_max:.3g} (tension "
                f"{cat.support_tension_N:.6g} N on EA = {p.EA:g} N), below {MIN_STATIC_STRAIN:g}: no conductor is "
                f"that stiff for its weight (check EA_N, mass_kg_per_m and sag_m)"
            )
        rated = section.rated_strength_N * n_sub  # a bundle: its subconductors' together
        if rated > 0.0 and cat.support_tension_N > rated:
            raise InputError(
                f"{name}: the static tension at the clamps {cat.support_tension_N:.6g} N exceeds the conductor's "
                f"rated strength {rated:.6g} N: the line would break at rest (check sag_m)"
            )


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
    entries = array_of_tables(entries, "line.section", "tension section")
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
    if speed > MAX_WIND_M_S:
        raise InputError(f"wind.speed_m_s must be <= {MAX_WIND_M_S:g} m/s (beyond any recorded storm), got {speed:g}")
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
