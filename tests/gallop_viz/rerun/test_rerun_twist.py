"""The twist in Rerun (issue 21), read back from the .rrd: twist/max_deg and twist/mid_deg hold every frame's
twist; the marker at mid-span of span 1 (under the span's entity, so the drawing's scale enlarges it) is the
segment `twist_marker` gives, turned by twist_mid_deg and labelled with it; on a line of several conductors under
the first conductor's span 1; a run without twist logs none of them. Synthetic twist (`with_twist`)."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from gallop_viz.analysis.twist import TWIST_MARKER_M, mid_span_point, twist_marker
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from tests.gallop_viz.analysis.test_twist_summary import with_twist
from tests.gallop_viz.rerun.test_rerun_sink import Keep, read_columns


def _run(tmp_path, scenario: str, twist: bool, t_end_s: float = 1.0):
    sim = simulate(load_scenario(scenario).with_overrides(t_end_s=t_end_s, cells_per_span=20))
    path = tmp_path / f"{scenario}.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id=scenario)
    rec.set_sinks(rr.FileSink(str(path)))
    keep, sink = Keep(), RerunSink(rec, batch=16)
    batches = sim.batches(size=16)
    for _ in run_batches_to_sinks(sim.info(), with_twist(batches) if twist else batches, [keep, sink], sim.stats):
        pass
    return keep, sink, read_columns(path)


def test_twist_series_and_marker_are_the_frames(tmp_path):
    keep, sink, cols = _run(tmp_path, "thesis-asym", twist=True)
    frames = keep.frames
    twist = np.stack([f.twist_deg for f in frames])
    assert [v[0] for v in cols["/twist/max_deg"]["Scalars:scalars"]] == twist[:, 0].tolist()
    assert [v[0] for v in cols["/twist/mid_deg"]["Scalars:scalars"]] == twist[:, 1].tolist()
    strips = cols["/world/span_01/twist"]["LineStrips3D:strips"]
    assert len(strips) == len(frames) > 20
    cable = np.stack([f.cable_xyz for f in frames])
    want = twist_marker(mid_span_point(cable), twist[:, 1]).astype(np.float32)
    got = np.array([s[0] for s in strips], dtype=np.float32)
    np.testing.assert_array_equal(got, want)
    # by hand on one frame: centred on the cable's middle point, 2 m long, windward end up for a nose-up twist
    k = int(np.argmax(twist[:, 1]))
    mid = cable[k, 0, cable.shape[2] // 2]
    assert got[k].mean(axis=0) == pytest.approx(mid, abs=1e-4)
    assert np.linalg.norm(got[k, 1] - got[k, 0]) == pytest.approx(TWIST_MARKER_M, rel=1e-6)
    assert got[k, 0, 1] < got[k, 1, 1] and got[k, 0, 2] > got[k, 1, 2]  # the -y end higher
    rise = np.degrees(np.arctan2(got[k, 0, 2] - got[k, 1, 2], got[k, 1, 1] - got[k, 0, 1]))
    assert rise == pytest.approx(twist[k, 1], abs=1e-3)
    labels = cols["/world/span_01/twist"]["LineStrips3D:labels"]
    assert labels[k] == [f"twist {twist[k, 1]:+.2f} deg"]
    # the marker is under the scaled span entity: the drawing's exaggeration applies to it
    assert "world/span_01" in sink.layout.scaled


def test_a_line_of_several_conductors_marks_the_first_conductor(tmp_path):
    keep, _, cols = _run(tmp_path, "phase-vertical", twist=True, t_end_s=0.5)
    names = [c.name for c in keep.info.geometry.conductors]
    path = f"/world/{names[0]}/span_01/twist"
    strips = cols[path]["LineStrips3D:strips"]
    cable = np.stack([f.cable_xyz for f in keep.frames])
    mid = np.array([f.twist_mid_deg for f in keep.frames])
    want = twist_marker(mid_span_point(cable, 0), mid).astype(np.float32)
    np.testing.assert_array_equal(np.array([s[0] for s in strips], dtype=np.float32), want)
    assert not any(p.endswith("/twist") and p != path for p in cols if p.startswith("/world"))


def test_a_run_without_twist_logs_none(tmp_path):
    _, sink, cols = _run(tmp_path, "thesis-asym", twist=False, t_end_s=0.5)
    assert not [p for p in cols if "twist" in p] and not sink.twist.on


def _views(container):
    import rerun.blueprint as rrb

    for x in container.contents:
        if isinstance(x, (rrb.Horizontal, rrb.Vertical, rrb.Tabs, rrb.Grid)):
            yield from _views(x)
        else:
            yield x


@pytest.mark.parametrize("twist", [True, False])
def test_the_blueprint_plots_the_twist_of_a_run_that_has_it(tmp_path, monkeypatch, twist):
    import gallop_viz.rerun.sink as rerun_sink

    sent = []
    real = rerun_sink.make_blueprint

    def spy(*args, **kw):
        sent.append(real(*args, **kw))
        return sent[-1]

    monkeypatch.setattr(rerun_sink, "make_blueprint", spy)
    _run(tmp_path, "thesis-asym", twist=twist, t_end_s=0.5)
    assert sent  # at the first frame (and at the end when the drawing changed)
    for bp in sent:
        origins = [str(v.origin) for v in _views(bp.root_container)]
        assert ("/twist" in origins) == twist and "/tension" in origins
