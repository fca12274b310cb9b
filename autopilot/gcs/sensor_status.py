"""What the ground station is told of the boat's sensors, power and GPS: the ``SYS_STATUS``
sensor bits and battery fields, ``BATTERY_STATUS`` and ``GPS_RAW_INT``. Pure builders fed
the telemetry's ``VehicleState`` and the time, with the pymavlink encoder they are given.

Sensor bits (present / enabled / healthy), as ArduPilot Rover sets them for what this
vehicle has: GPS (the navigation source; healthy while navigation is fresh and its last
``GPS_RAW_INT``, if any, is a 3D fix or better within ``GPS_TIMEOUT_S``), 3D gyro and
accelerometer (the source's ``HIGHRES_IMU``; healthy while navigation is fresh), motor
outputs (the ESCs; healthy while they report), the battery (once its monitor has reported;
healthy while a reading is within ``battery_monitor.TIMEOUT_S`` and no low battery), and
the pre-arm check (healthy when armed or arming would pass: ``VehicleModes.prearm_failures``
is empty). Not sent: what the boat has not (magnetometer, barometer, RC receiver, ...).

Unknown values are the spec's "not sent" ones: ``voltage_battery`` UINT16_MAX,
``current_battery`` and ``battery_remaining`` -1 (never a 0 V battery); ``BATTERY_STATUS``
(id 0) the pack voltage in cell 0 (cells 1-9 UINT16_MAX; above 65.534 V the rest in cell 1),
-1 for unknown current, consumption and remaining, INT16_MAX for an unknown temperature.
It and ``GPS_RAW_INT`` are not sent before the first reading. ``GPS_RAW_INT`` passes on the
trusted source's latest one as received; older than ``GPS_TIMEOUT_S`` it says NO_GPS.
"""

from __future__ import annotations

import math
from typing import Any

from autopilot.battery_monitor import TIMEOUT_S as BATTERY_TIMEOUT_S

from autopilot.mavlink.enums import mavlink
from autopilot.mavlink.gps_raw import GpsRaw, gps_raw_of  # noqa: F401  (the telemetry's record)

UINT16_MAX = 0xFFFF
INT16_MAX = 0x7FFF
#: a GPS silent this long is reported as no GPS (ArduPilot's GPS_TIMEOUT_MS)
GPS_TIMEOUT_S = 4.0

_GPS = mavlink.MAV_SYS_STATUS_SENSOR_GPS
_IMU = mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
_MOTORS = mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
_BATTERY = mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
_PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK

def _fresh(t_s: float, now_s: float, timeout_s: float) -> bool:
    return now_s - t_s <= timeout_s


def sensor_bits(st: Any, now_s: float) -> tuple[int, int, int]:
    """(present, enabled, health) of ``SYS_STATUS`` (module doc)."""
    present = _GPS | _IMU | _MOTORS | _PREARM
    nav_ok = not st.failsafe
    gps = st.gps
    gps_ok = gps is None or (_fresh(gps.t_s, now_s, GPS_TIMEOUT_S) and gps.fix_type >= mavlink.GPS_FIX_TYPE_3D_FIX)
    health = ((_IMU if nav_ok else 0) | (_GPS if nav_ok and gps_ok else 0) | (_MOTORS if st.escs_ok else 0)
              | (_PREARM if st.prearm_ok else 0))
    if st.battery is not None:
        present |= _BATTERY
        if _fresh(st.battery.t_s, now_s, BATTERY_TIMEOUT_S) and not st.battery_low:
            health |= _BATTERY
    return present, present, health


def _int(x: float, low: int, high: int) -> int:
    return max(low, min(high, int(round(x))))


def battery_fields(st: Any) -> tuple[int, int, int]:
    """``SYS_STATUS`` (voltage_battery mV, current_battery cA, battery_remaining %)."""
    b = st.battery
    if b is None:
        return UINT16_MAX, -1, -1
    return (_int(b.voltage_V * 1000.0, 0, UINT16_MAX - 1), _int(b.current_A * 100.0, -32768, INT16_MAX),
            -1 if b.remaining_pct is None else b.remaining_pct)


def battery_status(mav: Any, st: Any) -> Any:
    """``BATTERY_STATUS`` of battery 0, or None before its first reading."""
    b = st.battery
    if b is None:
        return None
    mv = _int(b.voltage_V * 1000.0, 0, 2 * (UINT16_MAX - 1))
    cells = [min(mv, UINT16_MAX - 1), mv - (UINT16_MAX - 1) if mv > UINT16_MAX - 1 else UINT16_MAX] + [UINT16_MAX] * 8
    temp = INT16_MAX if not math.isfinite(b.temperature_K) else _int((b.temperature_K - 273.15) * 100.0, -32768,
                                                                     INT16_MAX - 1)
    _, current_ca, remaining = battery_fields(st)
    state = mavlink.MAV_BATTERY_CHARGE_STATE_LOW if st.battery_low else mavlink.MAV_BATTERY_CHARGE_STATE_OK
    return mav.battery_status_encode(0, mavlink.MAV_BATTERY_FUNCTION_UNKNOWN, mavlink.MAV_BATTERY_TYPE_UNKNOWN,
                                     temp, cells, current_ca, _int(b.consumed_mAh, -1, 2**31 - 1),
                                     _int(b.consumed_Wh * 36.0, -1, 2**31 - 1), remaining, 0, state)


def gps_raw_int(mav: Any, st: Any, now_s: float) -> Any:
    """The trusted source's latest ``GPS_RAW_INT`` as received (NO_GPS once stale), or None."""
    g = st.gps
    if g is None:
        return None
    v = list(g.values)
    if not _fresh(g.t_s, now_s, GPS_TIMEOUT_S):
        v[1], v[5], v[6] = mavlink.GPS_FIX_TYPE_NO_GPS, UINT16_MAX, UINT16_MAX
    return mav.gps_raw_int_encode(*v)


__all__ = ["GPS_TIMEOUT_S", "GpsRaw", "INT16_MAX", "UINT16_MAX", "battery_fields", "battery_status", "gps_raw_int",
           "gps_raw_of", "sensor_bits"]
