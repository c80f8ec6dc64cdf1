"""Sweep specs: grids, random samples, dotted keys, case ids, and malformed specs (gallop_viz.sweep.spec)."""

from __future__ import annotations

import math
import tomllib
from importlib import resources

import numpy as np
import pytest

from gallop_viz.cli.main import main
from gallop_viz.sweep.spec import case_document, case_id, load_spec, parse_spec, set_dotted
from solver.errors import InputError


def spec_of(tmp_path, text: str):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return load_spec(p)


def test_grid_is_the_product_in_order(tmp_path):
    sp = spec_of(
        tmp_path,
        'base = "thesis-8m"\n[grid]\n"line.sag_m" = { linspace = [6.0, 10.0, 3] }\n"line.span_m" = [300.0, 340.0]\n',
    )
    cases = sp.cases()
    assert sp.n_cases == len(cases) == 6
    got = [(c.values["line.sag_m"], c.values["line.span_m"]) for c in cases]
    want = [(s, L) for s in (6.0, 8.0, 10.0) for L in (300.0, 340.0)]  # last axis fastest
    assert got == want
    assert [c.index for c in cases] == list(range(6))
    assert cases[3].data["line"]["sag_m"] == 8.0 and cases[3].data["line"]["span_m"] == 340.0


def test_logspace_is_geometric(tmp_path):
    sp = spec_of(tmp_path, 'base = "thesis-8m"\n[grid]\n"line.EA_N" = { logspace = [1e6, 1e8, 5] }\n')
    xs = np.array([c.values["line.EA_N"] for c in sp.cases()])
    assert xs[0] == pytest.approx(1e6) and xs[-1] == pytest.approx(1e8)
    np.testing.assert_allclose(xs[1:] / xs[:-1], math.sqrt(10.0), rtol=1e-12)


def test_random_sample_is_seeded_and_in_range(tmp_path):
    text = (
        'base = "gallop-thesis-10ms"\n[random]\ncases = 200\nseed = 7\n'
        '"wind.speed_m_s" = { uniform = [2.0, 20.0] }\n"damping.ratio" = { loguniform = [1e-3, 1e-1] }\n'
        '"wind.aero" = { choice = ["den-hartog-cubic", "iced-crescent-illustrative"] }\n'
    )
    a, b = spec_of(tmp_path, text).cases(), spec_of(tmp_path, text).cases()
    assert len(a) == 200
    assert [c.values for c in a] == [c.values for c in b]  # same seed, same draws
    u = np.array([c.values["wind.speed_m_s"] for c in a])
    r = np.log10([c.values["damping.ratio"] for c in a])
    assert u.min() >= 2.0 and u.max() <= 20.0 and u.max() - u.min() > 15.0
    assert r.min() >= -3.0 and r.max() <= -1.0 and np.mean(r < -2.0) == pytest.approx(0.5, abs=0.15)  # log-uniform
    assert {c.values["wind.aero"] for c in a} == {"den-hartog-cubic", "iced-crescent-illustrative"}
    other = spec_of(tmp_path, text.replace("seed = 7", "seed = 8")).cases()
    assert [c.values for c in other] != [c.values for c in a]


def test_grid_times_random(tmp_path):
    sp = spec_of(
        tmp_path,
        'base = "gallop-thesis-10ms"\n[grid]\n"wind.alpha0_deg" = [30.0, 40.0]\n'
        '[random]\ncases = 3\n"wind.speed_m_s" = { uniform = [5.0, 15.0] }\n',
    )
    cases = sp.cases()
    assert len(cases) == sp.n_cases == 6
    assert [c.values["wind.speed_m_s"] for c in cases[:3]] == [c.values["wind.speed_m_s"] for c in cases[3:]]


def test_case_document_edits_a_copy_and_replaces_exclusive_keys():
    base = tomllib.loads((resources.files("solver.scenario") / "shipped" / "thesis-8m.toml").read_text())
    before = repr(base)
    doc = case_document(base, {"wind.speed_m_s": 5.0, "run.t_end_s": 2.0, "numerics.dt_s": 1e-3})
    assert repr(base) == before
    assert doc["wind"] == {"speed_m_s": 5.0}  # a missing table is created
    assert doc["run"]["t_end_s"] == 2.0 and "t_end_star" not in doc["run"]  # replaces the base's t_end_star
    assert doc["numerics"]["dt_s"] == 1e-3 and "dt_star" not in doc["numerics"]
    d = {"line": {"span_m": 320.0}}
    with pytest.raises(InputError, match="line.span_m is not a table"):
        set_dotted(d, "line.span_m.x", 1.0)


def test_case_id_is_stable_and_follows_the_inputs():
    a = {"line": {"sag_m": 9.0, "span_m": 320.0}, "run": {"t_end_s": 2.0}}
    b = {"run": {"t_end_s": 2.0}, "line": {"span_m": 320.0, "sag_m": 9.0}}  # same content, other order
    assert case_id(a) == case_id(b)
    assert case_id(a) != case_id({**a, "run": {"t_end_s": 2.5}})
    assert len(case_id(a)) == 16


@pytest.mark.parametrize(
    "text, words",
    [
        ('base = "thesis-8m"\nbogus = 1\n[grid]\n"line.sag_m" = [8.0]\n', "unknown key 'bogus'"),
        ('[grid]\n"line.sag_m" = [8.0]\n', "needs base"),
        ('base = "no-such-scenario"\n[grid]\n"line.sag_m" = [8.0]\n', "no-such-scenario"),
        ('base = "thesis-8m"\n', "needs a [grid] or [random]"),
        ('base = "thesis-8m"\n[grid]\n"line.sag_m" = []\n', "grid.line.sag_m"),
        ('base = "thesis-8m"\n[grid]\n"line.sag_m" = { range = [1, 2] }\n', "linspace, logspace, values"),
        ('base = "thesis-8m"\n[grid]\n"line.sag_m" = { linspace = [1.0, 2.0, 0] }\n', "count"),
        ('base = "thesis-8m"\n[grid]\n"line.EA_N" = { logspace = [0.0, 1e7, 3] }\n', "start and stop > 0"),
        ('base = "thesis-8m"\n[grid]\nsag = [8.0]\n', "dotted scenario key"),
        ('base = "thesis-8m"\n[random]\n"line.sag_m" = { uniform = [6.0, 9.0] }\n', "needs cases"),
        ('base = "thesis-8m"\n[random]\ncases = 3\n"line.sag_m" = { uniform = [9.0, 6.0] }\n', "low < high"),
        ('base = "thesis-8m"\n[random]\ncases = 3\n"line.sag_m" = [6.0, 9.0]\n', "uniform, loguniform, choice"),
        ('base = "thesis-8m"\n[overrides]\n"line.sag_m" = 8.0\n[grid]\n"line.sag_m" = [8.0]\n', "given twice"),
        ('base = "thesis-8m"\n[overrides]\n"line.span_m.x" = 1\n[grid]\n"line.sag_m" = [8.0]\n', "not a table"),
        ('base = "thesis-8m"\n[grid]\n"line.sag_m" = { linspace = [1.0, 2.0, 2000000] }\n', "more than"),
        ('base = "thesis-8m"\n[grid\n', "not valid TOML"),
    ],
)
def test_malformed_spec_is_a_one_line_error(tmp_path, capsys, text, words):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=None) as exc:
        load_spec(p)
    assert words in str(exc.value)
    assert main(["sweep", str(p), "--output", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gallop: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert words in err


def test_missing_spec_file_and_bad_workers(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "nope.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(tmp_path / "nope.toml"), "--workers", "0"])
    assert exc.value.code == 2
    assert "--workers must be an integer >= 1" in capsys.readouterr().err


def test_base_path_is_relative_to_the_spec(tmp_path):
    scen = tmp_path / "mine.toml"
    scen.write_text((resources.files("solver.scenario") / "shipped" / "thesis-6m.toml").read_text())
    sp = parse_spec({"base": "mine.toml", "grid": {"line.sag_m": [8.0]}}, tmp_path, str(tmp_path / "s.toml"))
    assert sp.base_name == "mine" and sp.base_source == str(scen)
    assert sp.cases()[0].data["initial"] == {"min_sag_m": 6.0}


def test_output_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "taken").write_text("not a folder")
    p = tmp_path / "s.toml"
    p.write_text(f'base = "thesis-8m"\noutput = "{tmp_path / "taken"}"\n[grid]\n"line.sag_m" = [8.0]\n')
    assert main(["sweep", str(p), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gallop: error: cannot use ") and err.count("\n") == 1
    assert (tmp_path / "taken").read_text() == "not a folder"


def test_sweep_keys_address_tension_sections():
    base = {"line": {"section": [{"spans_m": [300.0], "sag_m": 9.0}, {"spans_m": [280.0, 320.0], "sag_m": 8.0}]}}
    doc = case_document(base, {"line.section[2].tension_N": 20000.0, "wind.speed_m_s": 8.0})
    assert doc["line"]["section"][1] == {"spans_m": [280.0, 320.0], "tension_N": 20000.0}  # sag_m dropped
    assert doc["line"]["section"][0] == base["line"]["section"][0] and doc["wind"] == {"speed_m_s": 8.0}
    assert base["line"]["section"][1]["sag_m"] == 8.0  # the base is untouched
    bad = case_document(base, {"line.section[3].sag_m": 9.0})
    assert "line.section has 2 entries, not [3]" in bad["__error__"]
