"""gallop_viz.analysis."""
