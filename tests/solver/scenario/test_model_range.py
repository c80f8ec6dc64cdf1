"""Inputs the reduced model cannot mean get one line with the limit (issue 19, "the model's edges"): a
release far from the supports, a perturbation beyond the span's reach, a static strain no conductor holds,
a line that breaks at rest, a suspension string longer than a quarter span, a wind beyond any storm. Each
failed to be refused before (the run started)."""

import pytest

from gallop_viz.cli.main import main
from tests.solver.scenario.test_bad_input import GOOD, assert_one_line_error, write

WIND = "\n[wind]\nspeed_m_s = 10.0\n[damping]\nratio = 0.01\nfrequency_hz = 0.3\n"


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("factor = 0.9", "min_sag_m = 1000.0", ["1000 m below the supports", "at most 0.25 x span = 75 m"]),
        ("factor = 0.9", "factor = -20.0", ["160 m above the supports", "75 m"]),
        ("factor = 0.9", "factor = 0.9\nperturb_z_m = 200.0", ["perturb_z_m = 200 m", "75 m"]),
        ("sag_m = 8.0", "sag_m = 8.0\nEA_N = 21560.0", ["static strain at the supports", "breaking strain"]),
        ("sag_m = 8.0", "sag_m = 8.0\nrated_strength_N = 5000.0", ["exceeds the conductor's rated strength"]),
        ("sag_m = 8.0", "sag_m = 8.0\nstring_length_m = 1e300", ["string_length_m = 1e+300 m", "75 m"]),
        ("t_end_s = 0.5", "t_end_s = 0.5\n" + WIND.replace("10.0", "1e6"), ["wind.speed_m_s must be <= 100"]),
    ],
)
def test_inputs_outside_the_model_are_refused(tmp_path, capsys, old, new, words):
    text = GOOD.replace(old, new)
    if "[wind]" in new:
        text = text.replace("sag_m = 8.0", "sag_m = 8.0\ndiameter_m = 0.03")
    assert text != GOOD
    code = main(["run", write(tmp_path, text), "--no-progress"])
    _, err = capsys.readouterr()
    assert code == 2
    assert_one_line_error(code, err, *words)


def test_a_strong_storm_on_a_sound_line_still_runs(tmp_path, capsys):
    text = GOOD.replace("sag_m = 8.0", "sag_m = 8.0\ndiameter_m = 0.03") + WIND.replace("10.0", "60.0")
    text = text.replace("t_end_s = 0.5", "t_end_s = 0.2")
    assert main(["run", write(tmp_path, text), "--no-progress"]) == 0
