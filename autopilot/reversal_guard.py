"""Thruster reversal guard: a propeller's command may change sign at most once per interval.

A pure core on the allocator's raw commands: ``apply(raw, now_s, interval_s)`` returns the
commands with any thruster whose sign would flip within ``interval_s`` of its last flip sent
as 0 instead (stopped, not reversed), so the sign of the thrust changes at most once per
``interval_s``. ``interval_s = 0`` passes the commands through and only keeps the history
(so a mode that asks for the guard knows what came before it). HOLD asks for 1 s
(issue 10 item 1d; docs/station_keeping.md): near zero thrust (calm water) a speed loop
otherwise flickers a propeller between the smallest forward and astern commands.
"""

from __future__ import annotations

import math


class ReversalGuard:
    def __init__(self, n: int) -> None:
        self.sign = [0] * n                     # the last nonzero sign sent, per thruster
        self.flipped_s = [-math.inf] * n        # when it last changed
        self.held = 0                           # commands sent as 0 by the guard

    def apply(self, raw, now_s: float, interval_s: float = 0.0) -> tuple[int, ...]:
        out = list(raw)
        for i, c in enumerate(out):
            s = (c > 0) - (c < 0)
            if s == 0 or s == self.sign[i]:
                continue
            if self.sign[i] != 0 and now_s - self.flipped_s[i] < interval_s:
                out[i] = 0
                self.held += 1
                continue
            if self.sign[i] != 0:
                self.flipped_s[i] = now_s
            self.sign[i] = s
        return tuple(out)
