"""numba's cache folder is keyed on the compiled modules' sources: an edit to any of them (one that others
compile in, say) gives a new folder, so stale machine code never loads; the user's NUMBA_CACHE_DIR wins."""

import os
import subprocess
import sys

from solver import nb_cache


def _tree(root, physics="def tension(): return 1\n"):
    for d in nb_cache.FOLDERS:
        (root / d).mkdir(parents=True, exist_ok=True)
    (root / "solver" / "physics_nb.py").write_text("@njit(cache=True)\n" + physics)
    (root / "solver" / "driver.py").write_text("@njit(cache=True)\ndef run(): pass\n")
    (root / "solver" / "plain.py").write_text("x = 1\n")
    (root / "gallop_viz" / "trails.py").write_text("@njit(cache=True)\ndef f(): pass\n")


def test_digest_follows_every_compiled_module_and_only_them(tmp_path):
    _tree(tmp_path)
    names = [p.name for p in nb_cache.compiled_modules(tmp_path)]
    assert sorted(names) == ["driver.py", "physics_nb.py", "trails.py"]
    before = nb_cache.digest(tmp_path)
    (tmp_path / "solver" / "plain.py").write_text("x = 2\n")  # not compiled: same cache
    assert nb_cache.digest(tmp_path) == before
    _tree(tmp_path, physics="def tension(): return 2\n")  # a callee changed: a new cache for all
    assert nb_cache.digest(tmp_path) != before


def test_the_process_uses_the_keyed_folder_unless_the_user_sets_one(tmp_path):
    probe = "import solver, numba, os; print(os.environ['NUMBA_CACHE_DIR']); print(numba.config.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    lines = out.stdout.split()
    assert lines[0] == lines[1] == str(tmp_path / "gallop" / f"numba-{nb_cache.digest()}")
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(tmp_path / "mine")] * 2
