"""The conductors' spacing at rest (issue 20, part 2); the distances per frame are the solver's
(`solver.run.clearance`)."""

from __future__ import annotations

import numpy as np

from gallop_viz.sinks.drawing import chord_x, rest_shape_m
from solver.run.clearance import pair_clearance
from solver.run.frames import RunInfo


def static_spacing_m(info: RunInfo) -> np.ndarray:
    """(pairs,) each pair's smallest distance at rest in still air [m] (`drawing.rest_shape_m`)."""
    g, p = info.geometry, info.cells_per_span + 1
    y0, z0 = rest_shape_m(info, p)
    x = np.tile(chord_x(g, p), (g.n_conductors, 1))
    rest = np.stack([x, np.broadcast_to(y0, z0.shape), z0], axis=-1)[None]
    return pair_clearance(rest, g)[0][0]
