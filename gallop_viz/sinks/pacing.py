"""Real-time pacing: show simulated time at a chosen speed, with pause.

    pacer = Pacer(speed=1.0)          # 1.0 = real time, 10.0 = ten times faster, None = as fast as possible
    for frame in frames:
        pacer.wait_until(frame.t_s)   # sleeps until the wall clock catches up with t_s / speed
        show(frame)

The pacer is shared by whoever feeds frames (a live run through `PacingSink`, or a replay of a
recording) and whoever controls playback (the Viser GUI's play/pause and speed). It is
thread-safe: `set_speed` and `pause`/`resume` may come from another thread at any time; the
clock is re-anchored so a change never makes the picture jump.
"""

from __future__ import annotations

import math
import threading
import time

from gallop_viz.sinks.base import Sink
from solver import Frame
from solver.errors import InputError

#: Longest single sleep [s]: keeps Ctrl-C responsive and picks up speed changes quickly.
_TICK_S = 0.1


def parse_speed(text: str) -> float | None:
    """'1' / 'realtime' -> 1.0; '10' / 'x10' / '10x' -> 10.0; '0.5' -> 0.5; 'max' -> None (no pacing)."""
    t = text.strip().lower()
    if t == "max":
        return None
    if t in ("realtime", "real", "real-time"):
        return 1.0
    t = t.removeprefix("x").removesuffix("x")
    try:
        value = float(t)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"--speed must be a number > 0 (1 = real time, 10 = ten times faster) or 'max', got {text!r}")
    return value


def speed_label(speed: float | None) -> str:
    """Human text for a speed: 'real time', 'x10', 'as fast as possible'."""
    if speed is None:
        return "as fast as possible"
    if speed == 1.0:
        return "real time"
    return f"x{speed:g}"


class Pacer:
    """Maps simulated time to wall time: frame at t_s is due at wall0 + (t_s - sim0) / speed."""

    def __init__(self, speed: float | None = 1.0, clock=time.monotonic) -> None:
        self._speed = speed
        self._clock = clock
        self._lock = threading.Condition()
        self._paused = False
        self._anchor: tuple[float, float] | None = None  # (wall0, sim0)
        self._last_sim: float | None = None

    # -- control (any thread) -------------------------------------------------------------------
    @property
    def speed(self) -> float | None:
        return self._speed

    @property
    def paused(self) -> bool:
        return self._paused

    def set_speed(self, speed: float | None) -> None:
        with self._lock:
            self._speed = speed
            self._reanchor()
            self._lock.notify_all()

    def pause(self) -> None:
        with self._lock:
            self._paused = True
            self._lock.notify_all()

    def resume(self) -> None:
        with self._lock:
            self._paused = False
            self._reanchor()
            self._lock.notify_all()

    def _reanchor(self) -> None:
        # Continue from the last shown frame at the current wall time.
        self._anchor = None if self._last_sim is None else (self._clock(), self._last_sim)

    # -- the feeding thread ---------------------------------------------------------------------
    def wait_until(self, t_s: float) -> None:
        """Block while paused and until the frame at simulated time `t_s` is due.

        Returns at once at speed None (as fast as possible) unless paused. A frame earlier than the
        last one (a replay restarted) re-anchors the clock instead of waiting."""
        with self._lock:
            while True:
                if self._paused:
                    self._lock.wait(_TICK_S)
                    continue
                if self._speed is None:
                    break
                if self._anchor is None or (self._last_sim is not None and t_s < self._last_sim):
                    self._anchor = (self._clock(), t_s)
                wall0, sim0 = self._anchor
                due = wall0 + (t_s - sim0) / self._speed
                left = due - self._clock()
                if left <= 0:
                    break
                self._lock.wait(min(left, _TICK_S))
            self._last_sim = t_s


class PacingSink(Sink):
    """A sink that only waits: placed before the live viewers in a run's sink list, it makes them
    show each frame at its due time. Sinks before it (CSV, recordings) are never delayed."""

    paces = True  # the viewers after it get a batch frame by frame, each when it is due

    def __init__(self, pacer: Pacer) -> None:
        self.pacer = pacer

    def write(self, frame: Frame) -> None:
        self.pacer.wait_until(frame.t_s)
