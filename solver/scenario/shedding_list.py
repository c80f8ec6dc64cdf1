"""[[ice_shedding]] entries: ice falling off spans of a conductor at a time (issue 20, part 5; docs/ice_shedding.md).

    [[ice_shedding]]
    conductor = "B"        # a [[conductor]] name; omit on a line of one conductor
    spans = [1]            # span numbers along the line, from 1
    t_s = 2.0              # when [s], 0 <= t_s < the run's end
    fraction = 0.5         # of the conductor's ice on those spans, in (0, 1]

The shed mass per length is fraction x the ice's (`conductors.iced`: radial ice of [line] ice_thickness_m at
ice_density_kg_m3 on the bare diameter), so the span's mass ratio to the line's (iced) mass becomes
rho = 1 - (the fractions shed so far) x ice / m. Several sheddings of one span add up to at most all its ice.
Each conductor's own scenario (`Conductor.scenario`) carries the sheddings of that conductor. A span holding an
interphase spacer does not shed (the spacer's impulses take the cable's mass there from the start of the run).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from solver.errors import InputError
from solver.scenario.schema import (
    SHEDDING_KEYS,
    IceShedding,
    Scenario,
    array_of_tables,
    entry_conductor,
    own_sheddings,
    t_end_s,
    unknown_keys,
)


def ice_mass_kg_per_m(sc: Scenario) -> float:
    """The ice's mass per length on the (one-conductor) scenario's conductor or bundle [kg/m] (0 without ice)."""
    from solver.model.conductors import iced

    sec = sc.section
    if sec.ice_thickness_m <= 0.0:
        return 0.0
    n = sc.bundle.subconductors if sc.bundle is not None else 1  # a bundle: its subconductors' ice
    return n * (
        iced(sec.diameter_m, sec.bare_mass_kg_per_m, sec.ice_thickness_m, sec.ice_density_kg_m3)[1]
        - (sec.bare_mass_kg_per_m)
    )


def mass_ratios(sc: Scenario, events) -> np.ndarray:
    """rho per span of the (one-section, one-conductor) scenario `sc` once `events` (its own, spans of its
    section from 1) have shed: 1 - sum of their fractions x ice / m."""
    shed = np.zeros(sc.line.n_spans)
    for e in events:
        shed[np.asarray(e.spans, dtype=int) - 1] += e.fraction
    return 1.0 - shed * ice_mass_kg_per_m(sc) / sc.line.m


def parse_sheddings(data: dict, sc: Scenario) -> Scenario:
    """sc with the document's [[ice_shedding]] entries, on it and on each of its conductors' own scenarios."""
    entries = data.get("ice_shedding")
    if entries is None:
        return sc
    entries = array_of_tables(entries, "ice_shedding", "shedding")
    names = [c.name for c in sc.conductors]
    n_spans, t_end = sc.n_spans_total, t_end_s(sc)
    out: list[IceShedding] = []
    shed: dict[tuple[str, int], float] = {}
    for i, e in enumerate(entries):
        where = f"ice_shedding[{i + 1}]"
        unknown_keys(e, SHEDDING_KEYS, where)
        name = entry_conductor(e, names, where)
        spans = e.get("spans")
        ok = isinstance(spans, list) and spans and all(isinstance(s, int) and not isinstance(s, bool) for s in spans)
        if not ok or not all(1 <= s <= n_spans for s in spans) or len(set(spans)) != len(spans):
            raise InputError(f"{where}.spans must be a list of different span numbers 1..{n_spans}, got {spans!r}")
        t = e.get("t_s")
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or not 0.0 <= t < t_end:
            raise InputError(f"{where}.t_s must be a time in the run, 0 <= t_s < {t_end:g} s, got {t!r}")
        f = e.get("fraction")
        if isinstance(f, bool) or not isinstance(f, int | float) or not 0.0 < f <= 1.0:
            raise InputError(f"{where}.fraction must be a share of the ice in (0, 1], got {f!r}")
        alone = sc.conductors[names.index(name)].scenario if names else sc
        if alone.section.ice_thickness_m <= 0.0:
            who = f"conductor {name}" if name else "the line"
            raise InputError(f"{where}: {who} carries no ice (ice_thickness_m = 0): nothing to shed")
        for sp in sc.spacers:  # a spacer's impulses take the cable's mass at its ends when the run starts
            if sp.span in spans and name in (sp.a, sp.b):
                raise InputError(f"{where}: span {sp.span} of {name} carries a spacer; shedding there is not supported")
        for s in spans:
            shed[(name, s)] = shed.get((name, s), 0.0) + float(f)
            if shed[(name, s)] > 1.0 + 1e-12:
                raise InputError(f"{where}: span {s} would shed {shed[(name, s)]:g} of its ice (more than all of it)")
        out.append(IceShedding(name, tuple(spans), float(t), float(f)))
    events = tuple(out)
    alone = tuple(replace(c, scenario=own_sheddings(c.scenario, events, c.name)) for c in sc.conductors)
    return replace(sc, ice_shedding=events, conductors=alone)


def shedding_tables(sc: Scenario) -> list[dict[str, Any]]:
    """The [[ice_shedding]] tables that `parse_sheddings` turns back into `sc.ice_shedding`."""
    out = []
    for e in sc.ice_shedding:
        t: dict[str, Any] = {"conductor": e.conductor} if e.conductor else {}
        out.append(t | {"spans": list(e.spans), "t_s": e.t_s, "fraction": e.fraction})
    return out
