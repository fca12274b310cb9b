"""Progress of a sweep on stderr: a tqdm bar (cases done, failures, ETA) on a terminal,
plain lines about every 5 % (and at most every 10 s) otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.total, self.done = total, done
        self.failed = self.diverged = 0
        self._start_done = done
        self._t0 = self._last = time.monotonic()
        self._every = max(1, (total - done) // 20)
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=done, unit="case", desc="usv sweep", file=self.stream,
                             dynamic_ncols=True, smoothing=0.1)

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status == "failed"
        self.diverged += status == "diverged"
        if self._bar is not None:
            self._bar.set_postfix(failed=self.failed, diverged=self.diverged, refresh=False)
            self._bar.update(1)
            return
        now = time.monotonic()
        n = self.done - self._start_done
        if n % self._every == 0 or now - self._last > 10.0 or self.done == self.total:
            self._last = now
            eta = (now - self._t0) / n * (self.total - self.done)
            print(f"usv sweep: {self.done}/{self.total} cases, {self.failed} failed, {self.diverged} diverged, "
                  f"{now - self._t0:.0f} s, ETA {eta:.0f} s", file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
