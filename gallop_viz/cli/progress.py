"""What `gallop run` shows on stderr while it works: a progress bar (tqdm) that costs nothing when
disabled, and one line when the first frames are slow to come because numba compiles the kernels."""

from __future__ import annotations

import sys
import threading
import time


class Progress:
    """A bar of solver steps, started at the first update (after the kernels are compiled or loaded),
    so that its rate and ETA are the run's and not the compile's."""

    def __init__(self, total_steps: int, enabled: bool) -> None:
        self.total, self.enabled = total_steps, enabled
        self.bar = None
        self.done = 0

    def update(self, step: int, t_s: float, tension_N: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=step, unit="step", dynamic_ncols=True, leave=False)
            self.done = step
            return
        self.bar.update(step - self.done)
        self.done = step
        self.bar.set_postfix_str(f"t={t_s:7.2f} s  T={tension_N:9.1f} N", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


#: After this long without a first batch of frames the start is a compile, not a load from numba's
#: cache (a warm start of the largest shipped case takes ~1 s on a busy 2-core machine) [s].
NOTICE_AFTER_S = 2.0
#: What a cold start costs on a 2-core machine (numba compiling a scheme's kernels once: upwind ~7 s,
#: ADER-3 with wind several times that), for the message.
COMPILE_TEXT = "up to a minute"


class CompileNotice:
    """Started before the simulation is built; `done()` at the first batch. If that takes longer than
    `after_s`, one line on stderr says that numba is compiling the kernels (the first run after an
    install or a change to them; later runs load them from numba's disk cache), and `done()` says
    how long it took. A timer thread: numba's compiler runs Python and releases the GIL in LLVM, so
    the line appears while it compiles."""

    def __init__(self, after_s: float = NOTICE_AFTER_S, stream=None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.start = time.perf_counter()
        self.said = False
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = threading.Timer(after_s, self._say)
        self._timer.daemon = True
        self._timer.start()

    def _say(self) -> None:
        with self._lock:
            if self._timer is None:
                return
            self.said = True
            try:
                self.stream.write(
                    f"gallop: compiling the numerical kernels once ({COMPILE_TEXT}; later runs load them from "
                    "numba's cache)...\n"
                )
                self.stream.flush()
            except (OSError, ValueError):  # stderr closed: nothing to tell
                pass

    def done(self) -> None:
        with self._lock:
            if self._timer is None:
                return
            self._timer.cancel()
            self._timer = None
            if self.said:
                self.stream.write(f"gallop: kernels ready after {time.perf_counter() - self.start:.1f} s\n")
                self.stream.flush()
