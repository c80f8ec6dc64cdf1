"""What a person sees in Rerun (issue 20, part 7): a recording of the galloping case opened in the
headless native viewer shows one span filling the 3-D view, the cable drawn exaggerated (`auto`) as a
curve, not the straight line a 2.8 m gallop on the whole line's camera used to be, and the viewer
opens on the camera the sink chose at the end of the run.

Slow (~15 s). Skipped without Mesa's Vulkan driver (Debian: apt-get install mesa-vulkan-drivers).
The picture stays in pytest's tmp folder (its path is in the assertion messages).
"""

from __future__ import annotations

import importlib.util
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import run_to_sinks
from solver import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[3]
_spec = importlib.util.spec_from_file_location("gallop_bench_screenshots", ROOT / "bench" / "screenshots.py")
shots = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(shots)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not shots.vulkan_available(), reason="no Vulkan software driver (apt-get install mesa-vulkan-drivers)"
    ),
]
SCENARIO, T_END_S, T_SHOT_S = "gallop-thesis-10ms", 50.0, 45.0
SIZE = (1600, 900)


def screenshot(rrd: Path, out: Path, t_s: float) -> dict:
    """Open `rrd` in a headless native viewer, pause at t_s on sim_time, save `out`; the blueprint's camera."""
    from rerun.experimental import ViewerClient

    port = shots.free_port()
    args = [str(shots.RERUN_BIN), "--headless", "--renderer", "vulkan", "--bind", "127.0.0.1", "--port", str(port)]
    proc = subprocess.Popen(
        [*args, "--window-size", f"{SIZE[0]}x{SIZE[1]}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        client, deadline = None, time.monotonic() + 30
        while client is None and time.monotonic() < deadline:
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                client.get_state()
            except Exception:
                client = None
                time.sleep(0.3)
        assert client is not None, "the headless Rerun viewer did not start"
        client.open(str(rrd))
        shots._retry(lambda: client.set_time("sim_time", duration=t_s, play_state="paused"))
        time.sleep(3.0)
        client.save_screenshot(str(out))
        bp = client.get_blueprint(of="recording")
        return next(v["EyeControls3D"] for v in bp.blueprint.values() if "EyeControls3D" in v)
    finally:
        shots._kill_group(proc)


def cable_pixels(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the cable's blue in the 3-D view (the left 3/5 of the window, below its title)."""
    image = pytest.importorskip("PIL.Image")
    a = np.asarray(image.open(path).convert("RGB")).astype(int)
    a = a[60 : int(0.74 * a.shape[0]), : int(0.58 * a.shape[1])]
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return np.nonzero((b > r + 60) & (b > g + 30))


def test_the_galloping_span_is_framed_and_drawn_as_a_curve(tmp_path):
    sim = simulate(load_scenario(SCENARIO).with_overrides(t_end_s=T_END_S))
    rrd, png = tmp_path / "gallop.rrd", tmp_path / "gallop.png"
    rec = rr.RecordingStream("gallop", recording_id="picture")
    rec.set_sinks(rr.FileSink(str(rrd)))
    sink = RerunSink(rec)
    for _ in run_to_sinks(sim.info(), sim.frames(), [sink], sim.stats):
        pass
    assert sink.view.factor > 1.0  # a ~2.8 m motion on 320 m spans is exaggerated
    eye = screenshot(rrd, png, T_SHOT_S)
    assert np.allclose(eye["position"], sink.view.camera[0], atol=1e-3), (eye, sink.view)  # the file opens on it
    assert np.allclose(eye["look_target"], sink.view.camera[1], atol=1e-3)
    rows, cols = cable_pixels(png)
    assert len(rows) > 800, (png, len(rows))
    # the framed span crosses most of the view's width ...
    width = int(0.58 * SIZE[0])
    assert cols.max() - cols.min() > 0.4 * width, (png, cols.min(), cols.max())
    # ... and is no straight line: the cable's mean row per column rises and falls over > 10 % of the view
    mean_row = np.array([rows[cols == c].mean() for c in np.unique(cols)])
    height = int(0.74 * SIZE[1]) - 60
    assert mean_row.max() - mean_row.min() > 0.1 * height, (png, mean_row.min(), mean_row.max())
