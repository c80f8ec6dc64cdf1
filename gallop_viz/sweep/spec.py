"""Sweep specs: a base scenario, overrides for every case, and swept parameters as dotted scenario keys.

    base = "gallop-thesis-10ms"            # a shipped scenario name, or a .toml path (relative to the spec)
    output = "sweep-thesis-wind"           # result folder (relative to the current folder); --output wins
    scheduler = "tcp://10.0.0.5:8786"      # optional: run on this Dask cluster; --scheduler wins

    [overrides]                            # dotted scenario keys set in every case
    "run.t_end_s" = 60.0

    [grid]                                 # the cartesian product of these axes
    "wind.speed_m_s" = { linspace = [2.0, 20.0, 10] }   # also: [values...], { logspace = [a, b, n] }

    [random]                               # `cases` random draws (with `seed`) of these parameters
    cases = 100
    seed = 1
    "damping.ratio" = { loguniform = [1e-3, 1e-1] }     # also: { uniform = [a, b] }, { choice = [...] }

A spec with both [grid] and [random] runs every grid point with every random draw. Each case's
scenario is the base scenario's TOML document with the overrides and the case's values set at their
dotted keys ("wind.speed_m_s" -> [wind] speed_m_s, tables created when missing), validated later by
`solver.scenario.parse.parse_scenario`, so a bad value fails that case only. A case's id is a hash of its
whole scenario document: a case whose inputs did not change is found again when a sweep resumes.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from solver.errors import InputError
from solver.scenario import shipped_names

SPEC_KEYS = ("base", "output", "scheduler", "description", "overrides", "grid", "random")
GRID_FORMS = ("linspace", "logspace", "values")
RANDOM_FORMS = ("uniform", "loguniform", "choice")
#: A spec may not ask for more cases than this (a typo in a grid should not start a year of work).
MAX_CASES = 1_000_000

Value = bool | int | float | str
#: Scenario keys of which one is given at a time (`solver.scenario.parse`): setting one replaces the others.
EXCLUSIVE = (
    ("numerics.dt_s", "numerics.dt_star", "numerics.cfl"),
    ("run.t_end_s", "run.t_end_star"),
    ("run.every_steps", "run.every_s"),
    ("initial.factor", "initial.min_sag_m", "initial.profile_x_m"),
    ("damping.coefficient_N_s_per_m2", "damping.ratio"),
    ("damping.coefficient_N_s_per_m2", "damping.frequency_hz"),
)


@dataclass(frozen=True)
class Case:
    """One case: its number in the spec's order, the swept values, its scenario document and id."""

    index: int
    values: dict[str, Value]
    data: dict[str, Any]
    case_id: str


@dataclass(frozen=True)
class SweepSpec:
    base: str
    base_data: dict[str, Any]
    base_name: str
    base_source: str
    output: Path
    overrides: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Value]] = field(default_factory=dict)
    random: dict[str, tuple[str, list[Value]]] = field(default_factory=dict)
    random_cases: int = 0
    seed: int = 0
    scheduler: str | None = None
    description: str = ""
    source: str = ""

    @property
    def parameters(self) -> list[str]:
        """The swept keys: grid axes first, then random ones, in the spec's order."""
        return [*self.grid, *self.random]

    @property
    def n_cases(self) -> int:
        n = math.prod(len(v) for v in self.grid.values()) if self.grid else 1
        return n * (self.random_cases if self.random else 1)

    def cases(self) -> list[Case]:
        """Every case, in a fixed order: grid points (last axis fastest), each with every random draw."""
        points = [dict(zip(self.grid, p, strict=True)) for p in itertools.product(*self.grid.values())]
        draws = self._draws() if self.random else [{}]
        out = []
        for point in points or [{}]:
            for draw in draws:
                values = point | draw
                data = case_document(self.base_data, self.overrides | values)
                out.append(Case(len(out), values, data, case_id(data)))
        return out

    def _draws(self) -> list[dict[str, Value]]:
        rng = np.random.default_rng(self.seed)
        columns: dict[str, list[Value]] = {}
        for key, (form, args) in self.random.items():
            n = self.random_cases
            if form == "uniform":
                columns[key] = [float(x) for x in rng.uniform(args[0], args[1], n)]
            elif form == "loguniform":
                columns[key] = [float(x) for x in np.exp(rng.uniform(math.log(args[0]), math.log(args[1]), n))]
            else:
                columns[key] = [args[int(i)] for i in rng.integers(0, len(args), n)]
        return [{k: v[i] for k, v in columns.items()} for i in range(self.random_cases)]


#: Keys of one table of which a scenario takes only one.
SIBLING_EXCLUSIVE = (("sag_m", "tension_N"),)
_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set data[a][b][c] = value for key "a.b.c", creating missing tables; "line.section[2].tension_N"
    addresses the second [[line.section]] entry (from 1). Raises InputError when a part of the path is
    not a table (e.g. "line.span_m.x") or names an entry that does not exist."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        if m := _INDEXED.match(part):
            entries = node.get(m.group(1))
            k = int(m.group(2))
            if not isinstance(entries, list) or not 1 <= k <= len(entries) or not isinstance(entries[k - 1], dict):
                n = len(entries) if isinstance(entries, list) else 0
                raise InputError(f"cannot set {key}: {'.'.join(parts[:i])}.{m.group(1)} has {n} entries, not [{k}]")
            node = entries[k - 1]
            continue
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise InputError(f"cannot set {key}: {'.'.join(parts[: i + 1])} is not a table")
        node = child
    for pair in SIBLING_EXCLUSIVE:  # a section is strung by its sag or by its tension: setting one drops the other
        if parts[-1] in pair:
            for other in pair:
                if other != parts[-1]:
                    node.pop(other, None)
    node[parts[-1]] = value


def case_document(base: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """The base document with `values` set at their dotted keys (a deep copy; base is unchanged).
    Setting a key of an EXCLUSIVE group removes the base's other keys of that group (so
    "run.every_steps" replaces the base's every_s, as `Scenario.with_overrides` does). A key that
    cannot be set is recorded under "__error__" so that case fails with that message."""
    data = copy.deepcopy(base)
    for key, value in values.items():
        try:
            for group in EXCLUSIVE:
                if key in group:
                    for other in group:
                        if other != key and other not in values:
                            _delete_dotted(data, other)
            set_dotted(data, key, value)
        except InputError as exc:
            data["__error__"] = str(exc)
    return data


def _delete_dotted(data: dict[str, Any], key: str) -> None:
    *path, last = key.split(".")
    node: Any = data
    for part in path:
        node = node.get(part) if isinstance(node, dict) else None
    if isinstance(node, dict):
        node.pop(last, None)


def case_id(data: dict[str, Any]) -> str:
    """A stable id of a case's inputs: 16 hex digits of the SHA-256 of its canonical JSON."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- parsing ---------------------------------------------------------------------------------------


def _scalar(value: Any, where: str) -> Value:
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"{where}: values must be finite, got {value!r}")
        return value
    raise InputError(f"{where}: values must be numbers, strings or booleans, got {value!r}")


def _numbers(args: Any, n: int, where: str) -> list[float]:
    if not isinstance(args, list) or len(args) != n:
        raise InputError(f"{where} needs a list of {n} numbers, got {args!r}")
    for a in args:
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a):
            raise InputError(f"{where} needs finite numbers, got {a!r}")
    return [float(a) for a in args]


def _count(value: Any, where: str) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{where} must be an integer >= 1, got {value!r}")
    return value


def _key(key: str, section: str) -> str:
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise InputError(f'[{section}] key {key!r} must be a dotted scenario key such as "wind.speed_m_s"')
    return key


def _form(value: dict, allowed: tuple[str, ...], where: str) -> tuple[str, Any]:
    if len(value) != 1 or next(iter(value)) not in allowed:
        raise InputError(f"{where} must be a list or a table with one of {', '.join(allowed)}, got {value!r}")
    return next(iter(value.items()))


def grid_axis(value: Any, where: str) -> list[Value]:
    """One grid axis: a list of values, {linspace = [a, b, n]}, {logspace = [a, b, n]} (n values from a
    to b, geometric: a, b > 0) or {values = [...]}."""
    if isinstance(value, dict):
        form, args = _form(value, GRID_FORMS, where)
        if form == "values":
            value = args
        else:
            if not isinstance(args, list) or len(args) != 3:
                raise InputError(f"{where}.{form} needs [start, stop, count], got {args!r}")
            a, b = _numbers(args[:2], 2, f"{where}.{form}")
            n = _count(args[2], f"{where}.{form} count")
            if form == "logspace" and not (a > 0 and b > 0):
                raise InputError(f"{where}.logspace needs start and stop > 0, got {a:g}, {b:g}")
            xs = np.linspace(a, b, n) if form == "linspace" else np.geomspace(a, b, n)
            return [float(x) for x in xs]
    if not isinstance(value, list) or not value:
        raise InputError(f"{where} must be a non-empty list or a table with one of {', '.join(GRID_FORMS)}")
    return [_scalar(v, where) for v in value]


def random_axis(value: Any, where: str) -> tuple[str, list[Value]]:
    """One random parameter: {uniform = [a, b]}, {loguniform = [a, b]} (a, b > 0) or {choice = [...]}."""
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table with one of {', '.join(RANDOM_FORMS)}, got {value!r}")
    form, args = _form(value, RANDOM_FORMS, where)
    if form == "choice":
        if not isinstance(args, list) or not args:
            raise InputError(f"{where}.choice needs a non-empty list, got {args!r}")
        return form, [_scalar(v, where) for v in args]
    a, b = _numbers(args, 2, f"{where}.{form}")
    if not a < b:
        raise InputError(f"{where}.{form} needs low < high, got {a:g}, {b:g}")
    if form == "loguniform" and a <= 0:
        raise InputError(f"{where}.loguniform needs low > 0, got {a:g}")
    return form, [a, b]


def read_base(base: str, folder: Path) -> tuple[dict[str, Any], str, str]:
    """The base scenario's TOML document, its name and source: a shipped name, or a path (relative
    paths from the spec's folder)."""
    if base in shipped_names() and not base.endswith(".toml"):
        raw = (resources.files("solver.scenario") / "shipped" / f"{base}.toml").read_text()
        name, source = base, f"shipped:{base}"
    else:
        path = Path(base) if Path(base).is_absolute() else folder / base
        if not path.is_file():
            raise InputError(f"base scenario {base!r} is neither a shipped name nor a file ({path} not found)")
        raw, name, source = path.read_text(), path.stem, str(path)
    try:
        return tomllib.loads(raw), name, source
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"base scenario {source} is not valid TOML: {exc}") from None


def parse_spec(data: dict[str, Any], folder: Path, source: str = "", output: str | Path | None = None) -> SweepSpec:
    """Validate a parsed sweep spec (see the module docstring); every problem is an InputError."""
    for k in data:
        if k not in SPEC_KEYS:
            raise InputError(f"unknown key {k!r} in the sweep spec (allowed: {', '.join(SPEC_KEYS)})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise InputError("the sweep spec needs base = a shipped scenario name or a .toml path")
    base_data, base_name, base_source = read_base(base, folder)
    tables = {}
    for section in ("overrides", "grid", "random"):
        t = data.get(section, {})
        if not isinstance(t, dict):
            raise InputError(f"[{section}] in the sweep spec must be a table")
        tables[section] = t
    overrides = {_key(k, "overrides"): v for k, v in tables["overrides"].items()}
    grid = {_key(k, "grid"): grid_axis(v, f"grid.{k}") for k, v in tables["grid"].items()}
    rnd_t = dict(tables["random"])
    cases = rnd_t.pop("cases", None)
    seed = rnd_t.pop("seed", 0)
    random = {_key(k, "random"): random_axis(v, f"random.{k}") for k, v in rnd_t.items()}
    if random and cases is None:
        raise InputError("[random] needs cases = the number of random draws")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"random.seed must be an integer >= 0, got {seed!r}")
    both = set(grid) & set(random) or (set(grid) | set(random)) & set(overrides)
    if both:
        raise InputError(f"{', '.join(sorted(both))} is given twice (in [overrides], [grid] or [random])")
    if not grid and not random:
        raise InputError("the sweep spec needs a [grid] or [random] table of swept parameters")
    scheduler = data.get("scheduler")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise InputError(f'scheduler must be a Dask scheduler address such as "tcp://host:8786", got {scheduler!r}')
    out = output if output is not None else data.get("output", f"sweep-{Path(source).stem or 'results'}")
    if not isinstance(out, (str, Path)) or not str(out):
        raise InputError(f"output must be a folder name, got {out!r}")
    spec = SweepSpec(
        base=base,
        base_data=base_data,
        base_name=base_name,
        base_source=base_source,
        output=Path(out),
        overrides=overrides,
        grid=grid,
        random=random,
        random_cases=_count(cases, "random.cases") if random else 0,
        seed=seed,
        scheduler=scheduler,
        description=str(data.get("description", "")),
        source=source,
    )
    for section, keys in (("overrides", overrides), ("grid", grid), ("random", random)):
        probe = case_document(base_data, {k: 0 for k in keys})
        if "__error__" in probe:
            raise InputError(f"[{section}] of the sweep spec: {probe['__error__']} in the base scenario {base_source}")
    if spec.n_cases > MAX_CASES:
        raise InputError(f"the sweep spec asks for {spec.n_cases} cases, more than {MAX_CASES}")
    return spec


def load_spec(path: str | Path, output: str | Path | None = None) -> SweepSpec:
    """Read and validate a sweep spec file."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"sweep spec {p} does not exist")
    try:
        data = tomllib.loads(p.read_text())
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"sweep spec {p} is not valid TOML: {exc}") from None
    return parse_spec(data, p.parent, str(p), output)
