"""`gallop verify`: numerical verification commands.

    gallop verify ader [--fast]     the thesis's ADER accuracy study (section 5.1, Tables 5.1-5.8)
    gallop verify cable ...         the work-precision study of every scheme (gallop_viz.analysis.verify_cable)

`verify ader` reruns u_t + A u_s = 0 with T* = 4, u0 = (sin pi s, cos pi s), t_max = 2 on the thesis's
grids for every fixed-stencil shift r and ENO at m = 2, 3 (plus the registered m = 4, 5), prints each
error table (rows ds, columns dt; 'unstable' where the scheme is, with the von Neumann spectral radius
of its one-step matrix), then the CFL-0.8 diagonal with observed orders beside the thesis's Table 5.8.
--fast drops the finest grid (ds = 0.025, dt = 0.01) for CI.
"""

from __future__ import annotations

import argparse

from gallop_viz.cli.argtypes import int_at_least
from solver.verification import linear_study as ls


def register(subparsers) -> None:
    v = subparsers.add_parser(
        "verify",
        help="numerical verification (ADER accuracy study, cable reference)",
        description="Numerical verification checks.",
    )
    checks = v.add_subparsers(dest="verify_command", metavar="CHECK", parser_class=type(v))
    checks.required = True
    a = checks.add_parser(
        "ader",
        help="rerun the thesis's ADER accuracy study (section 5.1) and compare with its Table 5.8",
        description="Rerun the thesis's ADER accuracy study (section 5.1): error tables, observed orders, "
        "and the thesis's Table 5.8 beside them.",
    )
    a.add_argument("--fast", action="store_true", help="coarser grids only (ds >= 0.05), for CI")
    a.set_defaults(func=cmd_ader)
    from gallop_viz.analysis.verify_cable import FULL, cmd_verify_cable

    c = checks.add_parser(
        "cable",
        help="work-precision study of every scheme against the sine-Galerkin reference",
        description="Run every registered scheme on a cable scenario at a few resolutions and compare its "
        "tension history [N] with an independent sine-series Galerkin reference: max tension error, "
        "energy drift and wall time, as a table (and a PNG with --png).",
    )
    c.add_argument("--fast", action="store_true", help="small resolution set to t* = 1 (for CI)")
    c.add_argument("--png", metavar="PATH", help="write the error-against-wall-time plot here")
    c.add_argument("--scenario", default="thesis-8m", help="shipped scenario name or .toml path (default thesis-8m)")
    c.add_argument(
        "--modes",
        type=int_at_least("--modes", 4),
        metavar="K",
        help=f"reference sine modes per span (default {FULL.ref_modes})",
    )
    c.set_defaults(func=cmd_verify_cable)


def _cell(e: ls.Entry) -> str:
    if e.unstable:
        return "unstable" + (f" (rho {e.rho:.3f})" if e.rho is not None else "")
    return f"{e.linf:.3e} / {e.l2:.3e}"


def _fmt(x: float | None, spec: str) -> str:
    return "-".rjust(int(spec.split(".")[0])) if x is None else format(x, spec)


def report(fast: bool = False) -> list[str]:
    """The study's text, line by line."""
    ds_list, dt_list = (ls.DS[:3], ls.DT[:3]) if fast else (ls.DS, ls.DT)
    out = [
        "ADER accuracy study (thesis section 5.1): u_t + A u_s = 0, T* = 4 (c = 2), u0 = (sin pi s, cos pi s),",
        "periodic s in [0, 2], t_max = 2. Errors on cell averages against the exact cell averages:",
        "L-inf = max over cells and both components, L2 = RMS over the domain and both components.",
        "Unstable: spectral radius rho of the one-step matrix > 1 + 1e-10 (fixed stencils), or the run grew",
        "(max |u| > 10); for ENO also every entry with c dt/ds > 1 (the ADER-FV limit). Entries: L-inf / L2.",
        "",
    ]
    diagonals: dict[tuple[int, int | None], list[ls.Entry]] = {}
    for m, r in ls.STUDY:
        tab = ls.table(m, r, ds_list, dt_list)
        if r is None:  # ENO is nonlinear: no von Neumann; above CFL 1 it is outside ADER-FV's limit
            tab = [
                [ls.Entry(e.ds, e.dt, e.cfl, None, None, None) if e.cfl > 1.0 + 1e-9 else e for e in row] for row in tab
            ]
        diagonals[(m, r)] = ls.diagonal(tab)
        out.append(f"{ls.label(m, r)}   (rows ds, columns dt; CFL c dt/ds on the diagonal = 0.8)")
        out.append(f"{'ds/dt':>8s}" + "".join(f"{dt:>26g}" for dt in dt_list))
        for row in tab:
            out.append(f"{row[0].ds:>8g}" + "".join(f"{_cell(e):>26s}" for e in row))
        out.append("")
    out.append("CFL 0.8 diagonal: errors and observed orders log2(e(2 ds) / e(ds)) of this code | thesis Table 5.8")
    out.append("as printed where it has the scheme (its printed orders are not log2 of its printed errors).")
    head = f"{'scheme':12s} {'ds':>6s} {'dt':>6s} {'L2':>10s} {'ord':>5s} {'Linf':>10s} {'ord':>5s}"
    out.append(head + f"   | {'thesis L2':>10s} {'ord':>5s} {'Linf':>10s} {'ord':>5s}")
    for key, diag in diagonals.items():
        l2 = [e.l2 for e in diag]
        li = [e.linf for e in diag]
        o2, oi = [None, *ls.orders(l2)], [None, *ls.orders(li)]
        thesis = ls.THESIS_TABLE_5_8.get(key)
        t2 = ti = None
        if thesis is not None:
            t2, ti = thesis[0], thesis[2]
            to2, toi = [None, *thesis[1]], [None, *thesis[3]]
        for k, e in enumerate(diag):
            line = f"{ls.label(*key) if k == 0 else '':12s} {e.ds:6g} {e.dt:6g} " + (
                f"{'unstable':>10s} {'':>5s} {'unstable':>10s} {'':>5s}"
                if e.unstable
                else f"{e.l2:10.3e} {_fmt(o2[k], '5.2f')} {e.linf:10.3e} {_fmt(oi[k], '5.2f')}"
            )
            if thesis is not None:
                line += f"   | {t2[k]:10.3e} {_fmt(to2[k], '5.2f')} {ti[k]:10.3e} {_fmt(toi[k], '5.2f')}"
            out.append(line)
    return out


def cmd_ader(args: argparse.Namespace) -> int:
    print("\n".join(report(fast=args.fast)))
    return 0
