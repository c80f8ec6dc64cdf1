"""gallop_viz.cli."""
