"""`gallop stability SCENARIO [--modes K] [--all]` (a COMMANDS module of `gallop_viz.cli.main`): the linear stability
of a scenario's line about its static state in wind (`solver.model.stability`, docs/torsion.md section 6).

Prints, per conductor and tension section, the static tension; then one line per mode, the least stable first:
conductor, section, the span (numbered along the line; "(of n)": an odd mode spread over n spans of its section,
which the tension couples) and sine number k of its largest energy, frequency [Hz], growth rate sigma [1/s],
damping ratio, the energy shares of y (across), z (vertical) and theta (twist), and for a growing mode the
mechanism; then a one-line verdict. Without --all only the least stable modes are listed (every growing one).
"""

from __future__ import annotations

import argparse

from gallop_viz.cli.argtypes import int_at_least

HELP = "linear stability about the static state in wind: each mode's frequency, growth rate and mechanism"
#: Modes listed without --all (every growing mode is listed in any case).
LISTED = 12
#: Sine modes per span and DOF at most (the odd modes of a section form one block of 3 N K / 2 unknowns).
MAX_MODES = 200


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "stability",
        help=HELP,
        description="Linearise the scenario's line about its static state under the mean wind (twist 0, at rest) "
        "and print the eigenvalues of the coupled vertical-horizontal-torsional system per conductor and tension "
        "section: frequency [Hz], growth rate [1/s] (> 0 grows), damping ratio, the energy shares of the "
        "horizontal (y), vertical (z) and twist (theta) motion, and the mechanism of each growing mode (Den "
        "Hartog, torsional, aerodynamic or inertial coupling). Without [torsion] the twist is left out (y, z).",
    )
    p.add_argument("scenario", help="shipped scenario name (see `gallop scenarios`) or path to a .toml file")
    p.add_argument(
        "--modes",
        type=int_at_least("--modes", 1),
        metavar="K",
        help="sine modes per span for each of y, z, theta (default 8)",
    )
    p.add_argument("--all", action="store_true", help=f"list every mode (default: the {LISTED} least stable)")
    p.set_defaults(func=cmd_stability)


def mode_line(m, twist: bool) -> str:
    shares = "  ".join(f"{100 * s:5.1f}" for s in m.shares) + ("" if twist else "      -")
    where = f"{m.conductor or '-':8s} {m.section:3d}  {m.label:18s}"
    return (f"{where} {m.frequency_hz:10.5f} {m.growth_rate:+12.5f} {m.damping_ratio:+9.5f}  {shares}  "
            f"{m.mechanism}").rstrip()  # fmt: skip


def cmd_stability(args: argparse.Namespace) -> int:
    import os
    import sys
    import time

    if "numpy" not in sys.modules:  # small eigenproblems: BLAS threads only cost (as the stability sweep's workers)
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
    from solver import load_scenario
    from solver.errors import InputError
    from solver.model import stability

    start = time.perf_counter()
    modes = stability.DEFAULT_MODES if args.modes is None else args.modes
    if modes > MAX_MODES:
        raise InputError(f"--modes must be at most {MAX_MODES}, got {modes}")
    sc = load_scenario(args.scenario)
    result = stability.line_stability(sc, modes)
    twist = any(one.torsion is not None for one in sc.conductor_scenarios)
    names = [c.name for c in sc.conductors] or [""]
    wind = f"{sc.wind.speed_m_s:g} m/s wind" if sc.wind is not None else "no wind"
    dofs = "y, z, theta" if twist else "y, z (no [torsion])"
    print(f"stability    {sc.name}: {wind}, {modes} sine modes per span of {dofs}")
    tensions = iter(result.static_tension_N)
    under = " under wind" if sc.wind is not None and sc.wind.speed_m_s > 0 else ""
    for name, one in zip(names, sc.conductor_scenarios, strict=True):
        for k in range(len(one.sections)):
            who = f"{name}, " if name else ""
            print(f"static       {who}section {k + 1}: horizontal tension{under} {next(tensions):.6g} N")
    if sc.spacers:
        print("note         interphase spacers are left out: each conductor alone")
    if sc.ice_shedding:
        print("note         ice sheddings are left out: the line as it starts")
    shown = [m for i, m in enumerate(result.modes) if args.all or i < LISTED or m.unstable]
    print(f"{'conductor':8s} {'sec':>3s}  {'mode':18s} {'freq [Hz]':>10s} {'sigma [1/s]':>12s} {'damping':>9s}  "
          f"{'y %':>5s}  {'z %':>5s}  {'th %':>5s}  mechanism")  # fmt: skip
    for m in shown:
        print(mode_line(m, twist))
    if len(shown) < len(result.modes):
        print(f"...          {len(result.modes) - len(shown)} more modes, all more damped (--all lists them)")
    print(result.verdict())
    print(f"wall         {1000 * (time.perf_counter() - start):.1f} ms")
    return 0
