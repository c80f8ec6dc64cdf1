"""The compiled kernels are cached on disk: a second process loads them instead of compiling.

Two fresh Python processes run the same small upwind case with NUMBA_CACHE_DIR in a temporary
directory; numba's dispatcher statistics say whether the run loop's kernel was compiled (a cache
miss) or loaded (a hit).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("numba")

PROBE = """
import json
from solver import Simulation, load_scenario
from solver.schemes import upwind_nb
sim = Simulation(load_scenario("thesis-8m").with_overrides(scheme="upwind", cells_per_span=20, t_end_s=0.5))
frames = list(sim.frames())
st = upwind_nb.advance.stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "frames": len(frames), "kernels": sim.scheme.kernels}))
"""


def _probe(cache_dir, extra_env: dict | None = None) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), GALLOP_KERNELS="numba") | (extra_env or {})
    out = subprocess.run(  # run in the cache's folder: `python -c` puts the working folder first on sys.path
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True, cwd=cache_dir.parent
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_loads_the_compiled_kernels_from_the_cache(tmp_path):
    first = _probe(tmp_path)
    assert first["kernels"] == "numba" and first["misses"] >= 1 and first["hits"] == 0
    assert any(tmp_path.rglob("*.nbi")), "no numba cache index written"
    second = _probe(tmp_path)
    assert second["hits"] >= 1 and second["misses"] == 0
    assert second["frames"] == first["frames"]


def test_every_compiled_module_is_stamped():
    """`solver.nb_cache.MODULES` lists exactly the modules with cached compiled functions, and their
    functions are cached through gallop's locators with the stamp of all of them."""
    from pathlib import Path

    from gallop_viz.analysis import galloping_nb
    from solver import nb_cache
    from solver.schemes import upwind_nb

    root = Path(nb_cache.__file__).resolve().parents[1]
    found = {str(p.relative_to(root)) for d in ("solver", "gallop_viz") for p in (root / d).rglob("*.py")
             if "cache=True" in p.read_text() and p.name != "nb_cache.py"}  # fmt: skip
    assert found == set(nb_cache.MODULES)
    for fn in (upwind_nb.advance, galloping_nb.batch_extremes):
        locator = fn._cache._impl.locator
        assert type(locator).__name__.startswith("Gallop")
        assert locator.get_source_stamp()[1] == nb_cache.stamp()


def test_stamp_follows_the_contents(tmp_path):
    from solver import nb_cache

    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    files = frozenset({str(a), str(b)})
    first = nb_cache.stamp(files)
    assert nb_cache.stamp(files) == first
    b.write_text("y = 3  # changed\n")
    assert nb_cache.stamp(files) != first


@pytest.mark.slow
def test_a_changed_module_recompiles_the_modules_that_compile_it_in(tmp_path):
    """A copy of the packages: the upwind run loop is loaded from the cache until another compiled
    module changes (`frame_nb`, which upwind_nb does not define); then it is compiled again."""
    import shutil
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    for d in ("solver", "gallop_viz"):
        shutil.copytree(root / d, tmp_path / "src" / d, ignore=shutil.ignore_patterns("__pycache__"))
    env = {"PYTHONPATH": str(tmp_path / "src")}
    cache = tmp_path / "cache"
    assert _probe(cache, env)["misses"] >= 1
    assert _probe(cache, env)["misses"] == 0
    frame_nb = tmp_path / "src" / "solver" / "frame_nb.py"
    frame_nb.write_text(frame_nb.read_text() + "\n# changed\n")  # (upwind_nb compiles none of it in)
    again = _probe(cache, env)
    assert again["misses"] >= 1 and again["hits"] == 0
