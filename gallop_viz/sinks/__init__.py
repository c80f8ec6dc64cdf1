"""gallop_viz.sinks."""
