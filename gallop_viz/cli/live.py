"""`gallop run` options for live viewing and viewer recordings (a RUN_OPTION_MODULES plugin).

    gallop run SCENARIO --viewer rerun      native Rerun viewer where there is a display, else the
                                            Rerun web viewer served on 127.0.0.1 (URL printed)
    gallop run SCENARIO --viewer viser      a Viser scene on http://127.0.0.1:8080 (or --port)
    gallop run SCENARIO --rrd out.rrd       save a Rerun recording (with or without a viewer)
    ... --speed 10 | --speed max            pacing: live views default to real time
    ... --viser-record run.viser            a .viser playback file of the scene

After a run with a live view the viewer stays up until Ctrl-C (or SIGTERM); `--close-when-done`
ends at once. `open_session(args, info)` is the same machinery for other commands (replay):
it returns a `LiveSession` whose `sinks` take the frames and whose `finish()` waits and closes.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
import uuid
from pathlib import Path

from gallop_viz.cli.argtypes import int_at_least
from gallop_viz.sinks.base import Sink
from gallop_viz.sinks.pacing import Pacer, PacingSink, parse_speed, speed_label
from solver import RunInfo, RunStats
from solver.errors import InputError

RERUN_BIN = Path(sys.executable).with_name("rerun")
VISER_PORT = 8080
RERUN_WEB_PORT = 9090
RERUN_GRPC_PORT = 9876


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    add_viewer_arguments(parser)
    g = parser.add_argument_group("viewer recordings")
    g.add_argument("--rrd", metavar="PATH", help="save a Rerun recording (.rrd); open it with `rerun PATH`")
    g.add_argument("--viser-record", metavar="PATH", help="save a .viser playback file of the 3-D scene")
    g.add_argument(
        "--rerun-every",
        type=int_at_least("--rerun-every", 1),
        metavar="K",
        default=1,
        help="send every K-th frame to Rerun (default 1: all)",
    )
    g.add_argument(
        "--exaggerate",
        type=exaggeration,
        metavar="auto|K",
        help="Rerun: draw heights and the motion across the line K times (K >= 1; the data and plots stay "
        "true); default auto: the largest displacement from rest drawn as 1/10 of the span",
    )


def exaggeration(text: str) -> float | str:
    """`--exaggerate`: "auto" or a finite factor >= 1."""
    if text == "auto":
        return text
    try:
        k = float(text)
    except ValueError:
        k = float("nan")
    if not (k >= 1.0 and k < float("inf")):
        raise argparse.ArgumentTypeError(f"--exaggerate must be auto or a number >= 1, got {text!r}")
    return k


def add_viewer_arguments(parser: argparse.ArgumentParser) -> None:
    """--viewer, --port, --speed, --web, --close-when-done (shared with other commands)."""
    g = parser.add_argument_group("live viewing")
    g.add_argument("--viewer", choices=("rerun", "viser"), help="watch the line in Rerun or in a Viser scene")
    g.add_argument(
        "--port",
        type=int,
        metavar="P",
        help=f"HTTP port on 127.0.0.1 (viser default {VISER_PORT}, rerun web viewer default {RERUN_WEB_PORT})",
    )
    g.add_argument(
        "--speed",
        metavar="X|max",
        help="simulated seconds per wall second: 1 = real time (default with a viewer), 10, ..., "
        "or max = as fast as possible (default without a viewer)",
    )
    g.add_argument("--web", action="store_true", help="rerun: serve the web viewer even where a display exists")
    g.add_argument("--close-when-done", action="store_true", help="do not keep the viewer up after the run")


# -- helpers ---------------------------------------------------------------------------------------
def has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def port_is_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pick_port(asked: int | None, default: int, what: str) -> int:
    """The user's port (an error if it is busy), else the default, else any free port."""
    if asked is not None:
        if not 1 <= asked <= 65535:
            raise InputError(f"--port must be between 1 and 65535, got {asked}")
        if not port_is_free(asked):
            raise InputError(f"--port {asked}: the port is in use on 127.0.0.1 ({what}); choose another")
        return asked
    return default if port_is_free(default) else free_port()


def _output_path(option: str, text: str) -> Path:
    path = Path(text)
    if path.is_dir():
        raise InputError(f"{option} {text} is a directory, give a file name")
    if not path.parent.exists():
        raise InputError(f"{option} {text}: folder {path.parent} does not exist")
    return path


def _wait_http(url: str, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return True
        except OSError:
            time.sleep(0.2)
    return False


def _wait_tcp(port: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return True
        except OSError:
            time.sleep(0.2)
    return False


def _stop_group(proc: subprocess.Popen) -> None:
    """Stop a process started in its own session, with everything it started (the `rerun`
    console script is a wrapper around the real binary)."""
    if proc.poll() is not None:
        return
    import signal

    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(5)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


class RerunWebViewer:
    """The Rerun web viewer (HTML + wasm) served by the `rerun` binary on 127.0.0.1:`web_port`,
    opening `grpc_url` (a live gRPC server) or `rrd_url` (a file, served by the same process on
    `grpc_port`). `rr.serve_web_viewer` would bind all interfaces, hence the binary with --bind."""

    def __init__(
        self, grpc_url: str | None, web_port: int, rrd_url: str | None = None, grpc_port: int | None = None
    ) -> None:
        target = grpc_url or rrd_url
        args = [str(RERUN_BIN), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web_port)]
        if grpc_url is None:
            grpc_port = grpc_port or free_port()
            args += ["--port", str(grpc_port)]
            grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        self.proc = subprocess.Popen(
            [*args, target],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.base_url = f"http://127.0.0.1:{web_port}"
        self.url = f"{self.base_url}/?url={urllib.parse.quote(grpc_url, safe='')}"
        if not _wait_http(self.base_url + "/", 30):
            self.close()
            raise RuntimeError(f"the Rerun web viewer did not start on port {web_port}")

    def close(self) -> None:
        _stop_group(self.proc)


def _start_native_viewer(port: int) -> subprocess.Popen | None:
    """Start a native Rerun viewer listening on 127.0.0.1:port (or reuse one already there).
    It outlives gallop: the user closes its window."""
    if _wait_tcp(port, 0.2):
        return None
    proc = subprocess.Popen(
        [str(RERUN_BIN), "--bind", "127.0.0.1", "--port", str(port), "--expect-data-soon"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 20
    while proc.poll() is None and time.monotonic() < deadline:
        if _wait_tcp(port, 0.5):
            return proc
    _stop_group(proc)
    raise InputError("the native Rerun viewer did not start (no display?); use --web to get a browser URL")


# -- the session -----------------------------------------------------------------------------------
class _EndWatch(Sink):
    """Last sink of a session: notes how the run ended."""

    def __init__(self, session: LiveSession) -> None:
        self.session = session

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        self.session.interrupted = isinstance(error, KeyboardInterrupt)


class LiveSession:
    """Viewers and recorders opened for one run: `sinks` to feed, `finish()` to keep the live
    views up until Ctrl-C (unless asked not to) and then close everything."""

    def __init__(self) -> None:
        self.sinks: list[Sink] = []
        self.urls: list[str] = []
        self.keep_open = False
        self.interrupted = False
        self._closers: list = []
        self._done = False

    def finish(self) -> None:
        if self._done:
            return
        self._done = True
        try:
            if self.keep_open and not self.interrupted:
                where = ", ".join(self.urls) or "the viewer"
                print(f"viewer       run finished; {where} stays up - press Ctrl-C to quit", flush=True)
                while True:
                    time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            for close in reversed(self._closers):
                try:
                    close()
                except Exception as exc:  # closing must go on; say what failed
                    sys.stderr.write(f"gallop: warning: closing a viewer failed: {exc}\n")


def open_session(args: argparse.Namespace, info: RunInfo, record: bool = True) -> LiveSession:
    """Build the sinks the options ask for. Checks every option before opening anything."""
    session = LiveSession()
    viewer = getattr(args, "viewer", None)
    rrd = getattr(args, "rrd", None) if record else None
    viser_record = getattr(args, "viser_record", None) if record else None
    every = getattr(args, "rerun_every", 1)
    rrd_path = _output_path("--rrd", rrd) if rrd else None
    viser_path = _output_path("--viser-record", viser_record) if viser_record else None
    if args.speed is not None:
        speed = parse_speed(args.speed)
    else:
        speed = 1.0 if viewer else None
    if args.port is not None and viewer is None:
        raise InputError("--port needs --viewer rerun or --viewer viser")
    if getattr(args, "exaggerate", None) is not None and viewer != "rerun" and rrd_path is None:
        raise InputError("--exaggerate is for the Rerun drawing: give it with --viewer rerun or --rrd")
    pacer = Pacer(speed)
    if speed is not None or viewer == "viser":  # the Viser GUI may change the speed or pause later
        session.sinks.append(PacingSink(pacer))
    try:
        if viewer == "viser" or viser_path is not None:
            _open_viser(session, args, info, pacer, viser_path, live=viewer == "viser")
        if viewer == "rerun" or rrd_path is not None:
            _open_rerun(session, args, rrd_path, every, live=viewer == "rerun")
    except BaseException:
        session.finish()
        raise
    session.keep_open = bool(viewer) and not args.close_when_done and session.keep_open
    session.sinks.append(_EndWatch(session))
    if viewer:
        print(f"viewer       {viewer} at {speed_label(speed)}: {', '.join(session.urls)}", flush=True)
    return session


def _open_viser(session: LiveSession, args, info: RunInfo, pacer: Pacer, path: Path | None, live: bool) -> None:
    import viser

    from gallop_viz.viser.sink import ViserSink

    port = _pick_port(args.port, VISER_PORT, "viser") if live else 0
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    session._closers.append(server.stop)
    session.sinks.append(ViserSink(server, pacer=pacer if live else None, record_path=path))
    if live:
        session.urls.append(f"http://127.0.0.1:{server.get_port()}/")
        session.keep_open = True


def _open_rerun(session: LiveSession, args, rrd_path: Path | None, every: int, live: bool) -> None:
    """RerunSink in this process on one recording stream: a file (`--rrd`) and/or a live viewer -
    the native one where there is a display (started on 127.0.0.1 unless one listens there), else
    the web viewer, whose gRPC server keeps serving after the run until the session closes."""
    import rerun as rr

    from gallop_viz.rerun.sink import RerunSink

    rec = rr.RecordingStream("gallop", recording_id=str(uuid.uuid4()))
    sinks = [rr.FileSink(str(rrd_path))] if rrd_path is not None else []
    close_on_end = True
    if live and has_display() and not getattr(args, "web", False):
        port = args.port or RERUN_GRPC_PORT
        proc = _start_native_viewer(port)
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
        session.urls.append("native Rerun viewer" + (" (started)" if proc else f" on port {port}"))
    elif live:  # never rr.spawn() here: without a display it blocks, then fails (VIZ-NOTES)
        web_port = _pick_port(args.port, RERUN_WEB_PORT, "rerun web viewer")
        free = port_is_free(RERUN_GRPC_PORT) and RERUN_GRPC_PORT != web_port
        server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=RERUN_GRPC_PORT if free else free_port())
        web = RerunWebViewer(grpc_url=server.uri, web_port=web_port)
        session._closers.append(web.close)
        session.urls.append(web.url)
        session.keep_open = True
        sinks.append(server)
        session._closers.append(rec.disconnect)
        close_on_end = False
    try:
        rec.set_sinks(*sinks)
    except RuntimeError as exc:  # the file could not be created (Rerun says why)
        what = f"--rrd {rrd_path}" if rrd_path is not None else "--viewer rerun"
        raise InputError(f"{what}: {str(exc).splitlines()[0]}") from None
    exaggerate = getattr(args, "exaggerate", None) or "auto"
    sink = RerunSink(rec, every=every, close_on_end=close_on_end, exaggerate=exaggerate)
    session.sinks.append(sink)
    if rrd_path is not None:
        session.sinks.append(_RrdNote(rrd_path, sink))


class _RrdNote(Sink):
    """Names the .rrd file, its frames and size once the run is over (`wait`, before the summary)."""

    def __init__(self, path: Path, sink) -> None:
        self.path, self.sink, self.said = path, sink, False

    def wait(self) -> None:
        if not self.said and self.path.exists():
            self.said = True
            problem = rrd_problem(self.path)
            if problem is not None:  # Rerun's writer failed (it logged why): say so, not that N frames are in it
                from gallop_viz.sinks.base import OutputError

                raise OutputError(f"--rrd {self.path}: the file is not complete ({problem})")
            print(f"rrd          {self.path} ({self.sink.logged} frames, {self.path.stat().st_size / 1e6:.2f} MB)")


def rrd_problem(path: Path) -> str | None:
    """Why a finished .rrd file is not complete (Rerun's reader fails on it, or it has no footer: its writer
    never finished it, e.g. on a full disk), or None. The reader reads the footer only (~2 ms)."""
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            RrdReader(str(path)).recordings()
        except (RuntimeError, OSError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            return _full_disk(path) or reason
    if any("no footer" in str(w.message) for w in caught):
        return _full_disk(path) or "no footer: the Rerun writer did not finish it (its messages above say why)"
    return None


def _full_disk(path: Path) -> str | None:
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return None
    return os.strerror(28) if st.f_bavail * st.f_frsize < 1 << 20 else None


def make_sinks(args: argparse.Namespace, info: RunInfo) -> list[Sink]:
    """The plugin hook of `gallop run`: the session's sinks. `after_run` waits and closes them."""
    session = open_session(args, info)
    args._live_sessions = [*getattr(args, "_live_sessions", []), session]
    return session.sinks


def after_run(args: argparse.Namespace) -> None:
    """The plugin hook called once the summary is printed: keep the viewers up until Ctrl-C
    (unless the run was interrupted or --close-when-done), then close them."""
    for session in getattr(args, "_live_sessions", []):
        session.finish()
