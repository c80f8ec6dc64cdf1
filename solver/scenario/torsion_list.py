"""The twist of a conductor (issue 21, docs/torsion.md): [torsion], [line] bundle and [[pendulum]].

    [torsion]
    GJ_N_m2 = 159.0               # torsional stiffness (of one subconductor of a bundle); default: the conductor's
    inertia_kg_m = 2.0e-4         # polar mass moment per length without ice; default: the conductor's (typical)
    ice_eccentricity_m = 0.005    # the ice's centre of mass from the conductor's axis (needs ice)
    ice_angle_deg = 0.0           # its direction from the windward side (-y), positive upward
    damping_ratio = 0.01          # torsional damping ratio of the first torsional mode
    characteristic_radius_m = ... # Nigol's R_t; default half the iced diameter (0 for a bundle)
    modes = 39                    # twist modes per span; default cells_per_span - 1

    [line]
    bundle = { subconductors = 4, spacing_m = 0.45 }   # [line]'s conductor keys are one subconductor's

    [[pendulum]]                  # a detuning pendulum (needs [torsion])
    conductor = "A"               # a [[conductor]] name; omit on a line of one
    span = 1                      # span number along the line, from 1
    position_m = 160.0            # from the span's first tower, inside the span
    mass_kg = 10.0
    arm_m = 0.3                   # below the axis

A bundle's mass, EA, rated strength and (for the wind) diameter are n times the subconductor's; its tension_N is
one subconductor's times n too (the sag is the same), so the cable model of the bundle is the subconductor's in
scaled variables and only its twist differs (docs/torsion.md section 4).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from solver.errors import InputError
from solver.model.statics import LineParams
from solver.scenario.schema import (
    BUNDLE_KEYS,
    PENDULUM_KEYS,
    TORSION_KEYS,
    Bundle,
    Pendulum,
    Scenario,
    Torsion,
    array_of_tables,
    entry_conductor,
    unknown_keys,
)

#: Why a scenario with [torsion] and [[ice_shedding]] is refused.
NO_SHEDDING = "[[ice_shedding]] with [torsion] is not supported: the twist of a span that sheds is not modelled"
#: The most subconductors a bundle of the equivalent section takes (8-bundles exist on UHV lines).
MAX_SUBCONDUCTORS = 8


def _num(t: dict, key: str, where: str, lo: float | None = 0.0, strict: bool = True) -> float | None:
    """t[key] as a finite float (None if absent); above lo (strictly unless strict is False)."""
    if key not in t:
        return None
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{where}.{key} must be a finite number, got {v!r}")
    if lo is not None and (v <= lo if strict else v < lo):
        raise InputError(f"{where}.{key} must be {'>' if strict else '>='} {lo:g}, got {v!r}")
    return float(v)


def parse_bundle(line_t: dict) -> Bundle | None:
    """[line] bundle = { subconductors, spacing_m }, or None."""
    b = line_t.get("bundle")
    if b is None:
        return None
    if not isinstance(b, dict):
        raise InputError("line.bundle must be a table { subconductors = n, spacing_m = s }")
    unknown_keys(b, BUNDLE_KEYS, "line.bundle")
    n = b.get("subconductors")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_SUBCONDUCTORS:
        raise InputError(f"line.bundle.subconductors must be an integer 2..{MAX_SUBCONDUCTORS}, got {n!r}")
    s = _num(b, "spacing_m", "line.bundle")
    if s is None:
        raise InputError("line.bundle needs spacing_m (the distance of neighbouring subconductors, m)")
    if s > 2.0:
        raise InputError(f"line.bundle.spacing_m = {s:g} m: a bundle's subconductors are at most 2 m apart")
    return Bundle(n, s)


def bundle_sections(sections: tuple[LineParams, ...], bundle: Bundle | None) -> tuple[LineParams, ...]:
    """The sections of one subconductor as the bundle's: n times the mass and EA, the same sag."""
    if bundle is None:
        return sections
    n = bundle.subconductors
    return tuple(replace(p, m=p.m * n, EA=p.EA * n) for p in sections)


def parse_torsion(data: dict, sc: Scenario) -> Scenario:
    """sc with the document's [torsion] (None without one) and its bundle's checks; [[pendulum]] after."""
    t = data.get("torsion")
    if t is None:
        if any(sh.perturb_twist_deg for sh in sc.initial):
            raise InputError("initial.perturb_twist_deg needs a [torsion] table (the conductor's GJ and inertia)")
        if "pendulum" in data:
            raise InputError("[[pendulum]] needs a [torsion] table: a pendulum acts on the conductor's twist")
        return sc
    if not isinstance(t, dict):
        raise InputError("[torsion] must be a table")
    unknown_keys(t, TORSION_KEYS, "[torsion]")
    from solver.model import conductors

    typical = conductors.torsion_typical(sc.section.conductor) if sc.section.conductor else None
    GJ = _num(t, "GJ_N_m2", "torsion")
    inertia = _num(t, "inertia_kg_m", "torsion")
    if GJ is None or inertia is None:
        if typical is None:
            raise InputError("[torsion] needs GJ_N_m2 and inertia_kg_m (or a [line] conductor from the table)")
        GJ = float(typical[0]) if GJ is None else GJ
        inertia = float(typical[1]) if inertia is None else inertia
    e = _num(t, "ice_eccentricity_m", "torsion", strict=False) or 0.0
    beta = _num(t, "ice_angle_deg", "torsion", lo=None) or 0.0
    zeta = _num(t, "damping_ratio", "torsion", strict=False) or 0.0
    if zeta >= 1.0:
        raise InputError(f"torsion.damping_ratio must be in [0, 1), got {zeta:g}")
    Rt = _num(t, "characteristic_radius_m", "torsion", strict=False)
    modes = t.get("modes")
    cells = sc.numerics.cells_per_span
    if modes is not None and (isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes < cells):
        raise InputError(f"torsion.modes must be an integer 1..{cells - 1} (below cells_per_span), got {modes!r}")
    sec = sc.section
    if e > 0.0:
        if sec.ice_thickness_m <= 0.0:
            raise InputError("torsion.ice_eccentricity_m needs ice on the conductor ([line] ice_thickness_m > 0)")
        Rc, Ro = 0.5 * sec.diameter_m, 0.5 * sec.diameter_m + sec.ice_thickness_m
        e_max = sec.ice_thickness_m * (1.0 - Rc * Rc / (Ro * Ro))  # the shell offset by its whole thickness
        if e > e_max:
            raise InputError(
                f"torsion.ice_eccentricity_m = {e:g} m: ice {sec.ice_thickness_m:g} m thick on this conductor puts "
                f"its centre of mass at most {e_max:.4g} m from the axis"
            )
    if sec.diameter_m <= 0.0 and (Rt is None and sc.bundle is None):
        raise InputError("[torsion] needs the conductor diameter ([line] diameter_m or conductor) for R_t")
    return replace(sc, torsion=Torsion(GJ, inertia, e, beta, zeta, Rt, modes))


def parse_pendulums(data: dict, sc: Scenario) -> Scenario:
    """sc with the document's [[pendulum]] entries, on it and on each conductor's own scenario."""
    entries = data.get("pendulum")
    if entries is None:
        return sc
    entries = array_of_tables(entries, "pendulum", "pendulum")
    names = [c.name for c in sc.conductors]
    lengths = [float(x) for p in sc.sections for x in p.span_lengths_m]
    out: list[Pendulum] = []
    for i, e in enumerate(entries):
        where = f"pendulum[{i + 1}]"
        unknown_keys(e, PENDULUM_KEYS, where)
        name = entry_conductor(e, names, where)
        span = e.get("span")
        if isinstance(span, bool) or not isinstance(span, int) or not 1 <= span <= len(lengths):
            raise InputError(f"{where}.span must be a span number 1..{len(lengths)}, got {span!r}")
        x = _num(e, "position_m", where, lo=None)
        if x is None or not 0.0 < x < lengths[span - 1]:
            inside = f"0 < x < {lengths[span - 1]:g} m"
            raise InputError(f"{where}.position_m must lie inside span {span}: {inside}, got {x}")
        mass, arm = _num(e, "mass_kg", where), _num(e, "arm_m", where)
        if mass is None or arm is None:
            raise InputError(f"{where} needs mass_kg and arm_m (> 0)")
        if arm > 5.0:
            raise InputError(f"{where}.arm_m = {arm:g} m: a detuning pendulum's arm is well under 5 m")
        out.append(Pendulum(name, span, x, mass, arm))
    hung = tuple(out)
    own = tuple(replace(c, scenario=replace(c.scenario, pendulums=tuple(q for q in hung if q.conductor == c.name)))
                for c in sc.conductors)  # fmt: skip
    return replace(sc, pendulums=hung, conductors=own)


def torsion_tables(sc: Scenario) -> dict[str, Any]:
    """The document's [torsion] table, [line] bundle and [[pendulum]] tables that parse back to sc's."""
    out: dict[str, Any] = {}
    if sc.torsion is not None:
        t = sc.torsion
        out["torsion"] = {k: getattr(t, k) for k in TORSION_KEYS if getattr(t, k) is not None}
    if sc.bundle is not None:
        out["bundle"] = {"subconductors": sc.bundle.subconductors, "spacing_m": sc.bundle.spacing_m}
    if sc.pendulums:
        out["pendulum"] = [({"conductor": q.conductor} if q.conductor else {})
                           | {"span": q.span, "position_m": q.position_m, "mass_kg": q.mass_kg, "arm_m": q.arm_m}
                           for q in sc.pendulums]  # fmt: skip
    return out
