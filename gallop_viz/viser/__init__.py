"""gallop_viz.viser."""
