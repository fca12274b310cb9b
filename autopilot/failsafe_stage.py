"""The control step's failsafes: the STOP failsafes (zero thrust) and the CAN conflict, as
events. A pure core: fed the time, what navigation and the bus say, and the settings in
force; no link, no clock.

``FailsafeStage.check(now_s, trust_condition, nav_age_s, nav_started, source_silence_s)``
finds the highest-priority STOP failsafe in force (``failsafe.first``: untrusted, stale or
silent navigation) and makes its entry and exit events (``failsafe_events``: one each,
with the reason and the duration; STATUSTEXT rate-limited by a ``TextLimiter``; counted
per failsafe). The vehicle's MODE failsafes (GCS loss, low battery, geofence) are the
vehicle's (``gcs/vehicle.py``); the CAN conflict's slot is here (``conflict`` /
``conflict_cleared``), its action the step's. ``failsafe`` is the reason of the STOP
failsafe in force (None: none): the step sends zero thrust while it holds.
"""

from __future__ import annotations

from typing import Callable

from typing import Any

from .failsafe import (Failsafe, FailsafeInputs, FailsafeLimits, Response, can_conflict, failsafes, first, nav_stale,
                       source_silent)
from .failsafe_events import EXIT, FailsafeCounts, FailsafeSlot, TextLimiter
from autopilot.mavlink.enums import Severity

# the enum is built from pymavlink's table at import: its members are not visible to a type checker (mypyc)
_INFO = int(getattr(Severity, "INFO"))  # noqa: B009
_WARNING = int(getattr(Severity, "WARNING"))  # noqa: B009


class FailsafeStage:
    def __init__(self, cfg, event: Callable[..., None], send_text: Callable[[str, int], None]) -> None:
        self.cfg = cfg
        self.event = event            # (t_s, text, announce): the step's event log
        self.send_text = send_text    # (text, severity): a STATUSTEXT to the ground station
        # the failsafes as events: the STOP one in force (from the wait for the first fix on,
        # not counted) and the CAN conflict; their counts and STATUSTEXT limit
        self.counts = FailsafeCounts([f.name for f in failsafes(Response.STOP)] + [can_conflict.name])
        self._stop = FailsafeSlot(self.counts, initial=(nav_stale.name, "waiting for navigation"))
        self._can = FailsafeSlot(self.counts)
        self.texts = TextLimiter()
        self._limits: tuple[Any, FailsafeLimits] = (None, FailsafeLimits())

    def configure(self, cfg) -> None:
        """The settings in force (a parameter change): the timeouts."""
        self.cfg = cfg

    @property
    def failsafe(self) -> str | None:
        """The reason of the STOP failsafe in force (its latest text), or None."""
        return self._stop.reason

    def limits(self) -> FailsafeLimits:
        """The STOP failsafes' limits from the settings in force (rebuilt when they change)."""
        cfg = self.cfg
        if self._limits[0] is not cfg:
            self._limits = (cfg, FailsafeLimits(nav_timeout_s=cfg.nav_timeout_s, source_timeout_s=cfg.source_timeout_s))
        return self._limits[1]

    def check(self, now_s: float, trust_condition: str | None, nav_age_s: float, nav_started: bool,
              source_silence_s: float) -> tuple[Failsafe, str] | None:
        """The highest-priority STOP failsafe that trips at ``now_s``, with its reason (None: none)."""
        return first(FailsafeInputs(now_s, nav_untrusted=trust_condition, nav_age_s=nav_age_s, nav_started=nav_started,
                                    source_silence_s=source_silence_s), self.limits(), Response.STOP)

    def source_silent(self, source_silence_s: float) -> str | None:
        """The silent-source failsafe's reason for ``source_silence_s`` of wall time without input."""
        return source_silent(FailsafeInputs(source_silence_s=source_silence_s), self.limits())

    def set(self, t_s: float, hit: tuple[Failsafe, str] | None) -> None:
        """The STOP failsafe in force at ``t_s`` (``failsafe.first``), as events."""
        ev = self._stop.update(t_s, *((hit[0].name, hit[1]) if hit is not None else (None, None)))
        if ev is None:
            return
        if ev.kind == EXIT:
            why = f"{ev.name} cleared after {ev.duration_s:.2f} s" if ev.counted else f"{ev.reason} cleared"
            self.failsafe_event(t_s, "stop", f"navigation OK ({why}): tracking", ending=True)
        else:
            was = ("" if ev.previous is None else f" ({ev.previous} ended after {ev.duration_s:.2f} s)"
                   if ev.counted else " (before the first fix)")
            self.failsafe_event(t_s, "stop", f"FAILSAFE: {ev.reason}: zero thrust{was}")

    def failsafe_event(self, t_s: float, key: str, text: str, ending: bool = False) -> None:
        """A failsafe's event: logged and recorded always, its STATUSTEXT through the limiter."""
        self.event(t_s, text, False)
        severity = _INFO if ending else _WARNING
        if self.texts.offer(t_s, key, text, severity):
            self.send_text(text[:200], severity)

    def texts_due(self, now_s: float) -> None:
        """Send the STATUSTEXTs the limiter held back and now lets go."""
        for text, severity in self.texts.due(now_s):
            self.send_text(text[:200], severity)

    # -- the CAN conflict -------------------------------------------------------------

    def conflict(self, now_s: float, reason: str, text: str) -> None:
        """A CAN conflict (a second kind while one holds is the same failsafe: an event, not an entry)."""
        self._can.update(now_s, can_conflict.name, reason)
        self.failsafe_event(now_s, can_conflict.name, text)

    def conflict_cleared(self, now_s: float, monitor) -> None:
        """End the CAN conflict once nothing offending has been on the bus for the
        ``monitor``'s ``hold_s`` (``can_monitor.CanMonitor``)."""
        if self._can.name is not None and can_conflict(FailsafeInputs(
                now_s, can_conflict=monitor.condition(now_s)), self.limits()) is None:
            ev = self._can.update(now_s, None)
            if ev is not None:
                self.failsafe_event(now_s, ev.name, f"{ev.name} cleared after {ev.duration_s:.2f} s (nothing "
                                                    f"offending on CAN for {monitor.hold_s:g} s)", ending=True)

    @property
    def suppressed(self) -> int:
        return self.texts.suppressed
