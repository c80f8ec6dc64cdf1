"""numba's disk cache, keyed on the sources of every compiled module.

numba caches a compiled function on disk (`cache=True`) keyed on its own source file only, but gallop's
kernels compile each other in: the run driver `solver.run.compiled_loop.run` takes a scheme's step, and
every kernel calls `solver.model.physics_nb`. After an edit to one of those (a `git pull` in an editable
install), the callers' stale machine code would still load. So, before numba is imported, `install()`
(run by `import solver`) points numba's documented `NUMBA_CACHE_DIR` at a folder named by a digest of
every compiled module's source (`~/.cache/gallop/numba-<digest>`, or under $XDG_CACHE_HOME): any change to
any of them starts a fresh cache, and unchanged code loads what an earlier process compiled. A
NUMBA_CACHE_DIR of the user's wins. Folders of older sources are left for the user to delete.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

#: The folder holding `solver/` and `gallop_viz/`.
ROOT = Path(__file__).resolve().parents[1]
#: Where the compiled modules live (each file with `cache=True` in it counts).
FOLDERS = ("solver", "gallop_viz")


def compiled_modules(root: Path = ROOT) -> list[Path]:
    """The modules with cached compiled functions, in a fixed order."""
    files = (p for d in FOLDERS for p in sorted((root / d).rglob("*.py")))
    return [p for p in files if p.name != "nb_cache.py" and "cache=True" in p.read_text("utf-8")]


def digest(root: Path = ROOT) -> str:
    """A digest of the compiled modules' sources (their paths relative to root, and contents)."""
    h = hashlib.sha1()
    for p in compiled_modules(root):
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "gallop" / f"numba-{digest()}"


def install() -> str | None:
    """Set NUMBA_CACHE_DIR for this process (unless the user set it); the folder, or None if the user's
    setting stands. Where numba is already imported, its `config.CACHE_DIR` is set too."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    folder = str(cache_dir())
    os.environ["NUMBA_CACHE_DIR"] = folder
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = folder
    return folder


install()
