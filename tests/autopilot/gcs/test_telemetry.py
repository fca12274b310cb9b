"""The telemetry streams paced apart from the control step: staggered, a few per call."""

from __future__ import annotations

from collections import Counter

from autopilot.battery_monitor import BatteryState
from autopilot.gcs.sensor_status import GpsRaw
from autopilot.gcs.telemetry import MAX_PER_CALL, Telemetry, TelemetryRates, VehicleState
from core.geodesy import Home
from mavlink_wire import encoder

HOME = Home(63.4305, 10.3951, 0.0)
# every stream has something to report (a battery reading, a GNSS fix that stays fresh)
STATE = VehicleState(x_m=1.0, y_m=2.0, psi_rad=0.1, u_mps=1.0, xd_m=1.5, yd_m=2.5, x_e_m=-0.5, y_e_m=-0.5,
                     raw=(100, 100), battery=BatteryState(0.0, 24.0, 1.0, 50, 300.0, 0.0, 0.0),
                     gps=GpsRaw(1e9, (0, 3, 634305000, 103951000, 0, 80, 120, 900, 0, 12, 0, 0, 0, 0, 0, 0)))


def _run(tel: Telemetry, seconds: float, dt_s: float = 0.02) -> list[list[str]]:
    return [[m.get_type() for m in tel.due(k * dt_s, STATE)] for k in range(int(round(seconds / dt_s)))]


def test_streams_keep_their_rates_and_a_50hz_step_builds_at_most_two():
    calls = _run(Telemetry(encoder(), HOME), 20.0)
    assert max(len(c) for c in calls) == 2            # all ten streams fell due together each second before
    sent = Counter(name for c in calls for name in c)
    for name in TelemetryRates.__slots__:
        assert abs(sent[name] - 20.0 * getattr(TelemetryRates(), name)) <= 1, name
    assert calls[0] == ["HEARTBEAT"]                  # the heartbeat first, at once
    # the two reports of the battery reading go out together
    assert all(("SYS_STATUS" in c) == ("BATTERY_STATUS" in c) for c in calls)


def test_a_crowd_of_fast_streams_is_served_in_turn_within_the_budget():
    rates = TelemetryRates(**{name: 50.0 for name in TelemetryRates.__slots__})   # a greedy ground station
    calls = _run(Telemetry(encoder(), HOME, rates), 4.0)
    assert max(len(c) for c in calls) == MAX_PER_CALL
    sent = Counter(name for c in calls for name in c)
    assert set(sent) == set(TelemetryRates.__slots__)                # nobody starves
    assert all(len(c) == MAX_PER_CALL for c in calls[10:])             # the budget used once all have started
    assert max(sent.values()) - min(sent.values()) <= 5               # each its share (the starts are staggered)
