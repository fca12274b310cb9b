"""The autopilot's failsafes in one place: each one a pure check, registered with its
priority and response (the order and the reasoning: ``docs/failsafes.md``).

A check is fed the time and the state (``FailsafeInputs``) and the limits in force
(``FailsafeLimits``) and returns a reason (the log line's text) or None. Priority order,
lowest number first; the first active check of a response wins:

====  ================  ========  ==================================================
   5  nav_untrusted     STOP      the navigation source keeps being refused (``navigation.trust``)
  10  nav_stale         STOP      navigation older than ``nav_timeout_s`` (or none yet)
  20  source_silent     STOP      no MAVLink input at all for ``source_timeout_s`` (wall)
  25  can_conflict      MODE      a CAN node-id conflict or a second RawCommand publisher (``can_monitor``)
  30  gcs_lost          MODE      no GCS HEARTBEAT for ``gcs_timeout_s`` after one was heard (``FS_GCS_ENABLE`` on)
  32  battery_critical  MODE      the battery below ``BATT_CRT_VOLT`` for ``BATT_LOW_TIMER``, or ``BATT_CRT_MAH`` (``battery_monitor``)
  33  battery_low       MODE      the battery below ``BATT_LOW_VOLT`` for ``BATT_LOW_TIMER``, or ``BATT_LOW_MAH`` (``battery_monitor``)
  45  fence_breach      MODE      outside the geofence, ``FENCE_ENABLE`` on (``autopilot/geofence.py``)
====  ================  ========  ==================================================

STOP: the runner sends zero thrust while it holds (``stop_reason``). MODE: the vehicle
acts once per loss (``VehicleModes.poll``: ``FS_ACTION``, RTL or HOLD); the runner
acts once per CAN conflict (disarm or HOLD). The identity of a failsafe in its events and
counts (``failsafe_events``) is its ``name``, never its reason text. The ESCs' own command
timeout is emulated hardware behaviour and lives in ``sitl/thrusters.py``.

Adding one (battery, geofence, CAN node conflict): a field in ``FailsafeInputs`` (whose
default is healthy) and, if it has one, its limit in ``FailsafeLimits``, and a function
decorated with ``@failsafe(name, priority, response)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Callable


class Response(Enum):
    STOP = "stop"        # zero thrust while active (the runner)
    MODE = "mode"        # a mode change once per trip (the vehicle)


@dataclass(frozen=True, slots=True)
class FailsafeInputs:
    """The state a check reads; every default is healthy, so a caller fills what it knows."""

    now_s: float = 0.0
    nav_untrusted: str | None = None     # why the navigation trust refuses the source; None: trusted
    nav_age_s: float = 0.0               # age of the navigation data [s]; inf: incomplete
    nav_started: bool = True             # a first fix has been seen
    source_silence_s: float = 0.0        # wall time without any MAVLink input [s]
    gcs_silence_s: float | None = None   # time since the last GCS HEARTBEAT [s]; None: none heard
    can_conflict: str | None = None      # why someone else is on the thruster bus; None: nobody
    battery_critical: str | None = None  # why the battery is critical (``battery_monitor``, latched); None: fine
    battery_low: str | None = None       # why the battery is low (``battery_monitor``, latched); None: fine
    fence_breach: str | None = None      # why the boat is outside the geofence; None: inside or no fence


@dataclass(frozen=True, slots=True)
class FailsafeLimits:
    nav_timeout_s: float = 0.5
    source_timeout_s: float = 2.0
    gcs_timeout_s: float = 5.0


Check = Callable[[FailsafeInputs, FailsafeLimits], "str | None"]


@dataclass(frozen=True, slots=True)
class Failsafe:
    name: str
    priority: int
    response: Response
    check: Check

    def __call__(self, inputs: FailsafeInputs, limits: FailsafeLimits) -> str | None:
        return self.check(inputs, limits)


_FAILSAFES: dict[str, Failsafe] = {}


def failsafe(name: str, priority: int, response: Response) -> Callable[[Check], Failsafe]:
    """Register the decorated check; it becomes the ``Failsafe``."""
    def register(check: Check) -> Failsafe:
        if name in _FAILSAFES or any(f.priority == priority for f in _FAILSAFES.values()):
            raise ValueError(f"failsafe {name} (priority {priority}) clashes with a registered one")
        fs = _FAILSAFES[name] = Failsafe(name, priority, response, check)
        return fs
    return register


_ORDER: dict[tuple[int, str | None], tuple[Failsafe, ...]] = {}


def failsafes(response: Response | None = None) -> tuple[Failsafe, ...]:
    """The registered failsafes in priority order (of one response, if given); sorted once per
    registry state (registrations only add), not on every control step."""
    key = (len(_FAILSAFES), None if response is None else response.value)
    order = _ORDER.get(key)
    if order is None:
        order = _ORDER[key] = tuple(f for f in sorted(_FAILSAFES.values(), key=lambda f: f.priority)
                                    if response is None or f.response is response)
    return order


def active(inputs: FailsafeInputs, limits: FailsafeLimits,
           response: Response | None = None) -> list[tuple[Failsafe, str]]:
    """The failsafes that trip now, in priority order, each with its reason."""
    out = []
    for fs in failsafes(response):
        reason = fs.check(inputs, limits)
        if reason is not None:
            out.append((fs, reason))
    return out


def first(inputs: FailsafeInputs, limits: FailsafeLimits,
          response: Response | None = None) -> tuple[Failsafe, str] | None:
    """The highest-priority failsafe (of one response, if given) that trips, with its reason; or None."""
    for fs in failsafes(response):
        reason = fs.check(inputs, limits)
        if reason is not None:
            return fs, reason
    return None


def stop_reason(inputs: FailsafeInputs, limits: FailsafeLimits) -> str | None:
    """The reason of the highest-priority STOP failsafe that trips, or None."""
    hit = first(inputs, limits, Response.STOP)
    return hit[1] if hit is not None else None


@failsafe("nav_untrusted", 5, Response.STOP)
def nav_untrusted(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    return inp.nav_untrusted     # before staleness: it says why the fixes stopped


@failsafe("nav_stale", 10, Response.STOP)
def nav_stale(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    if inp.nav_age_s <= lim.nav_timeout_s:
        return None
    if not inp.nav_started:
        return "waiting for navigation"
    return f"navigation stale (age {inp.nav_age_s:.2f} s > {lim.nav_timeout_s:g} s)"


@failsafe("source_silent", 20, Response.STOP)
def source_silent(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    if inp.source_silence_s > lim.source_timeout_s:
        return f"no MAVLink input for {lim.source_timeout_s:g} s"
    return None


@failsafe("can_conflict", 25, Response.MODE)
def can_conflict(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    return inp.can_conflict      # the runner's: it knows the bus and applies can_conflict_action


@failsafe("gcs_lost", 30, Response.MODE)
def gcs_lost(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    if inp.gcs_silence_s is not None and inp.gcs_silence_s > lim.gcs_timeout_s:
        return "GCS link lost"
    return None


@failsafe("battery_critical", 32, Response.MODE)
def battery_critical(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    return inp.battery_critical  # the monitor's (BATT_CRT_VOLT for BATT_LOW_TIMER, BATT_CRT_MAH)


@failsafe("battery_low", 33, Response.MODE)
def battery_low(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    return inp.battery_low       # the monitor's (the timer and the thresholds: BATT_* parameters)


@failsafe("fence_breach", 45, Response.MODE)
def fence_breach(inp: FailsafeInputs, lim: FailsafeLimits) -> str | None:
    return inp.fence_breach      # the geofence's (it knows the fence, FENCE_ENABLE and where the boat is)


__all__ = ["Failsafe", "FailsafeInputs", "FailsafeLimits", "Response", "active", "failsafe", "failsafes", "first",
           "stop_reason", "nav_untrusted", "nav_stale", "source_silent", "can_conflict", "gcs_lost", "battery_critical",
           "battery_low",
           "fence_breach"]
