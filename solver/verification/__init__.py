"""solver.verification."""
