"""Real-time pacing (shared by live runs, replay and the Viser GUI): speed, pause, re-anchoring."""

from __future__ import annotations

import threading
import time

import pytest

from gallop_viz.sinks.pacing import Pacer, PacingSink, parse_speed, speed_label
from solver.errors import InputError


@pytest.mark.parametrize(
    "text, value",
    [("1", 1.0), ("realtime", 1.0), ("x10", 10.0), ("10x", 10.0), ("0.5", 0.5), ("max", None), (" MAX ", None)],
)
def test_parse_speed(text, value):
    assert parse_speed(text) == value


@pytest.mark.parametrize("text", ["0", "-2", "abc", "inf", "nan", ""])
def test_parse_speed_rejects(text):
    with pytest.raises(InputError, match="--speed"):
        parse_speed(text)


def test_speed_labels():
    assert [speed_label(s) for s in (1.0, 10.0, None)] == ["real time", "x10", "as fast as possible"]


def test_as_fast_as_possible_never_waits():
    pacer = Pacer(None)
    start = time.monotonic()
    for k in range(2000):
        pacer.wait_until(k * 10.0)  # 20000 s of simulated time
    assert time.monotonic() - start < 1.0


def test_frames_are_not_shown_before_their_time():
    pacer = Pacer(20.0)  # 1 s simulated = 0.05 s wall
    start = time.monotonic()
    shown = []
    for k in range(11):
        pacer.wait_until(0.1 * k)
        shown.append(time.monotonic() - start)
    for k, wall in enumerate(shown):
        assert wall >= 0.1 * k / 20.0 - 1e-3  # never early
    assert shown[-1] < 2.0


def test_pause_blocks_the_feeder_until_resume_and_does_not_jump():
    pacer = Pacer(1.0)
    pacer.wait_until(0.0)
    pacer.pause()
    done = threading.Event()

    def feed():
        pacer.wait_until(0.05)
        done.set()

    t = threading.Thread(target=feed)
    t.start()
    time.sleep(0.4)
    assert not done.is_set()  # 0.05 s was due long ago, but we are paused
    resumed = time.monotonic()
    pacer.resume()
    t.join(2.0)
    assert done.is_set()
    # re-anchored at the last shown frame (t = 0): t = 0.05 s comes 0.05 s after the resume
    assert time.monotonic() - resumed >= 0.05 - 1e-3


def test_speed_change_reanchors_at_the_last_frame():
    pacer = Pacer(1.0)
    pacer.wait_until(0.0)
    time.sleep(0.2)  # the user watches a while
    pacer.set_speed(100.0)
    start = time.monotonic()
    pacer.wait_until(10.0)  # 10 s simulated at x100 = 0.1 s from the change, not from the start
    assert 0.1 - 1e-3 <= time.monotonic() - start < 1.5


def test_a_replay_that_restarts_does_not_wait_for_the_old_clock():
    pacer = Pacer(10.0)
    pacer.wait_until(0.0)
    pacer.wait_until(1.0)
    start = time.monotonic()
    pacer.wait_until(0.0)  # back to the start: re-anchor, no wait
    assert time.monotonic() - start < 0.05


def test_pacing_sink_waits_on_the_frame_time():
    class Rec:
        def __init__(self):
            self.t = []

        def wait_until(self, t):
            self.t.append(t)

    class F:
        def __init__(self, t):
            self.t_s = t

    rec = Rec()
    sink = PacingSink(rec)
    for t in (0.0, 0.5, 1.0):
        sink.write(F(t))
    assert rec.t == [0.0, 0.5, 1.0]
