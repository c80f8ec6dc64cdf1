"""numba's disk cache for compiled modules that compile each other's functions in.

numba keys a function's cached machine code (`cache=True`) on its own source file only, but most kernels
here compile in functions of other modules (`ader3_frames_nb.advance_frames` holds
`ader3_source_nb.advance`, `frame_nb.frame_arrays`, ...): edit one of those and the callers' stale code
still loads from the cache (it happened: a sweep timed the old force loop after `_forces` changed).
Importing this module (`solver/__init__` does, first) runs `install()`: it puts locators first in
numba's list that, for the files in `MODULES` only, add a stamp of all of them to each function's
source stamp, so a change to any compiled module recompiles them all once, in the cache directory
numba would have used (NUMBA_CACHE_DIR, the module's __pycache__ or the user's cache). Other files keep
numba's own locators; a NUMBA_CACHE_LOCATOR_CLASSES of the user's wins. `tests/test_kernels_cache.py`
checks that `MODULES` lists every module with cached compiled code.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

#: The modules with `cache=True` compiled functions, relative to the folder holding `solver/`.
MODULES = (
    "gallop_viz/analysis/galloping.py",
    "gallop_viz/analysis/galloping_nb.py",
    "solver/model/forcing_nb.py",
    "solver/run/frame_nb.py",
    "solver/schemes/ader3_frames_nb.py",
    "solver/schemes/ader3_nb.py",
    "solver/schemes/ader3_source_nb.py",
    "solver/schemes/ader_lin_nb.py",
    "solver/schemes/ader_nb.py",
    "solver/schemes/ader_source_nb.py",
    "solver/schemes/kernels.py",
    "solver/schemes/modal_nb.py",
    "solver/schemes/upwind_nb.py",
)
ROOT = Path(__file__).resolve().parents[1]
FILES = frozenset(str(ROOT / m) for m in MODULES)


@lru_cache(maxsize=64)
def _digest(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()


def stamp(files: frozenset[str] = FILES) -> str:
    """A digest of the contents of `files` (each read again only when its mtime or size changed)."""
    h = hashlib.sha1()
    for path in sorted(files):
        try:
            st = os.stat(path)
        except OSError:  # not shipped (an installation without gallop_viz): not part of the stamp
            continue
        h.update(path.encode() + _digest(path, st.st_mtime_ns, st.st_size).encode())
    return h.hexdigest()


def _locator(base: type) -> type:
    class Locator(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            if os.path.abspath(py_file) not in FILES:
                return None
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return (super().get_source_stamp(), stamp())

    Locator.__name__ = Locator.__qualname__ = "Gallop" + base.__name__.lstrip("_")
    return Locator


def install() -> bool:
    """Put the locators in numba's list (once); False where this numba's caching has other names."""
    try:
        from numba.core import caching
    except ImportError:
        return False
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    if impl is None or not isinstance(getattr(impl, "_locator_classes", None), list):
        return False
    if getattr(impl, "_gallop_locators", False):
        return True
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    bases = [getattr(caching, n, None) or getattr(caching, "_" + n, None) for n in names]
    if any(b is None for b in bases):
        return False
    impl._locator_classes = [_locator(b) for b in bases] + impl._locator_classes
    impl._gallop_locators = True
    return True


install()
