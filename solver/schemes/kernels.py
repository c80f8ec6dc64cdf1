"""Choice of the kernels that run a scheme's step: plain numpy (the reference) or numba (compiled).

    GALLOP_KERNELS=numpy    the numpy code in each scheme's module (always available)
    GALLOP_KERNELS=numba    the compiled kernels in `*_nb.py` (default when numba imports)

The choice is read when a scheme is built (`choice()`), so a test can build both side by side. The
compiled kernels follow the numpy code operation by operation, without `fastmath`, so the two agree
to round-off (the order of a few sums differs); `tests/test_kernels*.py` checks it for every scheme.
Compiled code is cached on disk (`cache=True`, numba's `__pycache__` next to the module), so only the
first run on a machine pays the compilation.
"""

from __future__ import annotations

import os
from functools import cache

from solver.errors import InputError

ENV = "GALLOP_KERNELS"
CHOICES = ("numpy", "numba")


@cache
def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def choice() -> str:
    """The kernels to use: $GALLOP_KERNELS, else numba when it imports, else numpy."""
    value = os.environ.get(ENV, "").strip().lower()
    if not value:
        return "numba" if numba_available() else "numpy"
    if value not in CHOICES:
        raise InputError(f"{ENV} must be one of {', '.join(CHOICES)}, got {value!r}")
    if value == "numba" and not numba_available():
        raise InputError(f"{ENV}=numba but numba is not installed (pip install numba)")
    return value
