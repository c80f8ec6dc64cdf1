"""A progress bar on stderr (tqdm) that costs nothing when disabled."""

from __future__ import annotations

from tqdm import tqdm


class Progress:
    def __init__(self, total_steps: int, enabled: bool) -> None:
        self.bar = tqdm(total=total_steps, unit="step", dynamic_ncols=True, leave=False) if enabled else None
        self.done = 0

    def update(self, step: int, t_s: float, tension_N: float) -> None:
        if self.bar is None:
            return
        self.bar.update(step - self.done)
        self.done = step
        self.bar.set_postfix_str(f"t={t_s:7.2f} s  T={tension_N:9.1f} N", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
