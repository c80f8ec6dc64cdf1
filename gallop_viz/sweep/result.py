"""What a sweep produces: the result columns of a case (`METRICS`) and the state of a sweep
(`SweepResult`: its cases, the rows of those finished, what was run, skipped or lost). Shared by
`run` (which fills it) and `tables` (which writes it out); imports neither."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gallop_viz.sweep.spec import Case

#: Result columns after the inputs, in table order (see `run_case` for their meaning).
METRICS = (
    "status",
    "error",
    "peak_tension_N",
    "min_tension_N",
    "static_tension_N",
    "peak_clamp_tension_N",
    "peak_tower_vertical_N",
    "peak_tower_longitudinal_N",
    "peak_tower_transverse_N",
    "min_ground_clearance_m",
    "max_amplitude_m",
    "vertical_amplitude_m",
    "horizontal_amplitude_m",
    "final_amplitude_m",
    "loops",
    "slack_time_s",
    "onset_s",
    "max_growth_rate_1_s",
    "energy_balance_J",
    "energy_balance_rel",
    "cells_per_span",
    "n_steps",
    "dt_s",
    "t_end_s",
    "frames",
    "solver_s",
    "wall_s",
)

#: Result columns of a stability sweep (`gallop sweep --stability`, `run.stability_case`): no time run.
STABILITY_METRICS = (
    "status",
    "error",
    "max_growth_rate_1_s",
    "least_stable_frequency_hz",
    "least_stable_damping_ratio",
    "least_stable_mode",
    "least_stable_mechanism",
    "unstable_modes",
    "static_tension_N",
    "wall_s",
)


@dataclass
class SweepResult:
    folder: Path
    cases: list[Case]
    rows: dict[str, dict[str, Any]]
    ran: int = 0
    skipped: int = 0
    lost: list[tuple[Case, str]] = field(default_factory=list)
    interrupted: bool = False
    wall_s: float = 0.0
    files: list[Path] = field(default_factory=list)
    #: a stability sweep (`STABILITY_METRICS`, no time run), written to stability.* beside a time sweep's results.*
    stability: bool = False

    @property
    def metrics(self) -> tuple[str, ...]:
        return STABILITY_METRICS if self.stability else METRICS

    @property
    def n_ok(self) -> int:
        return sum(1 for c in self.cases if self.rows.get(c.case_id, {}).get("status") == "ok")

    @property
    def n_error(self) -> int:
        return sum(1 for c in self.cases if self.rows.get(c.case_id, {}).get("status") == "error")
