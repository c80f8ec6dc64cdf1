"""Headless screenshots of the live viewers, for a person to look at (and for the slow test).

    python bench/screenshots.py [--out DIR] [--scenario thesis-asym] [--t 3.0]

writes DIR/viser.png (the Viser page in headless Chromium, taken live through the DevTools
protocol while the run streams), DIR/rerun_native.png (the native Rerun viewer, headless with
Mesa's Vulkan software renderer, on the run's .rrd with the default blueprint) and
DIR/rerun_web.png (the Rerun web viewer served on loopback, in headless Chromium).
Needs the Debian packages `chromium` and `mesa-vulkan-drivers`; a missing one skips its picture
with the reason. Takes ~30-60 s on 2 cores. Everything binds 127.0.0.1.
"""

from __future__ import annotations

import argparse
import base64
import json
import logging
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RERUN_BIN = Path(sys.executable).with_name("rerun")


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def vulkan_available() -> bool:
    """Mesa's software Vulkan driver (lavapipe) is what the headless native viewer renders with."""
    icd = Path("/usr/share/vulkan/icd.d")
    return icd.is_dir() and any("lvp" in p.name for p in icd.iterdir())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _kill_group(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


class Chromium:
    """Headless Chromium with the DevTools protocol on loopback; `screenshot(path)` grabs the page
    as it is now (real time: the page's websocket keeps streaming)."""

    def __init__(self, url: str, size: tuple[int, int] = (1600, 900)) -> None:
        exe = chromium_path()
        if exe is None:
            raise RuntimeError("chromium is not installed (apt-get install chromium)")
        self._profile = tempfile.mkdtemp(prefix="gallop-chromium-")
        args = [
            exe,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--ignore-gpu-blocklist",
            "--enable-webgl",
            "--no-first-run",
            "--no-default-browser-check",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            f"--user-data-dir={self._profile}",
            f"--window-size={size[0]},{size[1]}",
            url,
        ]
        self.proc = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, start_new_session=True)
        self.devtools_port = self._read_port()
        # Keep draining stderr so Chromium never blocks on a full pipe.
        threading.Thread(target=self.proc.stderr.read, daemon=True).start()
        self._ws = None

    def _read_port(self) -> int:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            line = self.proc.stderr.readline().decode(errors="replace")
            m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
            if m:
                return int(m.group(1))
            if not line and self.proc.poll() is not None:
                break
        self.close()
        raise RuntimeError("chromium did not start its DevTools endpoint")

    def _page_ws(self):
        from websockets.sync.client import connect

        if self._ws is None:
            with urllib.request.urlopen(f"http://127.0.0.1:{self.devtools_port}/json/list", timeout=10) as r:
                targets = json.load(r)
            page = next(t for t in targets if t.get("type") == "page")
            self._ws = connect(page["webSocketDebuggerUrl"], max_size=64 * 1024 * 1024)
            self._id = 0
        return self._ws

    def call(self, method: str, **params) -> dict:
        ws = self._page_ws()
        self._id += 1
        ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(ws.recv(timeout=60))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def evaluate(self, expression: str):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True).get("result", {}).get("value")

    def screenshot(self, path: str | Path) -> Path:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        path = Path(path)
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        if self._ws is not None:
            self._ws.close()
            self._ws = None
        _kill_group(self.proc)
        shutil.rmtree(self._profile, ignore_errors=True)


def viser_screenshot(scenario: str, out: Path, t_shot_s: float = 3.0, speed: float = 1.0) -> list[Path]:
    """Run `scenario` at `speed` into a Viser scene and photograph the page in Chromium once the
    simulation has reached `t_shot_s`: the whole line (`out`), then a close-up of the middle
    tower and its string (`out` with suffix `_tower`)."""
    import viser

    from gallop_viz.sinks import drawing
    from gallop_viz.sinks.base import run_to_sinks
    from gallop_viz.sinks.pacing import Pacer, PacingSink
    from gallop_viz.viser.sink import ViserSink
    from solver import Simulation, load_scenario

    sim = Simulation(load_scenario(scenario).with_overrides(t_end_s=t_shot_s + 0.5))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    browser = None
    try:
        pacer = Pacer(None)
        sink = ViserSink(server, pacer=pacer)
        # frame by frame (the per-frame form of run_batches_to_sinks): the run waits for the page below
        frames = run_to_sinks(sim.info(), sim.frames(), [PacingSink(pacer), sink], sim.stats)
        next(frames)  # the scene is built and frame 0 drawn; the run waits here for the page
        browser = Chromium(f"http://127.0.0.1:{server.get_port()}/")
        deadline = time.monotonic() + 60
        while not server.get_clients() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(4.0)  # the page loads its scene and compiles shaders (software WebGL)
        pacer.set_speed(speed)
        for f in frames:
            if f.t_s >= t_shot_s:
                break
        time.sleep(1.5)  # the last updates reach the page
        browser.screenshot(out)
        eye, target = drawing.tower_close_up(sim.geometry)
        for client in server.get_clients().values():
            client.camera.look_at = target
            client.camera.position = eye
        time.sleep(2.0)
        close = browser.screenshot(out.with_name(out.stem + "_tower.png"))
        frames.close()
        return [out, close]
    finally:
        if browser is not None:
            browser.close()
        server.stop()


def write_rrd(scenario: str, path: Path) -> None:
    import rerun as rr

    from gallop_viz.rerun.sink import RerunSink
    from gallop_viz.sinks.base import run_batches_to_sinks
    from solver import Simulation, load_scenario

    sim = Simulation(load_scenario(scenario))
    rec = rr.RecordingStream("gallop", recording_id=f"screenshot-{scenario}")
    rec.set_sinks(rr.FileSink(str(path)))
    for _ in run_batches_to_sinks(sim.info(), sim.batches(), [RerunSink(rec)], sim.stats):
        pass


def _retry(call, timeout_s: float = 10.0):
    """The viewer answers `open` before the recording is active: retry until it is."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return call()
        except ConnectionError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)


def rerun_native_screenshot(rrd: Path, out: Path, t_s: float, scenario: str, size: str = "1600x900") -> list[Path]:
    """Open `rrd` in a headless native viewer (Vulkan software renderer), move the time cursor to
    `t_s` on sim_time and save a screenshot (`out`); then the same with a blueprint whose camera
    is close to the middle tower (`out` with suffix `_tower`)."""
    from rerun.experimental import ViewerClient

    from gallop_viz.sinks import drawing
    from solver import Simulation, load_scenario

    port = free_port()
    proc = subprocess.Popen(
        [str(RERUN_BIN), "--headless", "--renderer", "vulkan", "--bind", "127.0.0.1", "--port", str(port)]
        + ["--window-size", size],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        client = None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                client.get_state()
                break
            except Exception:
                client = None
                time.sleep(0.3)
        if client is None:
            raise RuntimeError("the headless Rerun viewer did not start")
        client.open(str(rrd))
        _retry(lambda: client.set_time("sim_time", duration=t_s, play_state="paused"))
        time.sleep(2.0)
        client.save_screenshot(str(out))
        eye, target = drawing.tower_close_up(Simulation(load_scenario(scenario)).geometry)
        bp = client.get_blueprint(of="recording")
        for value in bp.blueprint.values():
            if "EyeControls3D" in value:
                value["EyeControls3D"].update(position=list(eye), look_target=list(target))
        client.set_blueprint(bp.blueprint, store_id=bp.store_id)
        _retry(lambda: client.set_time("sim_time", duration=t_s, play_state="paused"))
        time.sleep(2.0)
        close = out.with_name(out.stem + "_tower.png")
        client.save_screenshot(str(close))
        return [out, close]
    finally:
        _kill_group(proc)


def rerun_web_screenshot(rrd: Path, out: Path, wait_s: float = 15.0, ready=None) -> Path:
    """Serve the Rerun web viewer on loopback for `rrd` (via gallop's own helper) and photograph
    it in Chromium after `wait_s`, or as soon as `ready(png_path)` says the picture is complete
    (checked every 2 s, for at most 3 x wait_s)."""
    from gallop_viz.cli.live import RerunWebViewer

    web = RerunWebViewer(grpc_url=None, web_port=free_port(), rrd_url=str(rrd))
    browser = None
    try:
        browser = Chromium(web.url)
        if ready is None:
            time.sleep(wait_s)
            return browser.screenshot(out)
        deadline = time.monotonic() + 3 * wait_s
        while True:
            time.sleep(2.0)
            browser.screenshot(out)
            if ready(out) or time.monotonic() > deadline:
                return out
    finally:
        if browser is not None:
            browser.close()
        web.close()


def _timed(make) -> None:
    t0 = time.perf_counter()
    paths = make()
    paths = paths if isinstance(paths, list) else [paths]
    print(f"{', '.join(str(p) for p in paths)} ({time.perf_counter() - t0:.1f} s)")


def main(argv: list[str] | None = None) -> int:
    # A browser closing its speculative connections makes the websocket server log tracebacks.
    logging.getLogger("websockets").setLevel(logging.CRITICAL)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="screenshots", help="output folder (default ./screenshots)")
    ap.add_argument("--scenario", default="thesis-asym", help="scenario (default thesis-asym: strings swing)")
    ap.add_argument("--t", type=float, default=3.0, help="simulated time of the pictures [s]")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if chromium_path() is None:
        print("skip viser.png and rerun_web.png: chromium is not installed (apt-get install chromium)")
    else:
        _timed(lambda: viser_screenshot(args.scenario, out / "viser.png", args.t))
    rrd = out / f"{args.scenario}.rrd"
    write_rrd(args.scenario, rrd)
    if not vulkan_available():
        print("skip rerun_native.png: no Vulkan software driver (apt-get install mesa-vulkan-drivers)")
    else:
        _timed(lambda: rerun_native_screenshot(rrd, out / "rerun_native.png", args.t, args.scenario))
    if chromium_path() is not None:
        _timed(lambda: rerun_web_screenshot(rrd, out / "rerun_web.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
