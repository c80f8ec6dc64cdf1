"""gallop_viz.rerun."""
