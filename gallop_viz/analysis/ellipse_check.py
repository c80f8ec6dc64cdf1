"""The line designer's ellipse check on a run of several conductors (issue 20, part 3): the empirical galloping
ellipses (`solver.model.ellipses`: REA/Davison single loop, Toye double loop, CIGRE TB 322) of every conductor,
hung from its wire at rest under the mean wind, and whether those of each pair overlap - beside the simulated
closest approach.

Each conductor's ellipses are those of its first tension section's ruling span (span and static sag), its iced
diameter (CIGRE) and the swing of its sag plane under the mean wind (`ConductorInfo.swing_deg`; REA tilts by half
of it). The wire at rest is where that span hangs under the mean wind: the sag D (mid-span: REA, CIGRE) or 3/4 D
(quarter span: Toye) below its attachment point along the swung sag plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solver.model.ellipses import Ellipse, EllipseClearance, ellipse_clearance, galloping_ellipse
from solver.run.frames import ConductorInfo, RunInfo

METHODS = ("rea", "toye", "cigre")
LABELS = {"rea": "REA", "toye": "Toye", "cigre": "CIGRE"}


@dataclass(frozen=True)
class HungEllipse:
    """One conductor's ellipse of one method and the wire's position at rest (y, z) [m] it hangs from."""

    conductor: str
    ellipse: Ellipse
    rest_m: tuple[float, float]


def conductor_ellipses(info: RunInfo, c: ConductorInfo) -> dict[str, HungEllipse]:
    """The ellipses of one conductor by method (CIGRE only when its diameter is known)."""
    sec = info.sections[c.first_section]
    span, sag, phi = sec.ruling_span_m, c.sag_m, math.radians(c.swing_deg)
    out = {}
    for method in METHODS:
        if method == "cigre" and c.diameter_m <= 0.0:
            continue
        e = galloping_ellipse(method, sag_m=sag, span_m=span, diameter_m=c.diameter_m or None, swing_deg=c.swing_deg)
        depth = sag * 4.0 * e.at_fraction_of_span * (1.0 - e.at_fraction_of_span)  # the parabola there
        rest = (c.attach_y_m + depth * math.sin(phi), c.attach_z_m - depth * math.cos(phi))
        out[method] = HungEllipse(c.name, e, rest)
    return out


def pair_checks(info: RunInfo) -> list[dict[str, EllipseClearance]]:
    """For each pair of conductors (`solver.run.clearance.pairs` order), the clearance between their ellipses by
    method (`EllipseClearance.overlap`: the design check fails)."""
    hung = [conductor_ellipses(info, c) for c in info.conductors]
    out = []
    for i in range(len(hung)):
        for j in range(i + 1, len(hung)):
            out.append(
                {
                    m: ellipse_clearance(hung[i][m].ellipse, hung[i][m].rest_m, hung[j][m].ellipse, hung[j][m].rest_m)
                    for m in METHODS
                    if m in hung[i] and m in hung[j]
                }
            )
    return out


def check_text(checks: dict[str, EllipseClearance]) -> str:
    """ "REA overlap (by 1.234 m), Toye clear (0.456 m), CIGRE overlap (by 0.5 m)"."""
    parts = []
    for m, c in checks.items():
        parts.append(
            f"{LABELS[m]} overlap (by {-c.distance_m:.3f} m)"
            if c.overlap
            else f"{LABELS[m]} clear ({c.distance_m:.3f} m)"
        )
    return ", ".join(parts)


def span_ellipses(info, k: int, n: int = 73) -> dict[str, list[np.ndarray]]:
    """The empirical galloping ellipses of every conductor in span k (from 0), by method: each conductor's outline
    (n, 2) as (y, z) [m], hung from its wire at rest as `conductor_ellipses` hangs it, with
    the ruling span of the tension section that holds span k."""
    out: dict[str, list[np.ndarray]] = {}
    for c in info.conductors:
        own = info.sections[c.first_section : c.first_section + c.n_sections]
        s = next((i for i, sec in enumerate(own) if sec.first_span <= k < sec.first_span + sec.n_spans), 0)
        for method, hung in conductor_ellipses(info, replace(c, first_section=c.first_section + s)).items():
            out.setdefault(method, []).append(hung.ellipse.outline(*hung.rest_m, n=n))
    return out
