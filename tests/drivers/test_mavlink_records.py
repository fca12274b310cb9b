"""MAVLink records (drivers/mavlink_records.py): packing is lossless, a receiver decodes
exactly the record's values (what makes the in-process link equivalent to the wire)."""

from __future__ import annotations

import math
import random

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from drivers.mavlink_records import (SITL_SOURCE, STATE_MESSAGE_TYPE, Attitude, GlobalPositionInt, GpsRawInt,
                                     Heartbeat, HighresImu, SystemTime, V2Extension, f32, state_payload, state_values)
from sitl.sensors import SensorConfig, SensorSuite

from mavlink_wire import wire


def _values(m) -> tuple:
    names = m.get_fieldnames()
    return tuple(getattr(m, n) for n in names)


def test_the_sensor_suites_records_come_back_from_the_wire_unchanged():
    rng = random.Random(5)
    suite = SensorSuite(SensorConfig(nav_rate_hz=50.0, imu_rate_hz=50.0, position_noise_std_m=0.3,
                                     velocity_noise_std_mps=0.05, heading_noise_std_rad=0.01,
                                     gyro_noise_std_radps=0.001, accel_noise_std_mps2=0.02, seed=2))
    n = 0
    for k in range(2000):
        state = [rng.uniform(-3000, 3000), rng.uniform(-3000, 3000), rng.uniform(-40, 40), rng.uniform(-9, 9),
                 rng.uniform(-3, 3), rng.uniform(-2, 2)]
        sent = suite.with_gps_raw(suite.sample(k * 0.02, state, (rng.uniform(-5, 5), rng.uniform(-5, 5))))
        got = wire(sent, src=SITL_SOURCE)
        for a, b in zip(sent, got):
            assert a.get_type() == b.get_type() and a.get_msgId() == b.get_msgId()
            assert (a.get_srcSystem(), a.get_srcComponent()) == (b.get_srcSystem(), b.get_srcComponent())
            va, vb = _values(a), _values(b)
            assert [type(x) for x in va] == [type(x) for x in vb] and va == vb
            n += 1
    assert n == 2000 * 4


def test_every_record_packs_as_its_message():
    recs = [GlobalPositionInt(1, 2, 3, 4, 5, 6, 7, 0, 9), Attitude(1, 0.0, 0.0, f32(0.3), 0.0, 0.0, f32(-0.1)),
            HighresImu(20000, f32(0.1), f32(-0.2), f32(-9.80665), 0.0, 0.0, f32(0.05), 0.0, 0.0, 0.0, 0.0, 0.0,
                       0.0, 0.0, 63, 0),
            GpsRawInt(1000, 3, 2, 3, 4, 80, 120, 5, 6, 12, 4, 500, 500, 100, 0, 0), SystemTime(0, 20),
            Heartbeat(mavlink2.MAV_TYPE_GPS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE, 3),
            V2Extension(0, 0, 0, STATE_MESSAGE_TYPE, state_payload(20000, (1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.4)))]
    for r, m in zip(recs, wire(recs, src=SITL_SOURCE)):
        assert r.get_type() == m.get_type()
        if r.get_type() == "V2_EXTENSION":
            assert state_values(m.payload) == state_values(r.payload) == (20000, 1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.4)
        else:
            assert _values(r) == _values(m)


def test_the_state_payload_keeps_every_bit():
    rng = random.Random(9)
    for _ in range(1000):
        vals = tuple(rng.uniform(-1e6, 1e6) for _ in range(7))
        m = wire([V2Extension(0, 0, 0, STATE_MESSAGE_TYPE, state_payload(123, vals))], src=SITL_SOURCE)[0]
        assert state_values(m.payload)[1:] == vals
    assert math.isnan(f32(math.nan)) and f32(0.1) != 0.1 and f32(f32(0.1)) == f32(0.1)
