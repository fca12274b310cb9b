"""The autopilot's two clocks, one loop: lockstep on the SITL's simulated time, or the wall clock.

- lockstep: the clock is the simulated time of the last ``SYSTEM_TIME`` tick the SITL
  sent; a step runs as soon as its deadline has come on that clock;
- real time: the clock is the monotonic wall clock (times a speed-up factor).
"""

from __future__ import annotations

import math
import time


class LockstepClock:
    """Simulated time, advanced by the SITL's ticks (``SYSTEM_TIME.time_boot_ms``: a
    millisecond's resolution, so a deadline is due half a millisecond early)."""

    lockstep = True
    tolerance_s = 0.5e-3

    def __init__(self) -> None:
        self.t_s = -math.inf

    def now(self) -> float:
        return self.t_s

    def tick(self, t_s: float) -> None:
        self.t_s = t_s

    def receive_timeout(self, next_deadline_s: float) -> float:
        return 0.1  # wall seconds: only bounds how often the loop looks at its flags


class WallClock:
    """Monotonic wall time since start, times ``speedup``."""

    lockstep = False
    tolerance_s = None   # the schedule's own (float noise)

    def __init__(self, speedup: float = 1.0) -> None:
        self.speedup = float(speedup)
        self.t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self.t0) * self.speedup

    def tick(self, t_s: float) -> None:
        pass

    def receive_timeout(self, next_deadline_s: float) -> float:
        return max(0.0, min(0.1, (next_deadline_s - self.now()) / self.speedup))

