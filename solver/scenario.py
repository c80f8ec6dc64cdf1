"""Scenarios: TOML files that describe a line, its initial shape, the numerics and the output.

A scenario is parsed into frozen dataclasses and validated; every problem is an InputError whose
one-line message names the key and what is allowed. The five thesis cases ship in
`solver/scenarios/`; users pass their own file by path. See README.md for the format.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import InputError
from .line import LineParams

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


@dataclass(frozen=True)
class InitialShape:
    """Initial shape of one span, at rest.

    kind "factor": Y*(s) = value * Y0*(s) (the static parabola scaled);
    kind "min_sag": the static shape scaled so its lowest point is `value` metres below the
    supports (the thesis's "minimum at X m"), i.e. factor = value / D;
    kind "profile": z [m] (negative down) given at distances x [m] from the span's first tower,
    interpolated by a cubic spline; it must start and end at 0 m.
    """

    kind: str
    value: float = 1.0
    x_m: tuple[float, ...] = ()
    z_m: tuple[float, ...] = ()

    def describe(self) -> str:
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
class Scenario:
    name: str
    description: str
    line: LineParams
    initial: tuple[InitialShape, ...]
    numerics: Numerics = field(default_factory=Numerics)
    output: Output = field(default_factory=Output)
    source: str = ""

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
    from . import schemes  # late import: the registry imports the schemes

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
    _unknown(table, (*SHAPE_KEYS, "profile_z_m"), section)
    given = [k for k in SHAPE_KEYS if k in table]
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
    _unknown(data, ("name", "description", "line", "initial", "numerics", "run"), "top level")
    line_t = _table(data, "line", where)
    _unknown(line_t, tuple(LINE_KEYS), "line")
    kwargs: dict[str, Any] = {}
    for key, attr in LINE_KEYS.items():
        if key in line_t:
            kwargs[attr] = line_t[key]
    line = LineParams(**kwargs)

    init_t = _table(data, "initial", where)
    spans = init_t.get("span")
    if spans is not None:
        if set(init_t) != {"span"}:
            raise InputError("[initial] takes either one shape for all spans or [[initial.span]] entries, not both")
        if not isinstance(spans, list) or len(spans) != line.n_spans:
            got = len(spans) if isinstance(spans, list) else spans
            raise InputError(f"[[initial.span]] must have one entry per span ({line.n_spans}), got {got}")
        shapes = tuple(_shape(t, f"initial.span[{i + 1}]", line.span) for i, t in enumerate(spans))
    else:
        shape = _shape(init_t or {"factor": 1.0}, "initial", line.span)
        shapes = (shape,) * line.n_spans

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
    return Scenario(str(data.get("name", name)), str(desc), line, shapes, numerics, output, source)


def shipped_names() -> list[str]:
    """Names of the scenarios that ship with the package."""
    folder = resources.files("solver") / "scenarios"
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
        raw = (resources.files("solver") / "scenarios" / f"{text_name}.toml").read_bytes()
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

    def shape(s: InitialShape) -> dict[str, Any]:
        if s.kind == "factor":
            return {"factor": s.value}
        if s.kind == "min_sag":
            return {"min_sag_m": s.value}
        return {"profile_x_m": list(s.x_m), "profile_z_m": list(s.z_m)}

    if all(s == sc.initial[0] for s in sc.initial):
        initial: dict[str, Any] = shape(sc.initial[0])
    else:
        initial = {"span": [shape(s) for s in sc.initial]}
    num = {"scheme": sc.numerics.scheme, "cells_per_span": sc.numerics.cells_per_span}
    num.update({k: v for k in ("dt_s", "dt_star", "cfl") if (v := getattr(sc.numerics, k)) is not None})
    run = {k: v for k, v in vars(sc.output).items() if v is not None}
    doc = {"name": sc.name, "description": sc.description, "line": line, "initial": initial}
    return doc | {"numerics": num, "run": run}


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

    table("[line]", d["line"])
    if "span" in d["initial"]:
        for s in d["initial"]["span"]:
            table("[[initial.span]]", s)
    else:
        table("[initial]", d["initial"])
    table("[numerics]", d["numerics"])
    table("[run]", d["run"])
    return "\n".join(out)
