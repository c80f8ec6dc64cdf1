"""RunStats: what a run tracks at every step (not only at frames); light to import."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class RunStats:
    """Quantities tracked at every step (not only at frames)."""

    steps: int = 0
    t_star: float = 0.0
    tension_min_star: float = math.inf
    tension_max_star: float = -math.inf
    slack_intervals_star: list[list[float]] = field(default_factory=list)
    unloaded_events: list[tuple[float, int]] = field(default_factory=list)  # (t*, support k)
    #: Time steps re-chosen during the run (`solver.run.step_choice`): (t*, new dt*, reason).
    step_changes: list[tuple[float, float, str]] = field(default_factory=list)
    wall_s: float = 0.0
    solver_wall_s: float = 0.0
    #: Lines of several tension sections: each section's extreme tensions [N] (empty otherwise).
    section_tension_max_N: list[float] = field(default_factory=list)
    section_tension_min_N: list[float] = field(default_factory=list)
    #: Ice sheddings applied (`solver.run.shedding_run`): (conductor, t_s asked, t_s applied, energy the ice took [J]).
    sheddings: list[tuple[str, float, float, float]] = field(default_factory=list)

    @property
    def slack_time_star(self) -> float:
        return sum(b - a for a, b in self.slack_intervals_star)
