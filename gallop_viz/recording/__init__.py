"""gallop_viz.recording."""
