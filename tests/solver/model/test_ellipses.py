"""Galloping ellipses against the worked examples of their sources (in feet, to the examples' rounding),
their invariances, bad inputs, and the ellipse clearance against hand cases and brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.errors import InputError
from solver.model.ellipses import (
    FOOT_M,
    Ellipse,
    cigre_tb322,
    ellipse_clearance,
    ellipses_overlap,
    galloping_ellipse,
    rea_single_loop,
    toye_double_loop,
)

FT = FOOT_M


def feet(x_m: float) -> float:
    return x_m / FT


def close_to_example(value_m: float, example_ft: float, digits: int = 1) -> bool:
    """The example quotes `digits` decimals: the value must round to it (half a unit either side)."""
    return abs(feet(value_m) - example_ft) <= 0.5 * 10.0**-digits + 1e-9


def test_rea_worked_example():
    """REA, D = 7.9 ft, swing 9.5 deg: 10.9 x 4.3 ft, lower end 2 ft below rest (1.25 x 7.9 + 1 = 10.875;
    0.4 x 10.875 = 4.35, quoted as 4.3; 0.25 x 7.9 = 1.975, quoted as 2)."""
    e = rea_single_loop(7.9 * FT, 9.5)
    assert close_to_example(e.major_m, 10.9) and close_to_example(e.minor_m, 4.3)
    assert close_to_example(e.lower_end_below_rest_m, 2.0, digits=0)
    assert e.tilt_deg == pytest.approx(4.75) and e.at_fraction_of_span == 0.5


def test_toye_worked_example_fixes_the_units_of_the_minor_axis():
    """Toye, S = 1000 ft, D = 24.99 ft: 9.8 x 5.9 ft. The minor axis's 1.104 is a metre coefficient
    (2 sqrt(0.3048)): the same ellipse in feet is minor = 2 sqrt(major - 1)."""
    e = toye_double_loop(1000 * FT, 24.99 * FT)
    assert close_to_example(e.major_m, 9.8) and close_to_example(e.minor_m, 5.9)
    assert feet(e.minor_m) == pytest.approx(2.0 * math.sqrt(feet(e.major_m) - 1.0), rel=2e-4)
    assert e.lower_end_below_rest_m == pytest.approx(0.2 * e.major_m) and e.at_fraction_of_span == 0.25


def test_toye_major_axis_is_the_sag_of_a_half_span_loop():
    """sqrt(F) is the sag f of a parabola on the chord a = sqrt((S/2)^2 + D^2) whose length exceeds a by
    the whole slack L - 2a of the cable (length L) over the two chords (a parabola's length: a + 8 f^2 / (3a))."""
    span, sag = 400.0, 12.0
    a = math.hypot(span / 2, sag)
    cable = span + 8 * sag**2 / (3 * span)
    f = toye_double_loop(span, sag).major_m - FT
    assert a + 8 * f**2 / (3 * a) == pytest.approx(cable - a, rel=1e-12)


def test_cigre_worked_examples():
    """CIGRE TB 322, d = 28.14 mm: single conductor, D = 5.72 ft: A = 16.9 ft; bundle, D = 20.65 ft: 20.0 ft."""
    single = cigre_tb322(5.72 * FT, 0.02814)
    bundle = cigre_tb322(20.65 * FT, 0.02814, bundle=True)
    assert close_to_example(single.major_m, 16.9) and close_to_example(bundle.major_m, 20.0)
    for e in (single, bundle):
        assert e.minor_m == pytest.approx(0.4 * e.major_m)
        assert e.lower_end_below_rest_m == pytest.approx(0.3 * e.major_m) and e.tilt_deg == 0.0


def test_scaling():
    """Homogeneous parts scale with the line: CIGRE's A with (d, D), Toye's and REA's axes minus 1 ft."""
    k = 3.7
    assert cigre_tb322(k * 2.0, k * 0.03).major_m == pytest.approx(k * cigre_tb322(2.0, 0.03).major_m)
    assert toye_double_loop(k * 300, k * 9).major_m - FT == pytest.approx(k * (toye_double_loop(300, 9).major_m - FT))
    assert rea_single_loop(k * 5).major_m - FT == pytest.approx(k * (rea_single_loop(5).major_m - FT))


def test_dispatcher_matches_the_methods():
    assert galloping_ellipse("rea", sag_m=3.0, swing_deg=20) == rea_single_loop(3.0, 20)
    assert galloping_ellipse("toye", span_m=300, sag_m=9, diameter_m=0.03) == toye_double_loop(300, 9)
    assert galloping_ellipse("cigre", sag_m=9, diameter_m=0.03, bundle=True) == cigre_tb322(9, 0.03, True)


@pytest.mark.parametrize(
    "call, names",
    [
        (lambda: rea_single_loop(float("nan")), "sag_m"),
        (lambda: rea_single_loop(0.0), "sag_m"),
        (lambda: rea_single_loop(-2.0), "sag_m"),
        (lambda: rea_single_loop("two"), "sag_m"),
        (lambda: rea_single_loop(3.0, 90.0), "swing_deg"),
        (lambda: rea_single_loop(3.0, -1.0), "swing_deg"),
        (lambda: rea_single_loop(3.0, float("inf")), "swing_deg"),
        (lambda: toye_double_loop(float("inf"), 9.0), "span_m"),
        (lambda: toye_double_loop(0.0, 9.0), "span_m"),
        (lambda: toye_double_loop(9.0, 300.0), "sag_m"),  # swapped
        (lambda: cigre_tb322(3.0, 0.0), "diameter_m"),
        (lambda: cigre_tb322(0.1, 0.03), "sag_m"),  # 8D/(50d) = 0.53: amplitude < 0
        (lambda: cigre_tb322(50 / 8 * 0.03, 0.03), "sag_m"),  # log argument exactly 1: amplitude 0
        (lambda: cigre_tb322(1.0, 0.03, bundle=True), "sag_m"),  # 8D/(500d) = 0.53
        (lambda: galloping_ellipse("davison", sag_m=3.0), "method"),
        (lambda: galloping_ellipse("toye", sag_m=3.0), "span_m"),
        (lambda: galloping_ellipse("cigre", sag_m=3.0), "diameter_m"),
    ],
)
def test_bad_inputs_one_line_naming_the_parameter(call, names):
    with pytest.raises(InputError) as err:
        call()
    message = str(err.value)
    assert names in message and "\n" not in message


# --- clearance -----------------------------------------------------------------------------------------


def circle(r: float) -> Ellipse:
    """A circle of radius r centred on the wire at rest (lower end r below it)."""
    return Ellipse("test", 2 * r, 2 * r, r, 0.0, 0.5)


def upright(half_y: float, half_z: float, tilt_deg: float = 0.0) -> Ellipse:
    """Semi-axes half_z along the (tilted) major axis and half_y across, centred on the wire at rest."""
    return Ellipse("test", 2 * half_z, 2 * half_y, half_z, tilt_deg, 0.5)


@pytest.mark.parametrize(
    "r1, r2, gap, expected",
    [
        (1.0, 2.0, 4.0, 1.0),  # apart: c - r1 - r2
        (1.0, 2.0, 3.0, 0.0),  # touching from outside
        (1.0, 2.0, 2.0, -1.0),  # crossing: c - r1 - r2
        (1.0, 3.0, 0.5, -2.5),  # nested: |r1 - c| - r2 (the small circle's point nearest the big centre)
        (1.0, 3.0, 0.0, -2.0),  # concentric: r1 - r2
    ],
)
def test_two_circles(r1, r2, gap, expected):
    c = ellipse_clearance(circle(r1), (0.0, 10.0), circle(r2), (gap, 10.0))
    assert c.distance_m == pytest.approx(expected, abs=1e-9)
    assert c.overlap == (expected <= 0)


@pytest.mark.parametrize("gap", [0.0, 1e-3, 0.25, 3.0])
def test_ellipses_side_by_side_and_stacked(gap):
    """Equal upright ellipses (semi-axes 0.8 across, 2.0 up): side by side the gap is between the side
    vertices, stacked between the top and the bottom vertex; in both the closest points are those."""
    e = upright(0.8, 2.0)
    side = ellipse_clearance(e, (-5.0, 20.0), e, (-5.0 + 1.6 + gap, 20.0))
    assert side.distance_m == pytest.approx(gap, abs=1e-9)
    assert side.point_a == pytest.approx((-4.2, 20.0), abs=1e-6) and side.point_b == pytest.approx(
        (-4.2 + gap, 20.0), abs=1e-6
    )
    stacked = ellipse_clearance(e, (0.0, 0.0), e, (0.0, 4.0 + gap))
    assert stacked.distance_m == pytest.approx(gap, abs=1e-9)
    assert side.overlap == stacked.overlap == (gap == 0.0)


def test_nested_and_crossing_ellipses_overlap():
    big, small = upright(2.0, 4.0), upright(0.5, 1.0)
    nested = ellipse_clearance(big, (0.0, 0.0), small, (0.3, -0.2))
    assert nested.overlap and nested.distance_m < -0.5
    crossing = ellipse_clearance(upright(0.5, 3.0), (0.0, 0.0), upright(3.0, 0.5, tilt_deg=90.0), (0.0, 0.0))
    assert crossing.overlap and crossing.distance_m < 0
    assert ellipses_overlap(big, (0.0, 0.0), small, (0.0, 0.0))


def test_rigid_motion_leaves_the_clearance_unchanged():
    """Turning both ellipses and their rest positions by the same angle about the origin (tilts are turned
    the other way: a positive tilt leans the top to -y) and shifting them changes nothing."""
    a, b = upright(0.7, 1.9, 5.0), upright(1.1, 2.4, -12.0)
    ra, rb = np.array([0.0, 0.0]), np.array([3.3, 1.2])
    ref = ellipse_clearance(a, tuple(ra), b, tuple(rb)).distance_m
    for turn in (17.0, 90.0, 200.0):
        t = math.radians(turn)
        rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        shift = np.array([-2.0, 7.5])
        a2 = Ellipse("test", a.major_m, a.minor_m, a.lower_end_below_rest_m, a.tilt_deg + turn, 0.5)
        b2 = Ellipse("test", b.major_m, b.minor_m, b.lower_end_below_rest_m, b.tilt_deg + turn, 0.5)
        got = ellipse_clearance(a2, tuple(rot @ ra + shift), b2, tuple(rot @ rb + shift)).distance_m
        assert got == pytest.approx(ref, abs=1e-9)


def brute_force(a: Ellipse, ra, b: Ellipse, rb, n: int = 2000) -> tuple[float, bool]:
    """Smallest distance between 2000-point outlines, and whether a point of either lies inside the other
    (independently of the module: the inside test is the ellipse's quadratic form)."""
    pa, pb = a.outline(*ra, n), b.outline(*rb, n)
    gap = min(
        np.min(np.hypot(*(pa[i : i + 500, None, :] - pb[None, :, :]).transpose(2, 0, 1))) for i in range(0, n, 500)
    )

    def inside(e: Ellipse, rest, pts) -> np.ndarray:
        u, v = e.axes()
        d = pts - e.centre(*rest)
        return (d @ u / (0.5 * e.major_m)) ** 2 + (d @ v / (0.5 * e.minor_m)) ** 2 < 1

    return float(gap), bool(inside(b, rb, pa).any() or inside(a, ra, pb).any())


def test_agrees_with_brute_force_on_random_pairs():
    rng = np.random.default_rng(20)
    apart = 0
    for _ in range(20):
        ea = upright(*rng.uniform(0.2, 2.0, 2), rng.uniform(-40, 40))
        eb = Ellipse("test", *rng.uniform(0.4, 4.0, 2), rng.uniform(0.0, 1.0), rng.uniform(-40, 40), 0.5)
        ra, rb = (0.0, 0.0), tuple(rng.uniform(-3, 3, 2))
        c = ellipse_clearance(ea, ra, eb, rb)
        gap, crossing = brute_force(ea, ra, eb, rb)
        assert c.overlap == crossing
        if not c.overlap:  # apart: the sampled gap exceeds the exact one by at most half of each spacing
            spacing = sum(np.sum(np.hypot(*np.diff(e.outline(0, 0, 2000), axis=0).T)) / 1999 for e in (ea, eb))
            assert c.distance_m <= gap + 1e-12 and gap - c.distance_m <= 0.5 * spacing
            apart += 1
            assert math.dist(c.point_a, c.point_b) == pytest.approx(c.distance_m, abs=1e-9)
    assert 4 <= apart <= 16, apart  # both kinds of pair drawn


def test_design_check_of_two_phases():
    """Two phases 4 m apart at the same height with the REA ellipse of a 6 m sag (major 7.8 m, minor
    3.12 m: 4 m apart they are clear by 4 - 3.12 = 0.88 m); stacked 6 m apart they overlap."""
    e = rea_single_loop(6.0)
    side = ellipse_clearance(e, (-2.0, 30.0), e, (2.0, 30.0))
    assert not side.overlap and side.distance_m == pytest.approx(4.0 - e.minor_m, abs=1e-9)
    assert ellipses_overlap(e, (0.0, 30.0), e, (0.0, 36.0))


def test_tilt_leans_the_top_upwind():
    e = rea_single_loop(6.0, swing_deg=30.0)
    centre = e.centre(0.0, 0.0)
    assert centre[0] < 0 < centre[1]
    assert math.degrees(math.atan2(-centre[0], centre[1])) == pytest.approx(15.0)
    assert np.hypot(*centre) == pytest.approx(0.5 * e.major_m - e.lower_end_below_rest_m)


def test_bad_clearance_inputs():
    e = circle(1.0)
    with pytest.raises(InputError, match="rest_b"):
        ellipse_clearance(e, (0.0, 0.0), e, (float("nan"), 0.0))
    with pytest.raises(InputError, match="ellipse a"):
        ellipse_clearance(Ellipse("test", 0.0, 1.0, 0.0, 0.0, 0.5), (0.0, 0.0), e, (3.0, 0.0))
