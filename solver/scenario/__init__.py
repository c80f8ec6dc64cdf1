"""Scenarios: TOML files that describe a line, its initial shape, the numerics and the output.

`schema` holds the dataclasses and key lists, `parse` reads and validates a document (`load_scenario`),
`write` turns a Scenario back into TOML; the shipped cases are in `shipped/`.
"""

from solver.scenario.parse import load_scenario, parse_scenario, shipped_names
from solver.scenario.schema import Damping, InitialShape, Numerics, Output, Scenario, Section, Wind
from solver.scenario.write import scenario_to_dict, scenario_to_toml

__all__ = [
    "Damping", "InitialShape", "Numerics", "Output", "Scenario", "Section", "Wind",
    "load_scenario", "parse_scenario", "scenario_to_dict", "scenario_to_toml", "shipped_names",
]  # fmt: skip
