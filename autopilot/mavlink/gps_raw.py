"""A received ``GPS_RAW_INT`` as the autopilot keeps it (``GpsRaw``: its fields and when it
arrived): the navigation intake keeps the trusted source's, the ground-station telemetry
passes it on (``gcs.sensor_status``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

_GPS_FIELDS = ("time_usec", "fix_type", "lat", "lon", "alt", "eph", "epv", "vel", "cog", "satellites_visible",
               "alt_ellipsoid", "h_acc", "v_acc", "vel_acc", "hdg_acc", "yaw")


@dataclass(frozen=True, slots=True)
class GpsRaw:
    """A received ``GPS_RAW_INT``'s fields (``values``, in ``_GPS_FIELDS`` order) and when it arrived."""

    t_s: float
    values: tuple[int, ...]

    @property
    def fix_type(self) -> int:
        return self.values[1]


def gps_raw_of(msg: Any, now_s: float) -> GpsRaw:
    """The fields of a ``GPS_RAW_INT`` (a MAVLink 1 one lacks the extensions: 0)."""
    return GpsRaw(float(now_s), tuple(int(getattr(msg, f, 0)) for f in _GPS_FIELDS))
