"""Power and GPS at the ground station, run level: the autopilot runner in-process on a
virtual python-can bus (the power module's BatteryInfo from node 21, a foreign one from node
33) and a fake ground-station link keeping what is sent (real pymavlink messages, carried
through packed bytes). BATTERY_STATUS and SYS_STATUS carry the battery's numbers (nothing:
UINT16_MAX / -1); GPS_RAW_INT is the trusted source's, as received; the pre-arm bit follows
the arming check; the low-battery failsafe trips after BATT_LOW_TIMER and takes
BATT_FS_LOW_ACT once."""

from __future__ import annotations

import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.enums import ROVER_MODES
from drivers.can_bus import open_bus
from drivers.dronecan_codec import BATTERY_STATUS_FLAG_IN_USE, encode_battery_info

from mavlink_wire import GCS, VEHICLE, carry, encoder
from test_can_trust import ESC, _esc
from fakes import RecordingLink
from test_failsafe_outage import NAV, Rig
from test_nav_trust import paper_circle, wire

M = mavlink2
BATT, FOREIGN = 21, 33
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
BATTERY_BIT = M.MAV_SYS_STATUS_SENSOR_BATTERY
GPS_BIT = M.MAV_SYS_STATUS_SENSOR_GPS


class InboxGcs(RecordingLink):
    """The fake link, plus messages a ground station sends (parsed as the vehicle would)."""

    def __init__(self) -> None:
        super().__init__()
        self.inbox: list = []
        self._gcs, self._parser = encoder(GCS), encoder(VEHICLE)

    def command(self, cmd, *params) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.inbox.append(carry(self._gcs.command_long_encode(1, 1, cmd, 0, *p), self._gcs, self._parser))

    def recv(self, timeout_s=0.0):
        return self.inbox.pop(0) if self.inbox else None

    def last(self, kind: str):
        """The last ``kind`` sent, as a ground station parses it."""
        sent = [m for m in self.sent if m.get_type() == kind]
        return carry(sent[-1], encoder(VEHICLE), encoder(GCS)) if sent else None

    def acks(self, cmd) -> list[int]:
        return [m.result for m in self.sent if m.get_type() == "COMMAND_ACK" and m.command == cmd]


class PowerRig(Rig):
    """The runner with the SITL's GPS_RAW_INT after each fix, a ground station, a CAN side."""

    def __init__(self, **autopilot) -> None:
        super().__init__(**autopilot)
        self.gcs = self.runner.gcs = InboxGcs()       # (the station keeps the first link's encoder: the same ids)
        self.side = open_bus(self.can)
        self.esc_on = False
        self.fed_gps: list = []

    def messages(self, t: float, nav: bool) -> list:
        """With the receiver's GPS_RAW_INT after each fix (kept in ``fed_gps``)."""
        state, acc = paper_circle(t)
        msgs = [m for m in self.suite.with_gps_raw(self.suite.sample(t, state, acc))
                if nav or m.get_type() not in NAV + ("GPS_RAW_INT",)]
        self.fed_gps += [m for m in msgs if m.get_type() == "GPS_RAW_INT"]
        return msgs

    def step(self, nav: bool = True, battery: tuple | None = None) -> None:
        if battery is not None:
            for node, volts, amps, soc in battery:
                for f in encode_battery_info(volts, amps, 293.15, 1600.0, 2000.0, soc, BATTERY_STATUS_FLAG_IN_USE,
                                             0, 0, node, self.k % 32):
                    self.side.send(f)
        if self.esc_on:
            for f in _esc(ESC, 0, 500, self.k % 32) + _esc(ESC, 1, 500, self.k % 32):
                self.side.send(f)
        if battery is not None or self.esc_on:
            time.sleep(0.005)                        # on the wire before the drain
        super().step(nav)


@pytest.fixture
def rig():
    made = []

    def make(**kw):
        made.append(PowerRig(**kw))
        return made[-1]
    yield make
    for r in made:
        r.side.shutdown()
        r.bus.shutdown()


def test_no_battery_is_not_sent_as_0_V_and_battery_info_becomes_battery_status(rig):
    r = rig()
    for _ in range(60):
        r.step()
    s = r.gcs.last("SYS_STATUS")
    assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (65535, -1, -1)
    assert not s.onboard_control_sensors_present & BATTERY_BIT and r.gcs.last("BATTERY_STATUS") is None
    # the power module every 0.5 s (25 steps): 24 V, 12.5 A, 80 %; a foreign node says 10 V
    for j in range(5):
        r.step(battery=((BATT, 24.0, 12.5, 80), (FOREIGN, 10.0, 99.0, 5)))
        for _ in range(24):
            r.step()
    for _ in range(50):
        r.step()
    mon = r.runner.battery_monitor
    assert mon.stats["readings"] == 5 and mon.state.consumed_mAh == pytest.approx(12.5 * 2.0 / 3.6)
    s, b = r.gcs.last("SYS_STATUS"), r.gcs.last("BATTERY_STATUS")
    assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (24000, 1250, 80)
    assert s.onboard_control_sensors_present & BATTERY_BIT and s.onboard_control_sensors_health & BATTERY_BIT
    assert (b.id, b.battery_function, b.type) == (0, M.MAV_BATTERY_FUNCTION_UNKNOWN, M.MAV_BATTERY_TYPE_UNKNOWN)
    assert list(b.voltages) == [24000] + [65535] * 9 and b.current_battery == 1250
    assert (b.current_consumed, b.energy_consumed, b.battery_remaining) == (7, 6, 80)   # 6.94 mAh, 0.167 Wh
    assert b.temperature == 2010 and b.charge_state == M.MAV_BATTERY_CHARGE_STATE_OK    # 293.25 K (float16)
    can = r.runner.summary()["trust"]["can"]
    assert (can["battery_info"], can["foreign_battery_info"]) == (5, 5)
    assert r.runner.summary()["battery"]["last"]["voltage_V"] == 24.0
    # silent for more than 5 s: the battery is no longer healthy (its last values stay)
    for _ in range(300):
        r.step()
    s = r.gcs.last("SYS_STATUS")
    assert s.voltage_battery == 24000 and not s.onboard_control_sensors_health & BATTERY_BIT


def test_gps_raw_int_is_the_trusted_sources_as_received(rig):
    r = rig()
    for _ in range(50):
        r.step()
    got, fed = r.gcs.last("GPS_RAW_INT"), r.fed_gps
    sent_at = [m.time_usec for m in r.gcs.sent if m.get_type() == "GPS_RAW_INT"]
    assert got.fix_type == 3 and got.satellites_visible == 12 and (got.eph, got.epv) == (80, 120)
    match = next(m for m in fed if m.time_usec == got.time_usec)
    fields = match.get_fieldnames()
    assert [getattr(got, f) for f in fields] == [getattr(match, f) for f in fields]   # lat, lon, ... as received
    assert set(sent_at) <= {m.time_usec for m in fed} and 1 <= len(sent_at) <= 3      # 2 Hz over 1 s
    s = r.gcs.last("SYS_STATUS")
    assert s.onboard_control_sensors_present & GPS_BIT and s.onboard_control_sensors_health & GPS_BIT
    # the source goes quiet and another sender offers an RTK fix: the last trusted one is passed on
    rogue = encoder((1, 99)).gps_raw_int_encode(1, 6, 0, 0, 0, 10, 10, 0, 0, 30)
    r.runner._feed(wire([rogue], src=(1, 99))[0])
    for _ in range(60):
        r.step(nav=False)
    got = r.gcs.last("GPS_RAW_INT")
    assert [getattr(got, f) for f in fields] == [getattr(fed[-1], f) for f in fields]
    assert not r.gcs.last("SYS_STATUS").onboard_control_sensors_health & GPS_BIT      # navigation stale
    for _ in range(200):                                  # more than 4 s without one: no GPS
        r.step(nav=False)
    got = r.gcs.last("GPS_RAW_INT")
    assert (got.fix_type, got.eph, got.epv, got.lat, got.satellites_visible) == (0, 65535, 65535, fed[-1].lat, 12)


def _prearm(r) -> bool:
    return bool(r.gcs.last("SYS_STATUS").onboard_control_sensors_health & PREARM)


def test_the_prearm_bit_is_set_exactly_when_arming_would_pass(rig):
    r = rig(start_armed=False, start_mode="HOLD")
    arm, vm = M.MAV_CMD_COMPONENT_ARM_DISARM, r.runner.station.vehicle
    for _ in range(60):                                   # the ESCs do not report: arming fails
        r.step()
    assert r.gcs.last("SYS_STATUS").onboard_control_sensors_enabled & PREARM and not _prearm(r)
    r.gcs.command(arm, 1.0)
    r.step()
    assert r.gcs.acks(arm) == [M.MAV_RESULT_TEMPORARILY_REJECTED] and not vm.armed
    r.esc_on = True                                       # they report: the bit, and arming passes
    for _ in range(60):
        r.step()
    assert _prearm(r)
    r.gcs.command(arm, 1.0)
    r.gcs.command(arm, 0.0)                               # armed, then disarmed again
    r.step()
    assert r.gcs.acks(arm)[1:] == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_ACCEPTED] and not vm.armed
    for _ in range(60):                                   # navigation stops: the bit clears, arming fails
        r.step(nav=False)
    assert not _prearm(r)
    r.gcs.command(arm, 1.0)
    r.step(nav=False)
    assert r.gcs.acks(arm)[-1] == M.MAV_RESULT_TEMPORARILY_REJECTED and not vm.armed
    assert not r.gcs.last("SYS_STATUS").onboard_control_sensors_health & GPS_BIT


@pytest.mark.parametrize("action, mode", [(2, "HOLD"), (1, "RTL")])
def test_the_low_battery_failsafe_trips_after_the_timer_and_acts_once(rig, action, mode):
    r = rig()
    for name, value in (("BATT_LOW_VOLT", 23.5), ("BATT_LOW_TIMER", 2.0), ("BATT_FS_LOW_ACT", action)):
        assert r.runner.param_table.set(name, value).ok
    for _ in range(50):
        r.step()
    vm = r.runner.station.vehicle
    assert vm.armed and vm.mode == "AUTO"
    t0 = r.k * 0.02                                      # the time of the first reading
    for j in range(8):                                    # 23.0 V every 0.5 s: more than 2 s at 3.5 s ...
        r.step(battery=((BATT, 23.0, 40.0, 30),))
        for _ in range(24):
            r.step()
        if j == 3:                                        # ... not at 2 s
            assert vm.mode == "AUTO"
    assert vm.mode == mode
    lines = [text for t, text in r.runner.events if "Failsafe: battery" in text]
    assert lines == [f"Failsafe: battery 23.00 V < 23.5 V for 2 s, {mode}"]
    t_trip = next(t for t, text in r.runner.events if "Failsafe: battery" in text)
    assert 2.0 - 1e-9 < t_trip - t0 <= 2.02 + 1e-9       # the first reading at t0; the first step more than 2 s on
    assert sum("Failsafe: battery" in t for t in r.gcs.texts()) == 1
    fs = r.runner.summary()["failsafes"]["battery_low"]
    assert fs["entries"] == 1 and fs["active"]
    b, s = r.gcs.last("BATTERY_STATUS"), r.gcs.last("SYS_STATUS")
    assert b.charge_state == M.MAV_BATTERY_CHARGE_STATE_LOW and not s.onboard_control_sensors_health & BATTERY_BIT
    assert r.gcs.last("HEARTBEAT").custom_mode == ROVER_MODES[mode]


def test_battery_status_and_gps_raw_int_requested_before_the_first_reading(rig):
    """A ground station asks as soon as it connects: before the first battery reading and
    the first GPS_RAW_INT both are TEMPORARILY_REJECTED (true: retry later; never a 0 V pack
    or an empty fix), a stream asked for then is ACCEPTED and starts with the first reading;
    once there is one, a request is ACCEPTED with it."""
    r = rig()
    req, interval = M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_SET_MESSAGE_INTERVAL
    for _ in range(5):
        r.step(nav=False)                                  # nothing from the source, no battery yet
    for msg_id in (M.MAVLINK_MSG_ID_BATTERY_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT):
        r.gcs.command(req, float(msg_id))
        r.gcs.command(interval, float(msg_id), 100_000.0)  # 10 Hz
    r.step(nav=False)
    assert r.gcs.acks(req) == [M.MAV_RESULT_TEMPORARILY_REJECTED] * 2
    assert r.gcs.acks(interval) == [M.MAV_RESULT_ACCEPTED] * 2
    for _ in range(10):
        r.step(nav=False)
    assert r.gcs.last("BATTERY_STATUS") is None and r.gcs.last("GPS_RAW_INT") is None
    r.step(battery=((BATT, 24.0, 12.5, 80),))              # the first readings: the streams start
    for _ in range(10):
        r.step()
    assert r.gcs.last("BATTERY_STATUS").voltages[0] == 24000 and r.gcs.last("GPS_RAW_INT").fix_type == 3
    n_bat = sum(m.get_type() == "BATTERY_STATUS" for m in r.gcs.sent)
    assert 1 <= n_bat <= 3                                 # 10 Hz over 0.2 s
    for msg_id in (M.MAVLINK_MSG_ID_BATTERY_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT):
        r.gcs.command(req, float(msg_id))
    r.step()
    assert r.gcs.acks(req)[2:] == [M.MAV_RESULT_ACCEPTED] * 2
