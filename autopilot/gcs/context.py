"""``VehicleContext``: what the vehicle's checks need from the autopilot process at the time
of a message (navigation, mission, ESCs, position, battery, geofence). The commands
(``commands``) and the vehicle (``vehicle``) both read it; neither owns it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True, slots=True)
class VehicleContext:
    """What the checks need, from the autopilot process at the time of the message. The
    defaults fail closed (no navigation, no mission, no ESCs, position unknown)."""

    nav_fresh: bool = False
    mission_valid: bool = False
    escs_reporting: bool = False
    x_m: float = math.nan
    y_m: float = math.nan
    psi_rad: float = math.nan
    #: items in the active mission, when known (checks MISSION_START's first item)
    mission_count: int | None = None
    #: why the battery is low / critical (``autopilot.battery_monitor``, latched); None: fine or not known
    battery_low: str | None = None
    battery_critical: str | None = None
    #: the geofence (``autopilot/geofence.py``): why the boat is outside it (None: inside or
    #: no fence), the rally points (RTL), why the mission from ``start_seq`` (None: the
    #: current item) may not be flown (None: no check)
    fence_breach: str | None = None
    rally_xy: tuple = ()
    mission_refusal: Callable[[int | None], str | None] | None = None
    start_seq: int | None = None
    #: why a Go-to goal (NED x, y) may not be taken (``Geofence.goal_refusal`` from here); None: no check
    goal_refusal: Callable[[tuple[float, float]], str | None] | None = None
    #: ``RALLY_INCL_HOME``: home is a candidate of RTL's too (``modes/rtl.py`` ``rtl_target``)
    rally_include_home: bool = False

    @property
    def position(self) -> tuple[float, float] | None:
        if math.isfinite(self.x_m) and math.isfinite(self.y_m):
            return (float(self.x_m), float(self.y_m))
        return None
