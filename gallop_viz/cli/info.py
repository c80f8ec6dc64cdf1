"""`gallop info FILE.mcap [--scenario]`: what a recording holds (a COMMAND_MODULES plugin). The
reader (mcap, protobuf) is imported when the command runs, not when the CLI starts."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gallop_viz.recording.reader import Recording


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info",
        help="describe a recording (scenario, duration, frames, channels, complete or not)",
        description="Print what an MCAP recording holds: scenario and numerics, duration, frames, "
        "channels, peak tension, versions, and whether the file is complete, interrupted, failed "
        "or truncated. With --scenario print only the scenario TOML (enough to re-run it).",
    )
    p.add_argument("file", help="a .mcap recording made by `gallop run --mcap`")
    p.epilog = (
        "Exit status: 0 the recording is complete (its summary and footer were read), 1 it is truncated, "
        "interrupted or failed, 2 it cannot be read as a recording."
    )
    p.add_argument("--scenario", action="store_true", help="print the recorded scenario as TOML and nothing else")
    p.set_defaults(func=cmd_info)


def describe(rec: Recording) -> list[str]:
    """The lines `gallop info` prints."""
    info, rm = rec.info, rec.recording_meta
    size_mb = rec.path.stat().st_size / 1e6
    versions = json.loads(rm.get("versions", "{}"))
    t = rec.t_s
    out = [
        f"file         {rec.path} ({size_mb:.2f} MB, {rm.get('format')} format {rec.format_version}, "
        f"written {rm.get('created_utc', '?')} by gallop {versions.get('gallop', '?')})",
        f"status       {rec.describe_end()}",
        f"scenario     {info.scenario_name}: {info.description}",
        f"source       {info.scenario_source or '?'}; overrides {rec.run_meta.get('overrides', '{}')}",
        *_line_lines(info),
        f"numerics     {info.scheme}, {info.cells_per_span} cells/span, dt = {info.dt_s:.4g} s "
        f"(dt* = {info.dt_star:.3g}), {info.n_steps} steps planned to t = {info.t_end_s:.4g} s",
    ]
    if len(t):
        T = rec.tension_N
        k = int(T.argmax())
        out.append(
            f"frames       {len(t)} from t = {t[0]:.4g} s to {t[-1]:.4g} s "
            f"({100 * t[-1] / info.t_end_s:.0f}% of the planned run); "
            f"{len(rec.geometry_times_ns)} with geometry ({_cadence(rec.run_meta)})"
        )
        out.append(f"tension      peak {T[k]:.1f} N at t = {t[k]:.4g} s, min {T.min():.1f} N (logged frames)")
    else:
        out.append("frames       none")
    for c in rec.channels.values():
        out.append(f"channel      {c.topic:18s} {c.schema or '(no schema)'} [{c.encoding}], {c.messages} messages")
    if versions:
        out.append("versions     " + ", ".join(f"{k} {v}" for k, v in versions.items()))
    return out


def _cadence(run_meta: dict[str, str]) -> str:
    """How often the recording has geometry, as its writer was told."""
    if "geometry_hz" in run_meta:
        hz = float(run_meta["geometry_hz"])
        return f"at most {hz:g} per simulated second" if hz > 0 else "every frame"
    return f"every {run_meta.get('geometry_every', '?')}"


def cmd_info(args: argparse.Namespace) -> int:
    from gallop_viz.recording.reader import open_recording

    rec = open_recording(args.file)
    if args.scenario:
        text = rec.scenario_toml
        if text is None:
            from solver.errors import InputError

            raise InputError(f"{rec.path}: the recording holds no scenario TOML (it was written without one)")
        print(text, end="")
        return 0
    print("\n".join(describe(rec)))
    return 0 if rec.complete else 1


def _line_lines(info) -> list[str]:
    from solver.run.frames import section_label

    if not info.sections:
        return [
            f"line         {info.n_spans} span(s) of {info.span_m:g} m, sag {info.sag_m:g} m, "
            f"strings {info.string_length_m:g} m, static tension {info.static_tension_N:.1f} N"
        ]
    n = len(info.sections)
    if info.conductors:
        n_sec = len(info.sections) // len(info.conductors)
        names = ", ".join(c.name + (" (earth wire)" if c.earth_wire else "") for c in info.conductors)
        n_c = len(info.conductors)
        out = [f"line         {info.n_spans} spans in {n_sec} tension section(s), {n_c} conductors: {names}"]
    else:
        out = [f"line         {info.n_spans} spans in {n} tension sections, strings {info.string_length_m:g} m"]
    for k, sec in enumerate(info.sections):
        spans = ", ".join(f"{x:g}" for x in sec.spans_m)
        label = section_label(sec, k)
        out.append(
            f"{label:<12s} spans {sec.first_span + 1}-{sec.first_span + sec.n_spans} ({spans} m), ruling "
            f"{sec.ruling_span_m:.1f} m, sag {sec.sag_m:.3g} m, static tension {sec.static_tension_N:.1f} N"
        )
    return out
