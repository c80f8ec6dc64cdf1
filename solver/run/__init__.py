"""solver.run."""
