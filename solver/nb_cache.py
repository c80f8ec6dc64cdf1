"""numba's disk cache and kernels that call each other: a documented limitation, no patch.

The compiled functions here are cached on disk (`cache=True`, numba's `__pycache__` next to each module, or
NUMBA_CACHE_DIR). numba keys a function's cached machine code on its own source file (and its argument
types) only. The run driver `solver.run.compiled_loop.run` compiles in the step functions passed to it and
the frame builder `solver.run.frame_nb`; a scheme's kernel compiles in `solver.model.physics_nb`. After
editing a module that others compile in, their cached code may be stale: clear the caches
(`find . -name __pycache__ -path '*solver*' -exec rm -r {} +`) or point NUMBA_CACHE_DIR at a new folder.
Released code is not affected (its files do not change after installation).

This module patches nothing (it used to add a stamp of all compiled modules to numba's private cache
locators); it stays importable for the modules that import it first.
"""
