"""A small table of common conductors (issue 6, item 6), `solver/model/data/conductors.toml`.

A scenario selects one with `[line] conductor = "drake"`; its diameter, mass per length, EA and
rated tensile strength fill the line's values, and any of them given explicitly in [line] wins.
Radial ice of thickness t on a conductor of diameter d (`[line] ice_thickness_m`) gives the iced
diameter d + 2 t and adds the mass rho_ice pi t (d + t) per length (glaze ice, rho_ice = 900 kg/m^3
unless `ice_density_kg_m3` says otherwise); the ice adds no stiffness.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from solver.errors import InputError

#: Density of glaze ice [kg/m^3] (the value used by IEC 60826 for glaze).
GLAZE_ICE_DENSITY = 900.0


@dataclass(frozen=True)
class Conductor:
    name: str
    description: str
    diameter_m: float
    mass_kg_per_m: float
    EA_N: float
    rated_strength_N: float
    #: typical torsional stiffness [N m^2] and polar mass moment per length [kg m] (the table's header says how)
    GJ_N_m2: float = 0.0
    inertia_kg_m: float = 0.0


@cache
def table() -> dict[str, Conductor]:
    raw = tomllib.loads((resources.files("solver.model") / "data" / "conductors.toml").read_text("utf-8"))
    return {
        name: Conductor(name, t["description"], t["diameter_m"], t["mass_kg_per_m"], t["EA_N"], t["rated_strength_N"],
                        t.get("GJ_N_m2", 0.0), t.get("inertia_kg_m", 0.0))  # fmt: skip
        for name, t in raw.items()
    }


def get(name: str) -> Conductor:
    try:
        return table()[name.lower()]
    except KeyError:
        raise InputError(f"unknown conductor {name!r}: one of {', '.join(sorted(table()))}") from None


def torsion_typical(name: str) -> tuple[float, float] | None:
    """(GJ [N m^2], I [kg m]) typical of the table's conductor `name` (bare), or None where the table has none."""
    c = get(name)
    return (c.GJ_N_m2, c.inertia_kg_m) if c.GJ_N_m2 > 0.0 and c.inertia_kg_m > 0.0 else None


def iced(diameter_m: float, mass_kg_per_m: float, thickness_m: float, density: float = GLAZE_ICE_DENSITY):
    """(diameter, mass per length) of a conductor under radial ice of the given thickness."""
    d = diameter_m + 2.0 * thickness_m
    return d, mass_kg_per_m + density * math.pi * thickness_m * (diameter_m + thickness_m)
