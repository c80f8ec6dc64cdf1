"""What a person would check, automated: headless screenshots of the Viser page (Chromium) and
of the Rerun viewer (native headless renderer and web viewer) show the line - cable (blue),
towers (grey) and, close to the middle tower, the swinging suspension string (green).

Slow (~40 s). Skipped with the reason when Chromium or Mesa's Vulkan driver is missing
(Debian: apt-get install chromium mesa-vulkan-drivers). The pictures are kept in pytest's tmp
folder; `python bench/screenshots.py --out DIR` makes the same pictures to look at.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
_spec = importlib.util.spec_from_file_location("gallop_bench_screenshots", ROOT / "bench" / "screenshots.py")
shots = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(shots)

pytestmark = pytest.mark.slow
SCENARIO, T_S = "thesis-asym", 3.0  # the asymmetric case: the middle string swings ~10 degrees

needs_chromium = pytest.mark.skipif(
    shots.chromium_path() is None, reason="chromium is not installed (apt-get install chromium)"
)
needs_vulkan = pytest.mark.skipif(
    not shots.vulkan_available(), reason="no Vulkan software driver (apt-get install mesa-vulkan-drivers)"
)


def colour_counts(path: Path, scene_fraction: float) -> dict[str, int]:
    """Pixels of the cable, string and tower colours in the left part of the picture (the 3-D view;
    the plots and GUI panel are on the right)."""
    image = pytest.importorskip("PIL.Image")
    a = np.asarray(image.open(path).convert("RGB")).astype(int)
    a = a[:, : int(a.shape[1] * scene_fraction)]
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return {
        "cable": int(((b > r + 60) & (b > g + 30)).sum()),
        "string": int(((g > r + 60) & (g > b + 30)).sum()),
        "tower": int(((abs(r - g) < 12) & (abs(g - b) < 18) & (r > 80) & (r < 170)).sum()),
    }


@pytest.fixture(scope="module")
def rrd(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("shots") / f"{SCENARIO}.rrd"
    shots.write_rrd(SCENARIO, path)
    return path


def check(whole: Path, close: Path | None, scene_fraction: float) -> None:
    c = colour_counts(whole, scene_fraction)
    assert c["cable"] > 500 and c["tower"] > 300, (whole, c)
    if close is not None:
        c = colour_counts(close, scene_fraction)
        assert c["string"] > 50 and c["cable"] > 500 and c["tower"] > 300, (close, c)


@needs_chromium
def test_viser_page_shows_the_line(tmp_path):
    whole, close = shots.viser_screenshot(SCENARIO, tmp_path / "viser.png", T_S)
    check(whole, close, scene_fraction=0.75)


@needs_vulkan
def test_native_rerun_viewer_shows_the_line(rrd, tmp_path):
    whole, close = shots.rerun_native_screenshot(rrd, tmp_path / "rerun_native.png", T_S, SCENARIO)
    check(whole, close, scene_fraction=0.55)


@needs_chromium
def test_rerun_web_viewer_shows_the_line(rrd, tmp_path):
    def ready(png: Path) -> bool:
        return colour_counts(png, 0.55)["cable"] > 500

    check(shots.rerun_web_screenshot(rrd, tmp_path / "rerun_web.png", ready=ready), None, scene_fraction=0.55)
