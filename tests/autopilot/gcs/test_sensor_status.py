"""SYS_STATUS sensors and battery, BATTERY_STATUS and GPS_RAW_INT (autopilot/gcs/sensor_status.py)
through the ground-station router: real pymavlink messages, numbers on the wire; the new
streams answer MAV_CMD_SET_MESSAGE_INTERVAL and MAV_CMD_REQUEST_MESSAGE."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot.battery_monitor import BatteryState
from autopilot.gcs.sensor_status import gps_raw_of
from autopilot.gcs.station import GroundStation
from autopilot.gcs.telemetry import TelemetryRates, VehicleState
from autopilot.gcs.vehicle import VehicleContext
from autopilot.params.table import ParamTable
from core.geodesy import Home
from mavlink_wire import GCS, VEHICLE, carry, encoder

HOME = Home(63.4305, 10.3951, 0.0)
CTX = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=0.0, y_m=0.0, psi_rad=0.0)
SENSORS = (m2.MAV_SYS_STATUS_SENSOR_GPS | m2.MAV_SYS_STATUS_SENSOR_3D_GYRO | m2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | m2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | m2.MAV_SYS_STATUS_PREARM_CHECK)


def request(station, st, msg_id, now_s=1.0):
    gcs = encoder(GCS)
    cmd = carry(gcs.command_long_encode(1, 1, m2.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, 0, 0, 0, 0, 0, 0), gcs,
                encoder(VEHICLE))
    out = [carry(m, encoder(VEHICLE), encoder(GCS)) for m in station.handle(cmd, now_s, CTX, st)]
    return out[0].result, (out[1] if len(out) > 1 else None)


@pytest.fixture
def station():
    return GroundStation(encoder(VEHICLE), HOME, ParamTable([]))


def test_nothing_known_is_sent_as_not_known(station):
    st = VehicleState(failsafe=True)
    result, s = request(station, st, m2.MAVLINK_MSG_ID_SYS_STATUS)
    assert result == m2.MAV_RESULT_ACCEPTED
    assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (65535, -1, -1)
    assert s.onboard_control_sensors_present == s.onboard_control_sensors_enabled == SENSORS
    assert s.onboard_control_sensors_health == 0          # no navigation, no ESCs, arming would fail
    for msg_id in (m2.MAVLINK_MSG_ID_BATTERY_STATUS, m2.MAVLINK_MSG_ID_GPS_RAW_INT):
        assert request(station, st, msg_id) == (m2.MAV_RESULT_TEMPORARILY_REJECTED, None)


def test_a_battery_and_a_gps_on_the_wire(station):
    bat = BatteryState(t_s=1.0, voltage_V=70.1234, current_A=-3.456, remaining_pct=None, temperature_K=float("nan"),
                       consumed_mAh=1234.4, consumed_Wh=88.25)
    gps_in = carry(encoder((1, 220)).gps_raw_int_encode(123456789, 4, 634305000, 103951000, 12345, 90, 140, 250,
                                                        9000, 17, 12400, 300, 450, 80, 0, 0),
                   encoder((1, 220)), encoder(VEHICLE))
    st = VehicleState(failsafe=False, prearm_ok=True, escs_ok=True, battery=bat, gps=gps_raw_of(gps_in, 1.0))
    _, s = request(station, st, m2.MAVLINK_MSG_ID_SYS_STATUS)
    assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (65534, -346, -1)  # above 65.534 V: capped
    assert s.onboard_control_sensors_health == SENSORS | m2.MAV_SYS_STATUS_SENSOR_BATTERY
    _, b = request(station, st, m2.MAVLINK_MSG_ID_BATTERY_STATUS)
    assert list(b.voltages) == [65534, 70123 - 65534] + [65535] * 8    # the rest of the pack in cell 1 (spec)
    assert (b.current_battery, b.current_consumed, b.energy_consumed, b.battery_remaining) == (-346, 1234, 3177, -1)
    assert b.temperature == 32767                          # unknown
    _, g = request(station, st, m2.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert [getattr(g, f) for f in gps_in.get_fieldnames()] == [getattr(gps_in, f) for f in gps_in.get_fieldnames()]
    _, s = request(station, st, m2.MAVLINK_MSG_ID_SYS_STATUS, now_s=1.0 + 5.01)   # both stale
    assert not s.onboard_control_sensors_health & (m2.MAV_SYS_STATUS_SENSOR_BATTERY | m2.MAV_SYS_STATUS_SENSOR_GPS)
    st.gps = gps_raw_of(gps_in, 1.0)
    st.gps = type(st.gps)(1.0, (0, 2) + st.gps.values[2:])                      # a 2D fix: not healthy
    _, s = request(station, st, m2.MAVLINK_MSG_ID_SYS_STATUS)
    assert not s.onboard_control_sensors_health & m2.MAV_SYS_STATUS_SENSOR_GPS


def test_the_new_streams_have_rates_and_intervals(station):
    assert (TelemetryRates().BATTERY_STATUS, TelemetryRates().GPS_RAW_INT) == (1.0, 2.0)
    gcs = encoder(GCS)
    for msg_id, name in ((m2.MAVLINK_MSG_ID_BATTERY_STATUS, "BATTERY_STATUS"), (m2.MAVLINK_MSG_ID_GPS_RAW_INT,
                                                                                 "GPS_RAW_INT")):
        cmd = carry(gcs.command_long_encode(1, 1, m2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 200_000, 0, 0, 0, 0, 0),
                    gcs, encoder(VEHICLE))
        out = station.handle(cmd, 0.0, CTX, VehicleState())
        assert out[0].result == m2.MAV_RESULT_ACCEPTED and station.telemetry.rates[name] == pytest.approx(5.0)
    st = VehicleState(battery=BatteryState(0.0, 24.0, 1.0, 50, 300.0, 0.0, 0.0))
    sent = [m.get_type() for k in range(50) for m in station.poll(0.02 * k, CTX, st)]
    assert sent.count("BATTERY_STATUS") == 5 and sent.count("GPS_RAW_INT") == 0   # 5 Hz over 1 s; no GPS yet
