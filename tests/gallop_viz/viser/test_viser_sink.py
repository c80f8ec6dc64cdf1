"""The Viser sink: a server on a free loopback port serves its page, a websocket client receives
the expected scene nodes with the frames' coordinates, and the server shuts down cleanly."""

from __future__ import annotations

import threading
import time
import urllib.request

import msgspec
import numpy as np
import pytest
import viser
import zstandard

from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import Sink, run_to_sinks
from gallop_viz.viser.sink import ViserSink, polyline_segments
from solver import load_scenario, simulate

EXPECTED_NODES = {
    "/line",
    "/line/ground",
    "/line/towers",
    "/line/cross_arms",
    "/line/cable/span_01",
    "/line/cable/span_02",
    "/line/strings",
}


class Keep(Sink):
    def begin(self, info):
        self.frames = []

    def write(self, frame):
        self.frames.append(frame)


def _buffers(raw: bytes, offset: int, lengths) -> list[bytes]:
    out = []
    for n in lengths:
        offset += (8 - offset % 8) % 8
        out.append(raw[offset : offset + n])
        offset += n
    return out


def decode_wire(raw: bytes) -> tuple[list[dict], list[bytes]]:
    """One websocket message of viser's wire format: [8 B size][8 B zstd size][zstd msgpack][buffers]."""
    n_inner = int.from_bytes(raw[:8], "little")
    n_comp = int.from_bytes(raw[8:16], "little")
    inner = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(raw[16 : 16 + n_comp], n_inner))
    return inner["messages"], _buffers(raw, 16 + n_comp, inner["binaryBufferLengths"])


def decode_viser_file(data: bytes) -> tuple[dict, list[bytes]]:
    """A .viser recording: [8 B size] zstd([8 B msgpack size][msgpack][buffers])."""
    inner = zstandard.ZstdDecompressor().decompress(data[8:], int.from_bytes(data[:8], "little"))
    n = int.from_bytes(inner[:8], "little")
    meta = msgspec.msgpack.decode(inner[8 : 8 + n])
    return meta, _buffers(inner, 8 + n, meta["binaryBufferLengths"])


def array_of(placeholder: dict, buffers: list[bytes]) -> np.ndarray:
    return np.frombuffer(buffers[placeholder["__binary_index"]], dtype=placeholder["dtype"])


class Client:
    """A minimal viser client: collects scene node names and the newest `points` of each node."""

    def __init__(self, port: int) -> None:
        from websockets.sync.client import connect

        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.nodes: set[str] = set()
        self.points: dict[str, np.ndarray] = {}
        self.colors: dict[str, list[np.ndarray]] = {}

    def pump(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                raw = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            messages, buffers = decode_wire(raw)
            for m in messages:
                name = m.get("name")
                if name is None:
                    continue
                if m["type"].endswith("Message") and "props" in m:
                    self.nodes.add(name)
                props = m.get("props") or m.get("updates") or {}
                if isinstance(props, dict) and isinstance(props.get("points"), dict):
                    self.points[name] = array_of(props["points"], buffers)
                if isinstance(props, dict) and isinstance(props.get("colors"), dict):
                    self.colors.setdefault(name, []).append(array_of(props["colors"], buffers))

    def close(self) -> None:
        self.ws.close()


@pytest.fixture
def server():
    before = set(threading.enumerate())
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()
    time.sleep(0.3)
    left = [t for t in set(threading.enumerate()) - before if t.is_alive()]
    assert not left, f"threads left after stop: {left}"


def run_into(server, scenario="thesis-asym", t_end_s=0.5, **kw):
    sim = simulate(load_scenario(scenario).with_overrides(t_end_s=t_end_s))
    keep, sink = Keep(), ViserSink(server, **kw)
    for _ in run_to_sinks(sim.info(), sim.frames(), [keep, sink], sim.stats):
        pass
    return sim, keep.frames, sink


def test_serves_page_and_scene_on_loopback(server):
    port = server.get_port()
    assert port > 0
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read(4000).lower()
    client = Client(port)  # connected during the run: it sees the live updates
    try:
        client.pump(0.5)
        sim, frames, sink = run_into(server)
        client.pump(2.0)
    finally:
        client.close()
    assert EXPECTED_NODES <= client.nodes
    last = frames[-1]
    for k in range(2):
        got = client.points[f"/line/cable/span_{k + 1:02d}"].reshape(-1, 2, 3)
        assert np.array_equal(got, polyline_segments(last.cable_xyz[k]).astype(np.float32))
    strings = client.points["/line/strings"].reshape(-1, 2, 3)
    assert np.array_equal(strings, drawing.strings_segments(last).astype(np.float32))
    assert sink.frames_drawn >= 1
    # the run starts slack and ends taut: the client's cable is blue at the end...
    assert frames[0].slack and not last.slack
    assert tuple(client.colors["/line/cable/span_01"][-1][:3]) == drawing.CABLE_RGB
    # ...and red whenever a slack frame is shown (live updates between are latest-wins)
    sink._draw(frames[0])
    assert tuple(np.asarray(sink._cables[0].colors).reshape(-1, 3)[0]) == drawing.SLACK_RGB


def test_listens_on_loopback_only(server):
    psutil = pytest.importorskip("psutil")
    port = server.get_port()
    mine = [c for c in psutil.Process().net_connections(kind="inet") if c.status == "LISTEN" and c.laddr.port == port]
    assert mine and all(c.laddr.ip == "127.0.0.1" for c in mine)


def test_live_view_is_latest_frame_wins(server):
    """As fast as possible with a 5 fps cap: most frames are skipped, the last one is shown."""
    sim, frames, sink = run_into(server, scenario="thesis-8m", t_end_s=3.0, fps=5.0)
    assert len(frames) > 100
    assert sink.frames_drawn < len(frames) // 4
    assert sink._shown is frames[-1]


def test_viser_record_file_holds_every_frame(server, tmp_path):
    path = tmp_path / "run.viser"
    sim, frames, sink = run_into(server, t_end_s=0.8, record_path=path)
    meta, buffers = decode_viser_file(path.read_bytes())
    assert meta["durationSeconds"] == pytest.approx(frames[-1].t_s - frames[0].t_s, abs=1e-9)
    updates = [
        m
        for _, m in meta["messages"]
        if m.get("name") == "/line/cable/span_01" and isinstance((m.get("updates") or {}).get("points"), dict)
    ]
    assert len(updates) == len(frames)
    last = array_of(updates[-1]["updates"]["points"], buffers).reshape(-1, 2, 3)
    assert np.array_equal(last, polyline_segments(frames[-1].cable_xyz[0]).astype(np.float32))
    names = {m.get("name") for _, m in meta["messages"]}
    assert EXPECTED_NODES <= names


def test_exaggeration_scales_motion_about_the_chord():
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=1.0))
    frame = list(sim.frames())[-1]
    x_ref = drawing.chord_x(sim.geometry, frame.cable_xyz.shape[1])
    same = drawing.exaggerate_cable(frame.cable_xyz, x_ref, 1.0)
    assert same is frame.cable_xyz
    big = drawing.exaggerate_cable(frame.cable_xyz, x_ref, 50.0)
    assert np.allclose(big[..., 0] - x_ref, 50.0 * (frame.cable_xyz[..., 0] - x_ref))
    assert np.array_equal(big[..., 1:], frame.cable_xyz[..., 1:])  # heights untouched
    assert big[0, 0, 0] == 0.0 and big[-1, -1, 0] == 2 * sim.geometry.span_m  # end towers hold the cable
    segs = drawing.exaggerate_strings(frame, 50.0)
    delta = frame.string_end_xyz[:, 0] - frame.string_pivot_xyz[:, 0]
    assert np.abs(delta).max() > 0  # the asymmetric case swings its string
    assert np.allclose(segs[:, 1, 0] - segs[:, 0, 0], 50.0 * delta)
    # the exaggerated cable still hangs from the exaggerated clamp, on both sides
    assert np.isclose(big[0, -1, 0], segs[0, 1, 0]) and np.isclose(big[1, 0, 0], segs[0, 1, 0])


def test_gui_controls_move_the_scene(server):
    sim, frames, sink = run_into(server, t_end_s=0.5)
    # "Vertical x" scales the heights of the drawn points (viser's frame scale does not reach the page's children)
    sink._vscale.value = 5.0
    sink._set_vscale()
    towers = np.asarray(sink._static[0][0].points)
    assert np.allclose(towers, drawing.tower_segments(sim.geometry) * [1.0, 1.0, 5.0], atol=1e-3)
    assert sink._ground.position[2] == pytest.approx(5.0 * sim.geometry.ground_z)
    assert np.allclose(sink._cables[0].points, polyline_segments(frames[-1].cable_xyz[0] * [1.0, 1.0, 5.0]), atol=1e-3)
    sink._vscale.value = 1.0
    sink._set_vscale()
    sink._hscale.value = 20.0
    sink._redraw()
    x_ref = drawing.chord_x(sim.geometry, frames[-1].cable_xyz.shape[1])
    want = drawing.exaggerate_cable(frames[-1].cable_xyz, x_ref, 20.0)[0]
    assert np.allclose(sink._cables[0].points, polyline_segments(want), atol=1e-3)
    # after the run the time slider shows a kept frame
    sink._hscale.value = 1.0
    sink._scrub_to(frames[3].t_s)
    assert sink._shown is frames[3]


def test_a_line_of_tension_sections_is_drawn_span_by_span(server):
    """line-sections: 8 spans in 3 sections; the client gets every span's cable at the frame's
    coordinates and the strings of the 5 suspension towers (none at the strain towers)."""
    client = Client(server.get_port())
    try:
        client.pump(0.5)
        sim, frames, sink = run_into(server, scenario="line-sections", t_end_s=1.0)
        client.pump(2.0)
    finally:
        client.close()
    last = frames[-1]
    assert {f"/line/cable/span_{k + 1:02d}" for k in range(8)} <= client.nodes
    for k in range(8):
        got = client.points[f"/line/cable/span_{k + 1:02d}"].reshape(-1, 2, 3)
        assert np.array_equal(got, polyline_segments(last.cable_xyz[k]).astype(np.float32))
    strings = client.points["/line/strings"].reshape(-1, 2, 3)
    assert strings.shape[0] == 5 == len(sim.geometry.string_towers)
    np.testing.assert_allclose(strings[:, 0, 0], sim.geometry.tower_top[sim.geometry.string_towers, 0], rtol=1e-6)
    assert sink._tension.label == "Highest section tension [N]"
