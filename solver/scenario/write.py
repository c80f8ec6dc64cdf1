"""Writing a scenario back to TOML: recordings store the scenario they ran, enough to re-run it bit for bit."""

from __future__ import annotations

from typing import Any

from solver.model.statics import LineParams
from solver.scenario.conductor_list import conductor_tables, spacer_tables
from solver.scenario.schema import ATTACHMENT_HEIGHT_M, LINE_KEYS, PERTURB_KEYS, InitialShape, Scenario
from solver.scenario.shedding_list import shedding_tables
from solver.scenario.torsion_list import torsion_tables


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The TOML document (as a dict) that `parse_scenario` turns back into an equal Scenario."""
    line = {key: getattr(sc.line, attr) for key, attr in LINE_KEYS.items()}
    extra = torsion_tables(sc)
    if sc.bundle is not None:  # [line]'s keys are one subconductor's
        n = sc.bundle.subconductors
        line["mass_kg_per_m"], line["EA_N"] = sc.line.m / n, sc.line.EA / n
        line["bundle"] = extra.pop("bundle")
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

    if sc.attachment_height_m != ATTACHMENT_HEIGHT_M:
        line["attachment_height_m"] = sc.attachment_height_m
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
    doc |= extra  # [torsion], [[pendulum]]
    if sc.conductors:
        doc["conductor"] = conductor_tables(sc)
    if sc.spacers:
        doc["spacer"] = spacer_tables(sc)
    if sc.ice_shedding:
        doc["ice_shedding"] = shedding_tables(sc)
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

    table("[line]", {k: v for k, v in d["line"].items() if k not in ("section", "bundle")})
    if "bundle" in d["line"]:
        keys = ", ".join(f"{k} = {_toml_value(v)}" for k, v in d["line"]["bundle"].items())
        out.insert(-1, "bundle = { " + keys + " }")
    for sec in d["line"].get("section", ()):
        table("[[line.section]]", sec)
    if "span" in d["initial"]:
        for s in d["initial"]["span"]:
            table("[[initial.span]]", s)
    else:
        table("[initial]", d["initial"])
    table("[numerics]", d["numerics"])
    table("[run]", d["run"])
    for key in ("wind", "damping", "torsion"):
        if key in d:
            table(f"[{key}]", d[key])
    for t in d.get("conductor", ()):
        table("[[conductor]]", t)
    for t in d.get("spacer", ()):
        table("[[spacer]]", t)
    for t in d.get("ice_shedding", ()):
        table("[[ice_shedding]]", t)
    for t in d.get("pendulum", ()):
        table("[[pendulum]]", t)
    return "\n".join(out)
