"""solver.model."""
