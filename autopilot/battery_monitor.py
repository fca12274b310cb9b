"""The battery as the autopilot knows it, from the power module's DroneCAN BatteryInfo. A
pure core: fed decoded ``BatteryInfo`` transfers (already accepted from the configured
battery node by ``can_monitor``) and the caller's time; no bus, no clock.

``BatteryMonitor.feed`` keeps the latest reading (voltage, current, state of charge,
temperature) and integrates what was drawn, as ArduPilot does for a power module: each
reading's current (and power) over the time since the previous one (``consumed_mAh``,
``consumed_Wh``; a gap above ``TIMEOUT_S``, ArduPilot's 5 s battery timeout, is not
integrated; ``gcs/sensor_status.py`` reports an older reading as unhealthy).

``update(now, settings)`` is the low- and critical-battery check (ArduPilot's ``BATT_LOW_*``
and ``BATT_CRT_*``, settings ``BatteryFailsafe``, parameters ``BATT_*``): the voltage below
``BATT_LOW_VOLT`` (``BATT_CRT_VOLT``) in every reading for more than ``BATT_LOW_TIMER`` (a
load sag is shorter; a reading at or above the threshold restarts that level's timer; a
timer of 0 turns the voltage checks off), or the remaining charge ``BATT_CAPACITY -
consumed`` below ``BATT_LOW_MAH`` (``BATT_CRT_MAH``, at once). The first reason of each level
latches for the run, as ArduPilot's battery failsafe does (a pack does not recharge on the
water): they feed the ``battery_low`` and ``battery_critical`` failsafes
(``autopilot/failsafe.py``), whose actions (``BATT_FS_LOW_ACT``, ``BATT_FS_CRT_ACT``) the
vehicle takes once each. ``BATT_MONITOR`` 0 turns the monitor off: readings are dropped, the
battery is unknown (no BATTERY_STATUS) and neither level is checked. docs/failsafes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from core.fields import Param, check_fields, spec

#: A reading older than this is stale: the battery is not healthy (ArduPilot's AP_BATT_MONITOR_TIMEOUT).
TIMEOUT_S = 5.0
#: BATT_FS_LOW_ACT values in ArduPilot Rover's wire order (0 None, 1 RTL, 2 Hold; append only).
BATT_FS_ACTIONS = ("none", "rtl", "hold")
#: ... as the vehicle's modes (None: report only).
BATT_FS_MODES = {"none": None, "rtl": "RTL", "hold": "HOLD"}
#: BATT_MONITOR values this autopilot has (ArduPilot's numbers): 0 none, 8 DroneCAN BatteryInfo
#: from the power-module node (``[autopilot] battery_node_id``)
BATT_MONITOR_NONE, BATT_MONITOR_DRONECAN = 0, 8
BATT_MONITORS = (BATT_MONITOR_NONE, BATT_MONITOR_DRONECAN)


@dataclass(frozen=True, slots=True)
class BatteryFailsafe:
    """The battery monitor and its low and critical failsafes (ArduPilot's ``BATT_*`` names and
    values). The checks are off by default: the right voltage depends on the pack, which the
    autopilot is told by its parameters, not by the vessel file."""

    monitor: int = spec(BATT_MONITOR_DRONECAN, "", "Battery monitor (ArduPilot's BATT_MONITOR): 0 none, 8 DroneCAN "
                        "BatteryInfo from the power module node ([autopilot] battery_node_id)",
                        choices=BATT_MONITORS, param=Param("MONITOR", 0, 8))
    low_volt_V: float = spec(0.0, "V", "A pack voltage below this for BATT_LOW_TIMER takes BATT_FS_LOW_ACT; "
                             "0: off", ge=0.0, param=Param("LOW_VOLT", 0.0, 1000.0))
    low_timer_s: float = spec(10.0, "s", "How long every reading must stay below BATT_LOW_VOLT (or BATT_CRT_VOLT; a "
                              "load sag is shorter); 0: the voltage checks are off", ge=0.0,
                              param=Param("LOW_TIMER", 0.0, 120.0))
    low_mAh: float = spec(0.0, "mAh", "Remaining charge (BATT_CAPACITY less the consumed) below this takes "
                          "BATT_FS_LOW_ACT; 0: off", ge=0.0, param=Param("LOW_MAH", 0.0, 1.0e7))
    capacity_mAh: float = spec(0.0, "mAh", "The pack's capacity, for BATT_LOW_MAH and BATT_CRT_MAH; 0: unknown (those "
                               "checks off)", ge=0.0, param=Param("CAPACITY", 0.0, 1.0e7))
    action: str = spec("hold", "", "Action on a low battery, once (ArduPilot's values)", choices=BATT_FS_ACTIONS,
                       param=Param("FS_LOW_ACT", 0, 2))
    crt_volt_V: float = spec(0.0, "V", "A pack voltage below this for BATT_LOW_TIMER takes BATT_FS_CRT_ACT; below "
                             "BATT_LOW_VOLT when both are set; 0: off", ge=0.0, param=Param("CRT_VOLT", 0.0, 1000.0))
    crt_mAh: float = spec(0.0, "mAh", "Remaining charge below this takes BATT_FS_CRT_ACT; below BATT_LOW_MAH when "
                          "both are set; 0: off", ge=0.0, param=Param("CRT_MAH", 0.0, 1.0e7))
    crt_action: str = spec("none", "", "Action on a critical battery, once, instead of the low one's "
                           "(ArduPilot's values)", choices=BATT_FS_ACTIONS, param=Param("FS_CRT_ACT", 0, 2))

    def __post_init__(self) -> None:
        check_fields(self, "battery failsafe")
        for crt, low, what in ((self.crt_volt_V, self.low_volt_V, "BATT_CRT_VOLT"),
                               (self.crt_mAh, self.low_mAh, "BATT_CRT_MAH")):
            if crt > 0.0 and low > 0.0 and not crt < low:
                raise ValueError(f"{what} {crt:g} must be below {what.replace('CRT', 'LOW')} {low:g}")


@dataclass(frozen=True, slots=True)
class BatteryState:
    """The latest reading and what was drawn since the first one."""

    t_s: float                      # when the reading arrived (the caller's clock)
    voltage_V: float
    current_A: float
    remaining_pct: int | None       # the module's state of charge; None: not reported
    temperature_K: float
    consumed_mAh: float
    consumed_Wh: float


class _Level:
    """One threshold level's state: the reason latched, when, and since when the voltage has
    been below it."""

    def __init__(self) -> None:
        self.reason: str | None = None
        self.t_s: float | None = None
        self.since_s: float | None = None

    def check(self, st: BatteryState, now_s: float, volt_V: float, timer_s: float, left_mAh: float,
              min_mAh: float, capacity_mAh: float) -> str | None:
        if self.reason is not None:
            return self.reason
        why = None
        if timer_s > 0.0 and st.voltage_V < volt_V:
            if self.since_s is None:
                self.since_s = st.t_s
            elif now_s - self.since_s > timer_s:
                why = f"battery {st.voltage_V:.2f} V < {volt_V:g} V for {timer_s:g} s"
        else:
            self.since_s = None
        if why is None and min_mAh > 0.0 and capacity_mAh > 0.0 and left_mAh < min_mAh:
            why = f"battery {left_mAh:.0f} mAh left < {min_mAh:g} mAh"
        if why is not None:
            self.reason, self.t_s = why, float(now_s)
        return why


class BatteryMonitor:
    """One battery (module doc). ``stats``: readings taken, gaps not integrated."""

    def __init__(self) -> None:
        self.state: BatteryState | None = None
        self._low, self._crt = _Level(), _Level()       # latched (module doc)
        self.stats = {"readings": 0, "gaps": 0, "nonfinite": 0}

    @property
    def low_reason(self) -> str | None:
        return self._low.reason

    @property
    def low_t_s(self) -> float | None:
        return self._low.t_s

    @property
    def critical_reason(self) -> str | None:
        return self._crt.reason

    def feed(self, info: Any, now_s: float) -> None:
        """Take one accepted ``BatteryInfo`` (``drivers.dronecan_codec``) at ``now_s``."""
        v, i, temp = float(info.voltage_V), float(info.current_A), float(info.temperature_K)
        if not (math.isfinite(v) and math.isfinite(i)):
            self.stats["nonfinite"] += 1
            return
        soc = int(info.state_of_charge_pct)
        prev = self.state
        mah, wh = (prev.consumed_mAh, prev.consumed_Wh) if prev is not None else (0.0, 0.0)
        if prev is not None:
            dt = now_s - prev.t_s
            if 0.0 <= dt <= TIMEOUT_S:
                mah += i * dt / 3.6          # A s -> mAh
                wh += v * i * dt / 3600.0
            else:
                self.stats["gaps"] += 1
        self.state = BatteryState(float(now_s), v, i, soc if 0 <= soc <= 100 else None,
                                  temp if math.isfinite(temp) and temp > 0.0 else math.nan, mah, wh)
        self.stats["readings"] += 1

    def age_s(self, now_s: float) -> float:
        return now_s - self.state.t_s if self.state is not None else math.inf

    def update(self, now_s: float, settings: BatteryFailsafe) -> str | None:
        """Check both levels at ``now_s`` (each latched once found); returns the low-battery
        reason, or None (module doc). With ``BATT_MONITOR`` 0 the readings are dropped."""
        if settings.monitor == BATT_MONITOR_NONE:
            self.state = None
            return self._low.reason
        st = self.state
        if st is None:
            return self._low.reason
        left_mAh = settings.capacity_mAh - st.consumed_mAh
        self._crt.check(st, now_s, settings.crt_volt_V, settings.low_timer_s, left_mAh, settings.crt_mAh,
                        settings.capacity_mAh)
        return self._low.check(st, now_s, settings.low_volt_V, settings.low_timer_s, left_mAh, settings.low_mAh,
                               settings.capacity_mAh)

    def summary(self) -> dict:
        st = self.state
        last = None if st is None else {"t_s": st.t_s, "voltage_V": st.voltage_V, "current_A": st.current_A,
                                        "remaining_pct": st.remaining_pct, "consumed_mAh": st.consumed_mAh,
                                        "consumed_Wh": st.consumed_Wh}
        return {**self.stats, "last": last, "low": self.low_reason, "low_t_s": self.low_t_s,
                "critical": self._crt.reason, "critical_t_s": self._crt.t_s}


__all__ = ["BATT_FS_ACTIONS", "BATT_FS_MODES", "BATT_MONITORS", "TIMEOUT_S", "BatteryFailsafe", "BatteryMonitor", "BatteryState"]
