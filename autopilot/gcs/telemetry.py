"""Telemetry to the ground station: the messages a boat streams, at their rates.

A pure core fed time and the autopilot's state; it returns the MAVLink messages due (built
with the pymavlink encoder it is given) and never sends anything itself. Identity: a
ArduPilot-Rover-compatible surface boat (``identity.py``), so existing ground stations
name its modes and decode its parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from core.geodesy import Home, geodetic_from_ned

from . import identity
from . import sensor_status
from .home import home_position
from autopilot.mavlink.enums import ROVER_MODES, mavlink

_HOLD = ROVER_MODES["HOLD"]          # a mode without a Rover number is reported as HOLD


@dataclass(frozen=True, slots=True)
class TelemetryRates:
    """Stream rates [Hz]; 0 turns a stream off (MAV_CMD_SET_MESSAGE_INTERVAL changes them)."""

    HEARTBEAT: float = 1.0
    SYS_STATUS: float = 1.0
    GLOBAL_POSITION_INT: float = 5.0
    LOCAL_POSITION_NED: float = 5.0
    ATTITUDE: float = 10.0
    VFR_HUD: float = 4.0
    NAV_CONTROLLER_OUTPUT: float = 4.0
    SERVO_OUTPUT_RAW: float = 4.0
    BATTERY_STATUS: float = 1.0      # (sensor_status.py: these two, and SYS_STATUS's sensors and battery)
    GPS_RAW_INT: float = 2.0
    #: off until asked for (ArduPilot sends HOME_POSITION at arming and on a change of home, and
    #: streams neither; QGroundControl asks for both at 1 Hz)
    HOME_POSITION: float = 0.0
    EXTENDED_SYS_STATE: float = 0.0


@dataclass
class VehicleState:
    """What the telemetry reports; the autopilot process fills it each step."""

    t_s: float = 0.0
    mode: str = "HOLD"
    armed: bool = False
    failsafe: bool = True
    x_m: float = math.nan
    y_m: float = math.nan
    psi_rad: float = math.nan
    u_mps: float = 0.0
    v_mps: float = 0.0
    r_radps: float = 0.0
    x_e_m: float = math.nan
    y_e_m: float = math.nan
    xd_m: float = math.nan
    yd_m: float = math.nan
    raw: tuple[int, ...] = field(default_factory=tuple)
    prearm_ok: bool = False          # armed, or arming would pass (the pre-arm checks)
    escs_ok: bool = False            # the ESCs report
    battery: Any = None              # battery_monitor.BatteryState; None: no reading yet
    battery_low: bool = False        # the low-battery failsafe tripped
    gps: Any = None                  # sensor_status.GpsRaw of the trusted source; None: none yet
    #: MAV_SYS_STATUS_GEOFENCE (present, enabled, health) bits (``Geofence.sys_status_bits``)
    geofence_bits: tuple[int, int, int] = (0, 0, 0)
    #: the vehicle's home (``home.HomePoint``; the station sets it); None: no HOME_POSITION
    home: Any = None


#: stream ``i`` (in ``TelemetryRates`` order) starts ``i * STAGGER_S`` after the first call, so
#: that streams of different rates do not fall due together: at a 50 Hz control step at most
#: two messages are due in one step (all ten at once every second without it)
STAGGER_S = 0.02
#: at most this many stream messages a second, and per call at least MAX_PER_CALL (3 in a
#: 50 Hz step); the rest stay due for the next call, in turn: a ground station that asks for
#: high rates cannot make a control step long, and a caller at a low rate is not held back
MAX_PER_S = 150.0
MAX_PER_CALL = 3
#: streams kept in phase with another (at equal rates they go out in the same call): both
#: report the battery reading, and a ground station shows them side by side
IN_PHASE = {"BATTERY_STATUS": "SYS_STATUS"}


class Telemetry:
    """The streams: ``due(now_s, state)`` gives the messages due. Each stream keeps its rate
    on the time it is fed; the streams are staggered (``STAGGER_S``) and the messages built
    are bounded (``MAX_PER_S``, at least ``MAX_PER_CALL`` a call; taken in turn), so the
    telemetry's cost is spread evenly over the control steps that call it rather than
    bunched into some of them."""

    def __init__(self, mav, home: Home, rates: TelemetryRates | None = None) -> None:
        self.mav = mav
        self.home = home
        self.rates = dict((k, getattr(rates or TelemetryRates(), k)) for k in TelemetryRates.__slots__)
        self._next: dict[str, float] | None = None    # due times, from the first call's time
        self._turn = 0                                 # the stream a crowded call starts with
        self._asked: set[str] = set()                  # streams just turned on: due at the next call
        self._last_s: float | None = None              # the last call's time (the budget)
        self.boot_s: float | None = None

    def set_rate(self, name: str, rate_hz: float) -> bool:
        """Change one stream's rate (0 stops it); False for a stream this vehicle has not. The
        new rate applies at once: a stream turned on or re-timed goes out at the next call, then
        at its rate (not after the old period)."""
        if name not in self.rates or not (rate_hz >= 0.0 and math.isfinite(rate_hz)):
            return False
        if rate_hz > 0.0 and rate_hz != self.rates[name]:
            self._asked.add(name)
        self.rates[name] = rate_hz
        return True

    def due(self, now_s: float, st: VehicleState) -> list:
        """The messages due at ``now_s`` for state ``st``."""
        if self.boot_s is None:
            self.boot_s = now_s
        nxt = self._next
        if nxt is None:
            slots = [k for k in self.rates if k not in IN_PHASE]
            nxt = self._next = {k: now_s + slots.index(IN_PHASE.get(k, k)) * STAGGER_S for k in self.rates}
        if self._asked:
            for name in self._asked:
                nxt[name] = now_s
            self._asked.clear()
        due = [name for name, rate in self.rates.items() if rate > 0.0 and now_s + 1e-9 >= nxt[name]]
        budget = MAX_PER_CALL if self._last_s is None else \
            max(MAX_PER_CALL, math.ceil(MAX_PER_S * (now_s - self._last_s) - 1e-6))
        self._last_s = now_s
        if len(due) > budget:   # crowded: in turn (a stream in phase may go apart), the rest next call
            names = list(self.rates)
            due.sort(key=lambda name: (names.index(name) - self._turn) % len(names))
            self._turn = (names.index(due[budget - 1]) + 1) % len(names)
            del due[budget:]
        out = []
        for name in due:
            # on time: the next slot; more than a period late (a stream just turned on, a stall):
            # the first slot of its own grid a period from now, so a late stream never sends twice
            # in a row to catch up, and keeps its place in the stagger
            period = 1.0 / self.rates[name]
            late = now_s - nxt[name]
            nxt[name] += period if late < period else period * math.ceil((late + period) / period)
            msg = self.build(name, now_s, st)
            if msg is not None:
                out.append(msg)
        return out

    def build(self, name: str, now_s: float, st: VehicleState):
        """One message of stream ``name`` now (also for MAV_CMD_REQUEST_MESSAGE)."""
        mav = self.mav
        t_ms = int(max(0.0, now_s - (self.boot_s or 0.0)) * 1000.0) & 0xFFFFFFFF
        have_nav = math.isfinite(st.x_m) and math.isfinite(st.psi_rad)
        if name == "HEARTBEAT":
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if st.armed else 0)
            status = mavlink.MAV_STATE_CRITICAL if st.failsafe and st.armed else \
                (mavlink.MAV_STATE_ACTIVE if st.armed else mavlink.MAV_STATE_STANDBY)
            return mav.heartbeat_encode(identity.VEHICLE_TYPE, identity.AUTOPILOT, base,
                                        ROVER_MODES.get(st.mode, _HOLD), status)
        if name == "SYS_STATUS":
            present, enabled, health = sensor_status.sensor_bits(st, now_s)
            fp, fe, fh = st.geofence_bits
            return mav.sys_status_encode(present | fp, enabled | fe, health | fh, 0, *sensor_status.battery_fields(st),
                                         0, 0, 0, 0, 0, 0)
        if name == "BATTERY_STATUS":
            return sensor_status.battery_status(mav, st)
        if name == "GPS_RAW_INT":
            return sensor_status.gps_raw_int(mav, st, now_s)
        if name == "HOME_POSITION":
            return home_position(mav, st.home, now_s) if st.home is not None else None
        if name == "EXTENDED_SYS_STATE":     # a boat: no VTOL state, no landed state (ArduPilot Rover's)
            return mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, mavlink.MAV_LANDED_STATE_UNDEFINED)
        if not have_nav and name in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD"):
            return None
        c, s = math.cos(st.psi_rad), math.sin(st.psi_rad)
        vn, ve = st.u_mps * c - st.v_mps * s, st.u_mps * s + st.v_mps * c
        if name == "GLOBAL_POSITION_INT":
            lat, lon, h = geodetic_from_ned(st.x_m, st.y_m, 0.0, self.home)
            hdg = int(round(math.degrees(st.psi_rad) * 100.0)) % 36000
            return mav.global_position_int_encode(t_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                  int(round(h * 1000.0)), 0, _i16(vn * 100.0), _i16(ve * 100.0), 0, hdg)
        if name == "LOCAL_POSITION_NED":
            return mav.local_position_ned_encode(t_ms, st.x_m, st.y_m, 0.0, vn, ve, 0.0)
        if name == "ATTITUDE":
            return mav.attitude_encode(t_ms, 0.0, 0.0, math.remainder(st.psi_rad, math.tau), 0.0, 0.0, st.r_radps)
        if name == "VFR_HUD":
            heading = int(round(math.degrees(st.psi_rad))) % 360
            return mav.vfr_hud_encode(math.hypot(st.u_mps, st.v_mps), math.hypot(vn, ve), heading, 0, 0.0, 0.0)
        if name == "NAV_CONTROLLER_OUTPUT":
            if not (math.isfinite(st.x_e_m) and math.isfinite(st.xd_m) and have_nav):
                return None
            dist = math.hypot(st.x_e_m, st.y_e_m)
            bearing = int(round(math.degrees(math.atan2(st.yd_m - st.y_m, st.xd_m - st.x_m)))) % 360
            return mav.nav_controller_output_encode(0.0, 0.0, int(round(math.degrees(st.psi_rad))) % 360, bearing,
                                                    min(65535, int(dist)), 0.0, dist, 0.0)
        if name == "SERVO_OUTPUT_RAW":
            pwm = [int(round(1500 + 500 * r / 8191)) for r in st.raw[:8]] + [0] * (8 - min(8, len(st.raw)))
            return mav.servo_output_raw_encode(int(t_ms * 1000) & 0xFFFFFFFF, 0, *pwm)
        return None


def _i16(x: float) -> int:
    return max(-32768, min(32767, int(round(x))))
