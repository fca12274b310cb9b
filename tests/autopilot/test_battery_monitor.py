"""The battery as the autopilot knows it (autopilot/battery_monitor.py), from real DroneCAN
BatteryInfo transfers, and the low-battery failsafe: the BATT_LOW_VOLT timer at, under and
over the threshold and the timer, BATT_LOW_MAH, the latch, and the vehicle's action once
(HOLD, RTL, none; disarmed)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot import failsafe as fs
from autopilot.battery_monitor import TIMEOUT_S, BatteryFailsafe, BatteryMonitor
from autopilot.gcs.vehicle import VehicleContext, VehicleModes
from core.fields import ConfigError
from drivers.dronecan_codec import BATTERY_STATUS_FLAG_IN_USE, Decoder, encode_battery_info

BATT = 21


def info(voltage_V=24.0, current_A=10.0, soc_pct=80, node=BATT, tid=0):
    """One BatteryInfo as the autopilot decodes it off the bus (float16 on the wire)."""
    dec = Decoder()
    frames = encode_battery_info(voltage_V, current_A, 293.15, 1600.0, 2000.0, soc_pct, BATTERY_STATUS_FLAG_IN_USE,
                                 0, 0, node, tid)
    return [m for m in map(dec.feed, frames) if m is not None][0]


def test_the_latest_reading_and_what_was_drawn_since_the_first():
    mon = BatteryMonitor()
    assert mon.state is None and mon.age_s(1.0) == math.inf
    for k in range(3):                                   # 10 A at 24 V for 1 s (two 0.5 s intervals)
        mon.feed(info(24.0, 10.0, 80), 0.5 * k)
    st = mon.state
    assert (st.t_s, st.voltage_V, st.current_A, st.remaining_pct) == (1.0, 24.0, 10.0, 80)
    assert st.temperature_K == 293.25                                   # 293.15 K as float16
    assert st.consumed_mAh == pytest.approx(10.0 * 1.0 / 3.6)         # 2.78 mAh
    assert st.consumed_Wh == pytest.approx(24.0 * 10.0 * 1.0 / 3600.0)
    assert mon.age_s(1.0 + TIMEOUT_S) == TIMEOUT_S
    mon.feed(info(24.0, 10.0, 80), 1.0 + 10.0)           # after a gap of 10 s: not integrated
    assert mon.state.consumed_mAh == pytest.approx(10.0 / 3.6) and mon.stats["gaps"] == 1
    mon.feed(dataclasses.replace(info(), state_of_charge_pct=127), 11.5)   # uint7 above 100 %: not reported
    assert mon.state.remaining_pct is None and mon.stats["readings"] == 5


def _run_low(voltages, settings, until_s, dt_s=0.5, step_s=0.02):
    """Readings every ``dt_s`` (``voltages[k]`` at k dt, the last one repeated), the check
    every ``step_s``; the time of the trip (or None) and the monitor."""
    mon, t_trip = BatteryMonitor(), None
    n = int(round(until_s / step_s))
    for i in range(n + 1):
        t = i * step_s
        k = int(round(t / dt_s, 9)) if abs(t / dt_s - round(t / dt_s)) < 1e-9 else None
        if k is not None:
            mon.feed(info(voltages[min(k, len(voltages) - 1)]), t)
        if mon.update(t, settings) is not None and t_trip is None:
            t_trip = t
    return t_trip, mon


LOW = BatteryFailsafe(low_volt_V=23.0, low_timer_s=10.0)


def test_a_voltage_under_the_threshold_trips_only_after_the_timer():
    t_trip, mon = _run_low([22.5], LOW, 12.0)
    assert t_trip == pytest.approx(10.02)                # the first reading at 0 s; more than 10 s later
    assert mon.low_reason == "battery 22.50 V < 23 V for 10 s" and mon.low_t_s == t_trip
    t_trip, _ = _run_low([22.5], LOW, 10.0)              # at exactly the timer: not yet
    assert t_trip is None


def test_a_voltage_at_the_threshold_never_trips():
    assert _run_low([23.0], LOW, 30.0)[0] is None


def test_a_sag_shorter_than_the_timer_does_not_trip_and_a_reading_above_restarts_it():
    sag = [22.5] * 19 + [23.5] + [22.5]                  # 9.5 s under, one reading above at 9.5 s, under again
    t_trip, _ = _run_low(sag, LOW, 25.0)
    assert t_trip == pytest.approx(10.0 + 10.02)         # timed again from the reading at 10 s


def test_a_timer_of_zero_or_a_threshold_of_zero_turns_the_voltage_check_off():
    assert _run_low([22.5], BatteryFailsafe(low_volt_V=23.0, low_timer_s=0.0), 30.0)[0] is None
    assert _run_low([1.0], BatteryFailsafe(), 30.0)[0] is None           # the defaults: off


def test_the_remaining_charge_under_batt_low_mah_trips_at_once_and_latches():
    s = BatteryFailsafe(capacity_mAh=1000.0, low_mAh=990.0)             # 10 mAh may be drawn
    mon = BatteryMonitor()
    t, why = 0.0, None
    while why is None:                                  # 10 A: 2.78 mAh per second
        mon.feed(info(24.0, 10.0), t)
        why = mon.update(t, s)
        t += 0.5
    assert t - 0.5 == pytest.approx(4.0)                # 11.1 mAh drawn at 4 s (8.3 at 3.5 s)
    assert why == "battery 989 mAh left < 990 mAh"
    mon.feed(info(30.0, 0.0), t)                        # a recovery does not clear it
    assert mon.update(t, BatteryFailsafe()) == why and mon.low_t_s == pytest.approx(4.0)
    assert BatteryMonitor().update(0.0, s) is None      # no reading: nothing known, nothing tripped


def test_settings_declared_with_arduPilot_names_and_checked():
    from autopilot.params.apply import build_param_table
    table = build_param_table()
    assert {n: table.get(n) for n in ("BATT_LOW_VOLT", "BATT_LOW_TIMER", "BATT_LOW_MAH", "BATT_CAPACITY",
                                      "BATT_FS_LOW_ACT")} == {"BATT_LOW_VOLT": 0.0, "BATT_LOW_TIMER": 10.0,
                                                              "BATT_LOW_MAH": 0.0, "BATT_CAPACITY": 0.0,
                                                              "BATT_FS_LOW_ACT": 2}
    with pytest.raises((ValueError, ConfigError)):
        BatteryFailsafe(low_volt_V=-1.0)
    with pytest.raises((ValueError, ConfigError)):
        BatteryFailsafe(action="land")


# -- the vehicle's action, once --------------------------------------------------------------------

OK = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=10.0, y_m=-5.0, psi_rad=0.5)
WHY = "battery 22.50 V < 23 V for 10 s"


def _vehicle(action, armed=True, mode="AUTO"):
    vm = VehicleModes(mavlink2.MAVLink(None, srcSystem=1, srcComponent=1), initial_mode=mode, battery_action=action)
    if armed:
        assert vm.arm(0.0, OK)[0] == 0
    return vm


def _texts(msgs):
    """The STATUSTEXTs, chunks (50 characters each, one id) joined."""
    out: dict = {}
    for m in msgs:
        if m.get_type() == "STATUSTEXT":
            out[m.id] = out.get(m.id, "") + m.text
    return list(out.values())


@pytest.mark.parametrize("action, mode", [("hold", "HOLD"), ("rtl", "RTL")])
def test_the_vehicle_takes_the_action_once_per_trip(action, mode):
    vm = _vehicle(action)
    assert vm.poll(1.0, OK) == [] and vm.mode == "AUTO"
    low = VehicleContext(**{**{f: getattr(OK, f) for f in OK.__slots__}, "battery_low": WHY})
    out = vm.poll(2.0, low)
    assert vm.mode == mode and _texts(out) == [f"Failsafe: {WHY}, {mode}"]
    assert out[0].severity == mavlink2.MAV_SEVERITY_CRITICAL
    assert vm.set_mode("AUTO", 3.0, OK)[0] == 0          # the operator takes it back: not re-applied
    assert vm.poll(4.0, low) == [] and vm.mode == "AUTO"
    c = vm.failsafe_counts.summary(12.0)["battery_low"]
    assert c == {"entries": 1, "total_s": 10.0, "longest_s": 10.0, "active": True}


def test_none_reports_only_and_disarmed_reports_only():
    low = VehicleContext(nav_fresh=True, battery_low=WHY)
    vm = _vehicle("none")
    assert _texts(vm.poll(1.0, low)) == [f"Failsafe: {WHY}, no action"] and vm.mode == "AUTO"
    vm = _vehicle("rtl", armed=False, mode="HOLD")
    assert _texts(vm.poll(1.0, low)) == [f"Failsafe: {WHY}, no action (disarmed)"] and vm.mode == "HOLD"
    vm = _vehicle("hold", mode="HOLD")
    assert _texts(vm.poll(1.0, low)) == [f"Failsafe: {WHY}, staying in HOLD"]


def test_the_registered_check_passes_the_monitors_reason_on():
    assert fs.battery_low(fs.FailsafeInputs(battery_low=WHY), fs.FailsafeLimits()) == WHY
    assert fs.battery_low(fs.FailsafeInputs(), fs.FailsafeLimits()) is None
    assert fs.battery_low.priority == 33 and fs.battery_low.response is fs.Response.MODE


# -- the critical level and BATT_MONITOR (issue 22: QGroundControl's power page) -------------------


def test_the_critical_level_trips_on_its_own_threshold_with_the_same_timer():
    mon = BatteryMonitor()
    s = BatteryFailsafe(low_volt_V=23.0, crt_volt_V=21.0, low_timer_s=10.0)
    for k in range(25):
        mon.feed(info(22.0 if k < 5 else 20.5), float(k))
        mon.update(float(k), s)
    # low: below 23 V from t = 0, tripped after 10 s; critical: below 21 V from t = 5, after 10 s more
    assert mon.low_reason == "battery 20.50 V < 23 V for 10 s" and mon.low_t_s == 11.0
    assert mon.critical_reason == "battery 20.50 V < 21 V for 10 s" and mon.summary()["critical_t_s"] == 16.0
    left = BatteryMonitor()
    left.feed(info(24.0, 0.0), 0.0)
    assert left.update(0.0, BatteryFailsafe(capacity_mAh=1000.0, low_mAh=1100.0, crt_mAh=1050.0)) is not None
    assert left.critical_reason == "battery 1000 mAh left < 1050 mAh"


def test_the_critical_thresholds_must_be_below_the_low_ones_and_named_as_ardupilot():
    from autopilot.params.apply import build_param_table
    table = build_param_table()
    assert {n: table.get(n) for n in ("BATT_MONITOR", "BATT_CRT_VOLT", "BATT_CRT_MAH", "BATT_FS_CRT_ACT")} == \
        {"BATT_MONITOR": 8, "BATT_CRT_VOLT": 0.0, "BATT_CRT_MAH": 0.0, "BATT_FS_CRT_ACT": 0}
    with pytest.raises(ValueError, match="BATT_CRT_VOLT 23 must be below BATT_LOW_VOLT 22"):
        BatteryFailsafe(low_volt_V=22.0, crt_volt_V=23.0)
    assert table.set("BATT_LOW_VOLT", 22.0).ok and not table.set("BATT_CRT_VOLT", 22.5).ok
    assert table.set("BATT_CRT_VOLT", 20.0).ok
    for bad in (1, 4, 9):                                   # ArduPilot's other monitors: not on this boat
        assert not table.set("BATT_MONITOR", bad).ok


def test_batt_monitor_0_drops_the_readings():
    mon = BatteryMonitor()
    mon.feed(info(20.0), 0.0)
    off = BatteryFailsafe(monitor=0, low_volt_V=23.0, low_timer_s=0.5)
    for t in (0.0, 1.0, 2.0):
        mon.feed(info(20.0), t)
        assert mon.update(t, off) is None and mon.state is None
    assert mon.low_reason is None and mon.critical_reason is None


def test_the_critical_action_is_taken_and_a_later_low_one_only_reports():
    vm = VehicleModes(mavlink2.MAVLink(None, srcSystem=1, srcComponent=1), initial_mode="AUTO",
                      battery_action="hold", battery_critical_action="rtl")
    assert vm.arm(0.0, OK)[0] == 0
    crit = dataclasses.replace(OK, battery_critical="battery 20.00 V < 21 V for 10 s")
    assert _texts(vm.poll(1.0, crit)) == ["Failsafe: battery 20.00 V < 21 V for 10 s (critical), RTL"]
    assert vm.mode == "RTL"
    both = dataclasses.replace(crit, battery_low=WHY)
    assert _texts(vm.poll(2.0, both)) == [f"Failsafe: {WHY}, no action"] and vm.mode == "RTL"
    # low first, then critical: each takes its own action once
    vm = VehicleModes(mavlink2.MAVLink(None, srcSystem=1, srcComponent=1), initial_mode="AUTO",
                      battery_action="hold", battery_critical_action="rtl")
    assert vm.arm(0.0, OK)[0] == 0
    low = dataclasses.replace(OK, battery_low=WHY)
    vm.poll(1.0, low)
    assert vm.mode == "HOLD"
    vm.poll(2.0, dataclasses.replace(low, battery_critical="battery 20.00 V < 21 V for 10 s"))
    assert vm.mode == "RTL"
