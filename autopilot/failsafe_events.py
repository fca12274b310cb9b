"""Failsafes as events: one on entry (with the reason), one on exit (with the duration).
Pure core, fed the time and the failsafe in force; no clock, no link (``docs/failsafes.md``).

* ``FailsafeSlot``: one failsafe at a time (the runner's highest-priority STOP failsafe, or
  its CAN conflict), told every step which registered failsafe (``Failsafe.name``) holds
  and why. A reason text that changes while the same failsafe holds (a stale age that
  grows) is no event; another failsafe taking over while one holds is one ``change`` event
  (the old one's exit and the new one's entry in the counts).
* ``FailsafeCounts``: per failsafe, entries, total and longest duration (``summary.json``).
* ``TextLimiter``: STATUSTEXT at most ``burst`` at once and then one per ``interval_s`` per
  key; a text held back is replaced by the next and the latest goes out when allowed, so
  the ground station always learns the state in force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

ENTRY, CHANGE, EXIT = "entry", "change", "exit"


@dataclass(frozen=True, slots=True)
class FailsafeEvent:
    kind: str                       # ENTRY, CHANGE or EXIT
    t_s: float
    name: str                       # the failsafe that entered (entry, change) or ended (exit)
    reason: str                     # its reason: now (entry, change), the last one (exit)
    duration_s: float | None = None  # exit: how long it held; change: how long ``previous`` held
    previous: str | None = None     # change: the failsafe it replaced
    counted: bool = True            # False: part of the start-up wait, not counted


class FailsafeCounts:
    """Per failsafe name: entries, total and longest time held (an open one up to ``now_s``)."""

    def __init__(self, names: Iterable[str]) -> None:
        self._stats = {str(n): [0, 0.0, 0.0] for n in names}
        self._open: dict[str, float] = {}

    def enter(self, name: str, t_s: float) -> None:
        if name in self._open:
            return
        self._stats.setdefault(name, [0, 0.0, 0.0])[0] += 1
        self._open[name] = float(t_s)

    def exit(self, name: str, t_s: float) -> float | None:
        """End ``name`` at ``t_s``; its duration, or None if it was not held."""
        t0 = self._open.pop(name, None)
        if t0 is None:
            return None
        d = max(0.0, float(t_s) - t0)
        s = self._stats[name]
        s[1] += d
        s[2] = max(s[2], d)
        return d

    def summary(self, now_s: float | None = None) -> dict[str, dict]:
        out = {}
        for name, (n, total, longest) in self._stats.items():
            t0 = self._open.get(name)
            if t0 is not None and now_s is not None and math.isfinite(now_s):
                d = max(0.0, now_s - t0)
                total, longest = total + d, max(longest, d)
            out[name] = {"entries": n, "total_s": total, "longest_s": longest, "active": t0 is not None}
        return out


class FailsafeSlot:
    """One failsafe at a time (module doc). ``initial``: (name, reason) held from the first
    update on; until the slot first clears (the runner's wait for the first fix) nothing
    is counted, whichever failsafe holds."""

    def __init__(self, counts: FailsafeCounts, initial: tuple[str, str] | None = None) -> None:
        self.counts = counts
        self.name: str | None = initial[0] if initial else None
        self.reason: str | None = initial[1] if initial else None
        self._since: float | None = None       # entry time of the one held (None: not yet fed)
        self._counted = initial is None

    def update(self, now_s: float, name: str | None, reason: str | None = None) -> FailsafeEvent | None:
        """The failsafe in force at ``now_s`` (None: none); the event it makes, if any."""
        now_s = float(now_s)
        if self._since is None:
            self._since = now_s
        if name == self.name:
            if name is not None:
                self.reason = reason
            return None
        old, old_reason, counted = self.name, self.reason, self._counted
        held = now_s - self._since if old is not None else None
        if old is not None and counted:
            self.counts.exit(old, now_s)
        self.name, self.reason, self._since = name, reason, now_s
        if name is None:
            self._counted = True
            return FailsafeEvent(EXIT, now_s, old, old_reason, held, counted=counted)
        if counted:
            self.counts.enter(name, now_s)
        if old is None:
            return FailsafeEvent(ENTRY, now_s, name, reason)
        return FailsafeEvent(CHANGE, now_s, name, reason, held, previous=old, counted=counted)


class TextLimiter:
    """STATUSTEXT rate limit per key (module doc): a token bucket of ``burst`` texts refilled
    one per ``interval_s``; ``offer`` says whether to send now, ``due`` gives the held ones."""

    def __init__(self, burst: int = 3, interval_s: float = 1.0) -> None:
        if burst < 1 or not interval_s > 0.0:
            raise ValueError(f"text limiter: burst >= 1 and interval_s > 0, got {burst!r}, {interval_s!r}")
        self.burst, self.interval_s = int(burst), float(interval_s)
        self._tokens: dict[str, tuple[float, float]] = {}   # key -> (tokens, at time)
        self._held: dict[str, tuple[str, int, int]] = {}    # key -> (text, severity, texts not sent)
        self.suppressed = 0                                 # texts replaced, never sent

    def _take(self, now_s: float, key: str) -> bool:
        tokens, t = self._tokens.get(key, (float(self.burst), now_s))
        tokens = min(float(self.burst), tokens + max(0.0, now_s - t) / self.interval_s)
        ok = tokens >= 1.0
        self._tokens[key] = (tokens - 1.0 if ok else tokens, now_s)
        return ok

    def offer(self, now_s: float, key: str, text: str, severity: int = 0) -> bool:
        """True: send ``text`` now. False: held (it replaces a text held for ``key``)."""
        if key not in self._held and self._take(now_s, key):
            return True
        n = self._held[key][2] if key in self._held else 0
        self.suppressed += n > 0            # the text it replaces is never sent
        self._held[key] = (text, severity, n + 1)
        return False

    def due(self, now_s: float) -> list[tuple[str, int]]:
        """The held texts that may go now, as (text, severity), each noting how many were held back."""
        if not self._held:
            return []
        out = []
        for key, (text, severity, n) in list(self._held.items()):
            if self._take(now_s, key):
                del self._held[key]
                out.append((text if n <= 1 else f"{text} ({n - 1} more not sent)", severity))
        return out


__all__ = ["ENTRY", "CHANGE", "EXIT", "FailsafeCounts", "FailsafeEvent", "FailsafeSlot", "TextLimiter"]
