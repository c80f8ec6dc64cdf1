"""solver.scenario."""
