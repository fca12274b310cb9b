"""The vehicle's home: where RTL returns, what HOME_POSITION and the mission's item 0 say.

Home starts at the scenario's ``[home]``, the origin of the NED frame both processes work
in, and moves only by MAV_CMD_DO_SET_HOME (QGroundControl's "Set Home Here"; MAVProxy's
``setHome``): to the boat's position (param1 = 1) or to a given latitude / longitude /
altitude. The NED origin itself never moves (navigation, missions and the fence are all
converted at it); a home point is kept as both its geodetic position and its NED (x, y)
at the origin. A home farther than ``MAX_HOME_DISTANCE_M`` from the origin is refused, as
ArduPilot refuses a home more than 50 km from its EKF origin.

``HOME_POSITION`` (``home_position``) is sent when asked (MAV_CMD_GET_HOME_POSITION,
MAV_CMD_REQUEST_MESSAGE), as a stream once a ground station sets its interval
(QGroundControl asks for 1 Hz), on arming and whenever home changes, as ArduPilot does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.geodesy import Home, geodetic_from_ned, ned_from_geodetic

from .inputs import global_xy
from autopilot.mavlink.mission_items import FRAME_GLOBAL, NAV_WAYPOINT, MissionItem

#: ArduPilot's limit on the distance between home and the EKF origin (AP_AHRS, 50 km)
MAX_HOME_DISTANCE_M = 50_000.0


@dataclass(frozen=True, slots=True)
class HomePoint:
    """Home: geodetic (degrees, metres above the origin's datum) and NED at the origin."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    x_m: float
    y_m: float

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x_m, self.y_m)


def home_at(origin: Home, x_m: float = 0.0, y_m: float = 0.0) -> HomePoint:
    """The home at NED ``(x_m, y_m)`` of ``origin`` (default: the origin itself)."""
    if x_m == 0.0 and y_m == 0.0:
        return HomePoint(origin.lat0_deg, origin.lon0_deg, origin.h0_m, 0.0, 0.0)
    lat, lon, _h = geodetic_from_ned(x_m, y_m, 0.0, origin)
    return HomePoint(lat, lon, origin.h0_m, float(x_m), float(y_m))


def home_from_geodetic(origin: Home, lat_deg: float, lon_deg: float,
                       alt_m: float) -> tuple[HomePoint | None, str]:
    """``(home, "")`` at a latitude / longitude (altitude NaN: the origin's), or ``(None,
    reason)`` for a position that is not on the globe or too far from the origin."""
    xy, why = global_xy(lat_deg, lon_deg, origin, ned_from_geodetic)
    if xy is None:
        return None, f"lat/lon {lat_deg:g}/{lon_deg:g}: {why}"
    n, e = xy
    if math.hypot(n, e) > MAX_HOME_DISTANCE_M:
        return None, f"{math.hypot(n, e) / 1000:.0f} km from the origin (at most {MAX_HOME_DISTANCE_M / 1000:g} km)"
    alt = origin.h0_m if not math.isfinite(alt_m) else float(alt_m)
    return HomePoint(float(lat_deg), float(lon_deg), alt, float(n), float(e)), ""


def home_position(mav, home: HomePoint, now_s: float):
    """The HOME_POSITION message: latitude / longitude [degE7], altitude [mm], and home's
    local position (x, y, z) in the NED frame at the origin."""
    return mav.home_position_encode(int(round(home.lat_deg * 1e7)), int(round(home.lon_deg * 1e7)),
                                    int(round(home.alt_m * 1000)), home.x_m, home.y_m, 0.0, [1.0, 0.0, 0.0, 0.0],
                                    0.0, 0.0, 0.0, int(max(0.0, now_s) * 1e6))


def home_item(home: HomePoint) -> MissionItem:
    """Home as ArduPilot writes it in the mission's item 0: a NAV_WAYPOINT at home,
    absolute altitude (MAV_FRAME_GLOBAL)."""
    return MissionItem(seq=0, frame=FRAME_GLOBAL, command=NAV_WAYPOINT, x=home.lat_deg, y=home.lon_deg, z=home.alt_m)


__all__ = ["MAX_HOME_DISTANCE_M", "HomePoint", "home_at", "home_from_geodetic", "home_item", "home_position"]
