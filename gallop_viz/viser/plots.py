"""The Viser panels' time plots: one uPlot of series against simulated time, as every panel draws them."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot


def time_plot(gui, title: str, start: tuple[np.ndarray, ...], series: tuple[tuple[str, str, int], ...]):
    """A uPlot titled `title` of `series` ((label, stroke colour, width) each) against t [s], from the data `start`
    (t first, then one array per series); both axes scale to the data."""
    return gui.add_uplot(
        start,
        (viser.uplot.Series(label="t [s]"),
         *(viser.uplot.Series(label=label, stroke=stroke, width=width) for label, stroke, width in series)),
        scales={"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(auto=True)},
        axes=(viser.uplot.Axis(label="t [s]"), viser.uplot.Axis(size=50)),
        title=title,
        aspect=1.6,
    )  # fmt: skip
