"""gallop_viz.sweep."""
