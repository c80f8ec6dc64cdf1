"""[[conductor]] entries: several conductors (phases, earth wires) on the same towers.

Each entry names a conductor, says where it hangs on the towers and may give its own values of the
conductor keys of [line] (`CONDUCTOR_LINE_KEYS`), of [wind] (`aero`, `alpha0_deg`) and of the initial
perturbation (`perturb_z_m`, `perturb_y_m`, `perturb_loops`). The conductor alone is the scenario with its
keys applied to the document's, parsed by `parse_scenario` itself, so every check of a line holds for every
conductor and an error names the conductor it is about.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable
from typing import Any

from solver.errors import InputError
from solver.scenario.schema import (
    ATTACHMENT_HEIGHT_M,
    CONDUCTOR_KEYS,
    CONDUCTOR_LINE_KEYS,
    CONDUCTOR_WIND_KEYS,
    MAX_CONDUCTORS,
    PERTURB_KEYS,
    SPACER_KEYS,
    Conductor,
    Scenario,
    Spacer,
    array_of_tables,
    unknown_keys,
)

#: A conductor's name goes into column names (clearance_<A>_<B>_m): letters, digits and hyphens.
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9-]{0,15}$")
#: Keys of [line] that a conductor from the table (`conductor = ...`) takes from the table, not from [line].
_FROM_TABLE = ("mass_kg_per_m", "EA_N", "diameter_m", "rated_strength_N")


def _coordinate(e: dict, key: str, where: str) -> float:
    value = e.get(key, 0.0)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where}.{key} must be a finite number in m, got {value!r}")
    return float(value)


def conductor_document(data: dict, e: dict, z: float) -> dict:
    """The TOML document of one conductor alone: the line's with the entry's keys in place of its own."""
    doc = copy.deepcopy({k: v for k, v in data.items() if k not in ("conductor", "spacer", "ice_shedding", "pendulum")})
    line = doc.setdefault("line", {})
    if not isinstance(line, dict):
        raise InputError("[line] must be a table")
    own = {k: e[k] for k in CONDUCTOR_LINE_KEYS if k in e}
    if "conductor" in own:  # a conductor of the table: its data, not the line's explicit ones
        for k in _FROM_TABLE:
            line.pop(k, None)
    if "sag_m" in own or "tension_N" in own:
        targets = line["section"] if isinstance(line.get("section"), list) else [line]
        for t in targets:
            if isinstance(t, dict):
                t.pop("sag_m", None)
                t.pop("tension_N", None)
                t.update({k: own[k] for k in ("sag_m", "tension_N") if k in own})
        own = {k: v for k, v in own.items() if k not in ("sag_m", "tension_N")}
    line.update(own)
    height = line.get("attachment_height_m", ATTACHMENT_HEIGHT_M)
    if isinstance(height, int | float) and not isinstance(height, bool) and ("attachment_height_m" in line or z):
        line["attachment_height_m"] = float(height) + z
    wind = {k: e[k] for k in CONDUCTOR_WIND_KEYS if k in e}
    if wind:
        if not isinstance(doc.get("wind"), dict):
            raise InputError(f"{', '.join(wind)} of a conductor needs a [wind] table")
        doc["wind"].update(wind)
    perturb = {k: e[k] for k in PERTURB_KEYS if k in e}
    if perturb:
        init = doc.setdefault("initial", {})
        spans = init.get("span") if isinstance(init, dict) else None
        for t in spans if isinstance(spans, list) else [init]:
            if isinstance(t, dict):
                t.update(perturb)
    return doc


def parse_conductors(data: dict, base: Scenario, parse: Callable[[dict, str, str], Scenario]) -> tuple[Conductor, ...]:
    """The [[conductor]] entries of a document whose line (without them) is `base`; () when there are none."""
    entries = data.get("conductor")
    if entries is None:
        return ()
    entries = array_of_tables(entries, "conductor", "phase or earth wire")
    if len(entries) > MAX_CONDUCTORS:
        raise InputError(f"[[conductor]]: at most {MAX_CONDUCTORS} conductors on one line, got {len(entries)}")
    allowed = (*CONDUCTOR_KEYS, *CONDUCTOR_LINE_KEYS, *CONDUCTOR_WIND_KEYS, *PERTURB_KEYS)
    out: list[Conductor] = []
    for i, e in enumerate(entries):
        where = f"conductor[{i + 1}]"
        unknown_keys(e, allowed, f"[[conductor]] {i + 1}")
        name = e.get("name")
        if not isinstance(name, str) or not NAME.match(name):
            raise InputError(f"{where}.name must be 1-16 letters, digits or hyphens (for CSV columns), got {name!r}")
        if any(c.name == name for c in out):
            raise InputError(f"[[conductor]]: two conductors are named {name!r}")
        y, z = _coordinate(e, "attach_y_m", where), _coordinate(e, "attach_z_m", where)
        if base.attachment_height_m + z <= 0.0:
            raise InputError(
                f"conductor {name}: attach_z_m = {z:g} m puts its attachments at or below the ground "
                f"({base.attachment_height_m:g} m below the reference level)"
            )
        for c in out:
            if c.attach_y_m == y and c.attach_z_m == z:
                raise InputError(f"conductors {c.name} and {name} are attached at the same point ({y:g}, {z:g}) m")
        earth = e.get("earth_wire", False)
        if not isinstance(earth, bool):
            raise InputError(f"{where}.earth_wire must be true or false, got {earth!r}")
        try:
            alone = parse(conductor_document(data, e, z), base.name, base.source)
        except InputError as exc:
            raise InputError(f"conductor {name}: {exc}") from None
        keys = tuple((k, e[k]) for k in allowed if k in e and k not in CONDUCTOR_KEYS)
        out.append(Conductor(name, y, z, earth, keys, alone))
    return tuple(out)


def conductor_tables(sc: Scenario) -> list[dict[str, Any]]:
    """The [[conductor]] tables that `parse_conductors` turns back into `sc.conductors`."""
    out = []
    for c in sc.conductors:
        t: dict[str, Any] = {"name": c.name, "attach_y_m": c.attach_y_m, "attach_z_m": c.attach_z_m}
        if c.earth_wire:
            t["earth_wire"] = True
        out.append(t | dict(c.keys))
    return out


def parse_spacers(data: dict, sc: Scenario) -> tuple[Spacer, ...]:
    """The [[spacer]] entries of a document whose conductors are `sc.conductors`; () when there are none."""
    entries = data.get("spacer")
    if entries is None:
        return ()
    entries = array_of_tables(entries, "spacer", "interphase spacer")
    names = [c.name for c in sc.conductors]
    if len(names) < 2:
        raise InputError("[[spacer]] joins two conductors: give the line's [[conductor]] entries")
    spans = [float(x) for p in sc.sections for x in p.span_lengths_m]
    out = []
    for i, e in enumerate(entries):
        where = f"spacer[{i + 1}]"
        unknown_keys(e, SPACER_KEYS, f"[[spacer]] {i + 1}")
        pair = e.get("between")
        if not (isinstance(pair, list) and len(pair) == 2 and all(x in names for x in pair) and pair[0] != pair[1]):
            raise InputError(f"{where}.between must name two different conductors of {', '.join(names)}, got {pair!r}")
        span = e.get("span")
        if isinstance(span, bool) or not isinstance(span, int) or not 1 <= span <= len(spans):
            raise InputError(f"{where}.span must be a span number 1..{len(spans)}, got {span!r}")
        x = e.get("position_m")
        length = spans[span - 1]
        if isinstance(x, bool) or not isinstance(x, int | float) or not 0.0 < x < length:
            raise InputError(f"{where}.position_m must be inside span {span} (0 < x < {length:g} m), got {x!r}")
        out.append(Spacer(pair[0], pair[1], span, float(x)))
    return tuple(out)


def spacer_tables(sc: Scenario) -> list[dict[str, Any]]:
    """The [[spacer]] tables that `parse_spacers` turns back into `sc.spacers`."""
    out = []
    for s in sc.spacers:
        out.append({"between": [s.a, s.b], "span": s.span, "position_m": s.position_m})
    return out
