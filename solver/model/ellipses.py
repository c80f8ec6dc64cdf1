"""Empirical galloping ellipses (the line designer's phase-spacing check) and the clearance between two.

Each method gives the envelope of a galloping conductor's orbit in the plane across the line (y across,
downwind +; z up) as an ellipse hung from the wire's position at rest: its major axis, tilted from
vertical by `tilt_deg`, passes through the wire at rest, and the ellipse's lower end lies
`lower_end_below_rest_m` below the wire along that axis (the rest of the ellipse above it). The methods
were written in feet; here every input and output is in metres:

- REA/Davison single loop (USDA RUS/REA Bulletin 1724E-200, after Davison): major = 1.25 D + 0.3048 m
  (1 ft), minor = 0.4 major, lower end 0.25 D below rest, tilt half the swing angle, at mid-span.
- Toye double loop (Bulletin 1724E-200, after Toye): one loop on each half span, at quarter span;
  major = sqrt(F) + 0.3048 m, minor = 1.104 sqrt(major - 0.3048 m), lower end 0.2 major below rest.
- CIGRE TB 322 "State of the art of conductor galloping" (2007): peak-to-peak amplitude
  A = 80 d ln(8 D / (50 d)) (single conductor), A = 170 d ln(8 D / (500 d)) (bundle); minor 0.4 A,
  lower end 0.3 A below rest, no tilt, at mid-span.

S is the span, D the sag, d the conductor's diameter [m]. `ellipse_clearance` gives the smallest
distance between the boundaries of two such ellipses (<= 0 when they overlap). numpy and math only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.errors import InputError

FOOT_M = 0.3048


@dataclass(frozen=True)
class Ellipse:
    """A galloping ellipse [m, deg]. `major_m`, `minor_m`: full axis lengths (peak to peak).
    `lower_end_below_rest_m`: from the wire at rest down to the ellipse's lower end, along the major axis.
    `tilt_deg`: the major axis from vertical, its upper end leaning upwind (-y), i.e. turned the way the
    wind swings the conductor. `at_fraction_of_span`: where along the span the ellipse applies."""

    method: str
    major_m: float
    minor_m: float
    lower_end_below_rest_m: float
    tilt_deg: float
    at_fraction_of_span: float

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (y, z) along the major axis (upward) and the minor axis."""
        t = math.radians(self.tilt_deg)
        return np.array([-math.sin(t), math.cos(t)]), np.array([math.cos(t), math.sin(t)])

    def centre(self, rest_y_m: float, rest_z_m: float) -> np.ndarray:
        """The ellipse's centre (y, z) [m] for a wire at rest at (rest_y_m, rest_z_m)."""
        u, _ = self.axes()
        return np.array([rest_y_m, rest_z_m]) + (0.5 * self.major_m - self.lower_end_below_rest_m) * u

    def outline(self, rest_y_m: float, rest_z_m: float, n: int = 361) -> np.ndarray:
        """n points (y, z) [m] around the ellipse (the first repeated last when n > 1), shape (n, 2)."""
        return _boundary(self, (rest_y_m, rest_z_m), np.linspace(0.0, 2.0 * math.pi, n))


def _number(name: str, value: float, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number [{unit}], got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise InputError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return x


def _swing(swing_deg: float) -> float:
    try:
        x = float(swing_deg)
    except (TypeError, ValueError):
        raise InputError(f"swing_deg must be a number [deg], got {swing_deg!r}") from None
    if not (math.isfinite(x) and 0.0 <= x < 90.0):
        raise InputError(f"swing_deg must be in [0, 90) deg (the conductor's swing from vertical), got {swing_deg!r}")
    return x


def rea_single_loop(sag_m: float, swing_deg: float = 0.0) -> Ellipse:
    """REA/Davison single-loop ellipse (RUS Bulletin 1724E-200): major = 1.25 D + 1 ft, minor = 0.4 major,
    lower end 0.25 D below the wire at rest, major axis tilted by half the swing angle, at mid-span.
    Linear in D, so it holds in metres with 1 ft = 0.3048 m."""
    sag = _number("sag_m", sag_m, "m")
    swing = _swing(swing_deg)
    major = 1.25 * sag + FOOT_M
    return Ellipse("rea", major, 0.4 * major, 0.25 * sag, 0.5 * swing, 0.5)


def toye_double_loop(span_m: float, sag_m: float, swing_deg: float = 0.0) -> Ellipse:
    """Toye double-loop ellipse (RUS Bulletin 1724E-200), at quarter span:
    a = sqrt((S/2)^2 + D^2) (the chord from a tower to mid-span), F = (3a/8)(S + 8 D^2/(3S) - 2a),
    major = sqrt(F) + 1 ft, minor = 1.104 sqrt(major - 1 ft) [m], lower end 0.2 major below rest.

    Units: S + 8 D^2/(3S) is the parabola's cable length L, so L - 2a is the cable's slack over the two
    half-span chords and sqrt(F) the sag f of a loop on a chord a that holds all of it (a parabola is
    8 f^2/(3a) longer than its chord): a length in any unit, used in metres as it stands. The
    minor axis is not homogeneous: 1.104 is 2 sqrt(0.3048) = 1.1042, i.e. the feet formula
    minor = 2 sqrt(major - 1) [ft] with major and minor in metres (checked against Bulletin
    1724E-200's worked example, S = 1000 ft, D = 24.99 ft: 9.8 x 5.9 ft; 1.104 read as a feet
    coefficient would give 3.3 ft). The slack is computed as 8D^2/(3S) - 2D^2/(a + S/2) (the same,
    without the cancellation of S - 2a). The tilt, half the swing angle as for REA, is not in the
    formula's statement; it follows the single-loop construction (as civpy's implementation does)."""
    span = _number("span_m", span_m, "m")
    sag = _number("sag_m", sag_m, "m")
    swing = _swing(swing_deg)
    if sag > 0.25 * span:
        raise InputError(
            f"sag_m = {sag:g} m is more than a quarter of span_m = {span:g} m (Toye's cable length is a "
            "shallow-sag formula; are the two swapped?)"
        )
    a = math.hypot(0.5 * span, sag)
    slack = 8.0 * sag**2 / (3.0 * span) - 2.0 * sag**2 / (a + 0.5 * span)
    major = math.sqrt(3.0 * a / 8.0 * slack) + FOOT_M
    return Ellipse("toye", major, 1.104 * math.sqrt(major - FOOT_M), 0.2 * major, 0.5 * swing, 0.25)


def cigre_tb322(sag_m: float, diameter_m: float, bundle: bool = False) -> Ellipse:
    """CIGRE TB 322 ellipse, at mid-span, no tilt: peak-to-peak amplitude A = 80 d ln(8D/(50d)) for a
    single conductor, A = 170 d ln(8D/(500d)) for a bundle (d the subconductor's diameter); minor 0.4 A,
    lower end 0.3 A below rest. A is d times a function of D/d, so metres in give metres out
    (d = 28.14 mm, D = 5.72 ft: 16.9 ft; bundle, D = 20.65 ft: 20.0 ft, the brochure's examples)."""
    sag = _number("sag_m", sag_m, "m")
    d = _number("diameter_m", diameter_m, "m")
    coefficient, divisor = (170.0, 500.0) if bundle else (80.0, 50.0)
    ratio = 8.0 * sag / (divisor * d)
    if ratio <= 1.0:
        kind = "a bundle" if bundle else "a single conductor"
        raise InputError(
            f"sag_m = {sag:g} m is too small for diameter_m = {d:g} m in CIGRE TB 322 ({kind}): "
            f"8 D / ({divisor:g} d) = {ratio:.3g} must exceed 1 (sag above {divisor / 8.0 * d:.3g} m), "
            "else the amplitude is <= 0"
        )
    amplitude = coefficient * d * math.log(ratio)
    return Ellipse("cigre-bundle" if bundle else "cigre", amplitude, 0.4 * amplitude, 0.3 * amplitude, 0.0, 0.5)


#: method name -> (description, the inputs it uses).
METHODS: dict[str, tuple[str, tuple[str, ...]]] = {
    "rea": ("REA/Davison single loop (RUS Bulletin 1724E-200)", ("sag_m", "swing_deg")),
    "toye": ("Toye double loop (RUS Bulletin 1724E-200)", ("span_m", "sag_m", "swing_deg")),
    "cigre": ("CIGRE TB 322 (2007)", ("sag_m", "diameter_m", "bundle")),
}


def galloping_ellipse(
    method: str,
    *,
    sag_m: float,
    span_m: float | None = None,
    diameter_m: float | None = None,
    swing_deg: float = 0.0,
    bundle: bool = False,
) -> Ellipse:
    """The ellipse of `method` ('rea', 'toye' or 'cigre'); inputs a method does not use are ignored."""
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    for name, value in (("span_m", span_m), ("diameter_m", diameter_m)):
        if value is None and name in METHODS[method][1]:
            raise InputError(f"the {method} ellipse needs {name}")
    if method == "rea":
        return rea_single_loop(sag_m, swing_deg)
    if method == "toye":
        return toye_double_loop(span_m, sag_m, swing_deg)
    return cigre_tb322(sag_m, diameter_m, bundle)


# --- clearance between two ellipses ------------------------------------------------------------------


@dataclass(frozen=True)
class EllipseClearance:
    """`distance_m`: the smallest distance between the two ellipses' boundaries when they are apart
    (> 0); when they overlap (one reaches into or contains the other, or they touch) it is <= 0: minus
    the depth of the point of either boundary that lies deepest inside the other ellipse.
    `point_a`, `point_b` (y, z) [m]: the closest pair (apart), or that deepest point and the nearest
    point of the other boundary (overlapping)."""

    overlap: bool
    distance_m: float
    point_a: tuple[float, float]
    point_b: tuple[float, float]


_SAMPLES = 720  # points on a boundary before refinement (local minima of the sampled distance refined)
_CANDIDATES = 8
_ZOOMS = 12  # each narrows the parameter interval tenfold: 2 pi / 720 / 1e12 rad in the end
_BISECTIONS = 120


def _boundary(e: Ellipse, rest: tuple[float, float], theta: np.ndarray) -> np.ndarray:
    u, v = e.axes()
    c = e.centre(*rest)
    th = np.asarray(theta, dtype=float)[..., None]
    return c + 0.5 * e.major_m * np.cos(th) * u + 0.5 * e.minor_m * np.sin(th) * v


def _nearest(e: Ellipse, rest: tuple[float, float], p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points p (..., 2) to the ellipse (< 0 inside) and their nearest boundary points,
    exactly (Eberly, "Distance from a point to an ellipse", 2013: bisection on the Lagrange parameter)."""
    u, v = e.axes()
    d = p - e.centre(*rest)
    q = np.stack([d @ u, d @ v], axis=-1)  # along the major, minor axis
    semi = np.array([0.5 * e.major_m, 0.5 * e.minor_m])
    order = (0, 1) if semi[0] >= semi[1] else (1, 0)  # e0 >= e1
    e0, e1 = semi[order[0]], semi[order[1]]
    y0, y1 = np.abs(q[..., order[0]]), np.abs(q[..., order[1]])
    z0, z1 = y0 / e0, y1 / e1
    g = z0**2 + z1**2 - 1.0
    r0 = (e0 / e1) ** 2
    n0 = r0 * z0
    # Eberly's root s of (n0/(s + r0))^2 + (z1/(s + 1))^2 = 1, sought as w = s + 1 in [z1, max(1, |(n0, z1)|)]:
    # near the major axis w ~ z1 is tiny, and bisecting on w keeps its relative precision there
    lo = z1
    hi = np.where(g < 0, 1.0, np.hypot(n0, z1))
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_BISECTIONS):
            w = 0.5 * (lo + hi)
            above = (n0 / (w + (r0 - 1.0))) ** 2 + (z1 / w) ** 2 - 1.0 > 0
            lo, hi = np.where(above, w, lo), np.where(above, hi, w)
        w = 0.5 * (lo + hi)
        x0, x1 = r0 * y0 / (w + (r0 - 1.0)), y1 / w
        # on the major axis (y1 = 0): the nearest point leaves the axis when y0 < (e0^2 - e1^2)/e0
        off = e0 * y0 < e0**2 - e1**2
        xe = np.where(off, e0 * y0 / (e0**2 - e1**2), 1.0)
        x0 = np.where(y1 > 0, x0, e0 * xe)
        x1 = np.where(y1 > 0, x1, e1 * np.sqrt(np.maximum(0.0, 1.0 - xe**2)))
    dist = np.hypot(x0 - y0, x1 - y1)
    local = np.empty_like(q)
    local[..., order[0]] = np.copysign(x0, q[..., order[0]])
    local[..., order[1]] = np.copysign(x1, q[..., order[1]])
    nearest = e.centre(*rest) + local[..., :1] * u + local[..., 1:] * v
    return np.where(g < 0, -dist, dist), nearest


def _deepest(a: Ellipse, rest_a, b: Ellipse, rest_b) -> tuple[float, np.ndarray, np.ndarray]:
    """min over the boundary of a of the signed distance to b, with the point of a and its nearest of b."""
    theta = np.linspace(0.0, 2.0 * math.pi, _SAMPLES, endpoint=False)
    f, _ = _nearest(b, rest_b, _boundary(a, rest_a, theta))
    minima = np.flatnonzero((f <= np.roll(f, 1)) & (f <= np.roll(f, -1)))
    centres = theta[minima[np.argsort(f[minima])][:_CANDIDATES]]
    half = 2.0 * math.pi / _SAMPLES
    for _ in range(_ZOOMS):
        grid = centres[:, None] + np.linspace(-half, half, 21)[None, :]
        f, _ = _nearest(b, rest_b, _boundary(a, rest_a, grid))
        centres = grid[np.arange(len(grid)), np.argmin(f, axis=1)]
        half /= 10.0
    p = _boundary(a, rest_a, centres)
    f, near = _nearest(b, rest_b, p)
    k = int(np.argmin(f))
    return float(f[k]), p[k], near[k]


def ellipse_clearance(
    a: Ellipse, rest_a: tuple[float, float], b: Ellipse, rest_b: tuple[float, float]
) -> EllipseClearance:
    """The clearance between ellipse `a` hung from a wire at rest at `rest_a` = (y, z) [m] and `b` at
    `rest_b` (each placed by its lower-end offset and tilt): the smaller of the two one-way minima of the
    signed distance from one boundary to the other ellipse, each found on 720 samples and refined to
    1e-9 m or better. Touching (|distance| <= 1e-9 of the larger major axis) counts as overlapping."""
    for name, rest in (("rest_a", rest_a), ("rest_b", rest_b)):
        if len(rest) != 2 or not all(math.isfinite(float(x)) for x in rest):
            raise InputError(f"{name} must be a finite position (y, z) [m], got {rest!r}")
    for name, e in (("a", a), ("b", b)):
        if not (e.major_m > 0 and e.minor_m > 0 and math.isfinite(e.major_m + e.minor_m)):
            raise InputError(f"ellipse {name} must have finite axes > 0, got {e.major_m!r} x {e.minor_m!r}")
    ab, pa, pb = _deepest(a, rest_a, b, rest_b)
    ba, qb, qa = _deepest(b, rest_b, a, rest_a)
    if ba < ab:
        ab, pa, pb = ba, qa, qb
    touching = 1e-9 * max(a.major_m, b.major_m)
    return EllipseClearance(ab <= touching, ab, (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1])))


def ellipses_overlap(a: Ellipse, rest_a: tuple[float, float], b: Ellipse, rest_b: tuple[float, float]) -> bool:
    """Whether the two ellipses (hung from their wires at rest, see `ellipse_clearance`) overlap or touch."""
    return ellipse_clearance(a, rest_a, b, rest_b).overlap
