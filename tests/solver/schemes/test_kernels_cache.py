"""The compiled kernels are cached on disk: a second process loads them instead of compiling.

Two fresh Python processes run the same small upwind case with NUMBA_CACHE_DIR in a temporary
directory; numba's dispatcher statistics say whether the run driver's upwind entry (`compiled_loop._upwind`:
`run` specialised on the upwind step) was compiled (a cache miss) or loaded (a hit).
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
from solver.run import compiled_loop
sim = Simulation(load_scenario("thesis-8m").with_overrides(scheme="upwind", cells_per_span=20, t_end_s=0.5))
frames = list(sim.frames())
st = compiled_loop._upwind.stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "frames": len(frames), "kernels": sim.scheme.kernels}))
"""


def _probe(cache_dir) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), GALLOP_KERNELS="numba")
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
