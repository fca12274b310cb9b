"""Thruster reversal guard: a deadband, and a propeller's command may change sign at most
once per interval.

A pure core on the allocator's raw commands: ``apply(raw, now_s, interval_s)`` with
``interval_s > 0`` sends as 0 every command within ``QUIET_FRACTION`` of full scale (the
deadband: thrust goes with the square of the command, so 15 % is 2.25 % of full thrust,
2.7 N ahead and 1.5 N astern per Otter propeller) and every command whose sign would flip
within ``interval_s`` of that thruster's last flip (stopped, not reversed), so the sign of
its thrust changes at most once per ``interval_s``. ``interval_s = 0`` passes the commands
through unchanged and only keeps the history (so a mode that asks for the guard knows what
came before it). HOLD asks for 1 s (issue 10 item 1d; docs/station_keeping.md): near zero
thrust (calm water, the first steps of a hold) a speed or yaw loop otherwise flickers a
propeller between the smallest forward and astern commands.
"""

from __future__ import annotations

import math

from core.thrusters import RAW_MAX

#: with the guard on, commands within this fraction of full scale are sent as 0
QUIET_FRACTION = 0.15
_QUIET_RAW = int(QUIET_FRACTION * RAW_MAX)


class ReversalGuard:
    def __init__(self, n: int) -> None:
        self.sign = [0] * n                     # the last nonzero sign sent, per thruster
        self.flipped_s = [-math.inf] * n        # when it last changed
        self.held = 0                           # commands sent as 0 by the guard

    def apply(self, raw, now_s: float, interval_s: float = 0.0) -> tuple[int, ...]:
        out = list(raw)
        for i, c in enumerate(out):
            if interval_s > 0.0 and -_QUIET_RAW <= c <= _QUIET_RAW:
                out[i] = c = 0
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
