"""Deadline-based fixed-rate scheduling, fed times (no clock inside).

Step ``k`` is due at ``t0 + k T``: deadlines never drift however late a step runs. A step
that ends after the *next* deadline is an overrun; deadlines it made impossible are skipped
(counted as ``missed``) rather than run back to back, so a late loop catches up with the
clock instead of bursting. Start-to-start periods and step durations of the last
``window`` steps (default 2^16, 22 min at 50 Hz) are kept for the percentiles: memory stays
bounded however long the run.
"""

from __future__ import annotations

import math
from array import array


def _ring_put(buf: array, window: int, i: int, value: float) -> None:
    if len(buf) < window:
        buf.append(value)
    else:
        buf[i % window] = value


def steps_per_period(period_s: float, dt_s: float) -> int:
    """Control steps of ``dt_s`` between two events ``period_s`` apart (at least 1): a stream
    at ``rate_hz`` runs every ``steps_per_period(1 / rate_hz, dt_s)`` steps."""
    return max(1, int(round(period_s / dt_s)))


class FixedRateSchedule:
    """``tolerance_s``: a deadline is due this much early (default ``1e-9 T``, float noise); a
    clock with a resolution (the lockstep tick's millisecond) gives half of it, so a period
    that is no whole number of milliseconds still steps at the tick of its deadline."""

    def __init__(self, period_s: float, t0_s: float = 0.0, window: int = 1 << 16,
                 tolerance_s: float | None = None) -> None:
        if not (period_s > 0.0 and math.isfinite(period_s)):
            raise ValueError("schedule: period_s must be a finite number > 0")
        self.period_s = float(period_s)
        self.tolerance_s = 1e-9 * self.period_s if tolerance_s is None else float(tolerance_s)
        self.t0_s = float(t0_s)
        self.steps = 0
        self.overruns = 0
        self.missed = 0
        self._last_start: float | None = None
        self.window = int(window)
        self.periods_s = array("d")
        self.durations_s = array("d")

    @property
    def next_deadline_s(self) -> float:
        # slot k = steps run + steps missed
        return self.t0_s + (self.steps + self.missed) * self.period_s

    def due(self, now_s: float) -> bool:
        """True when the next step's deadline has come (small float tolerance)."""
        return now_s >= self.next_deadline_s - self.tolerance_s

    def complete(self, start_s: float, end_s: float) -> None:
        """Record a step that started at ``start_s`` and ended at ``end_s``."""
        self.steps += 1
        if self._last_start is not None:
            _ring_put(self.periods_s, self.window, self.steps - 2, start_s - self._last_start)
        self._last_start = start_s
        _ring_put(self.durations_s, self.window, self.steps - 1, end_s - start_s)
        if end_s > self.next_deadline_s + 1e-9 * self.period_s:
            self.overruns += 1
            while self.next_deadline_s <= end_s:
                self.missed += 1

    def stats(self) -> dict[str, float | int]:
        """``rate_hz``, ``steps``, ``overruns``, ``missed``, period p50/p99 and its
        worst deviation from ``T``, step duration p50/p99 (seconds)."""
        per = sorted(self.periods_s)
        dur = sorted(self.durations_s)

        def q(xs, p):
            if not xs:
                return math.nan
            return xs[min(len(xs) - 1, int(math.ceil(p * len(xs))) - 1)]

        jitter = sorted(abs(p - self.period_s) for p in per)
        return {
            "rate_hz": 1.0 / self.period_s,
            "steps": self.steps,
            "overruns": self.overruns,
            "missed": self.missed,
            "period_p50_s": q(per, 0.50),
            "period_p99_s": q(per, 0.99),
            "jitter_p99_s": q(jitter, 0.99),
            "step_p50_s": q(dur, 0.50),
            "step_p99_s": q(dur, 0.99),
        }
