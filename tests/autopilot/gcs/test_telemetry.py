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
    """A ground station asking 50 Hz of every stream gets MAX_PER_S messages a second, three a
    50 Hz step, every stream its share."""
    rates = TelemetryRates(**{name: 50.0 for name in TelemetryRates.__slots__})   # a greedy ground station
    calls = _run(Telemetry(encoder(), HOME, rates), 4.0)
    assert max(len(c) for c in calls) == MAX_PER_CALL
    sent = Counter(name for c in calls for name in c)
    buildable = {name for name in TelemetryRates.__slots__ if Telemetry(encoder(), HOME).build(name, 0.0, STATE)}
    assert set(sent) == buildable and len(buildable) >= 10            # nobody starves
    share = sum(sent.values()) / len(sent)
    assert max(sent.values()) - min(sent.values()) <= 0.15 * share   # each its share (the starts are staggered)


def test_after_a_stall_no_stream_sends_twice_and_the_stagger_holds():
    tel = Telemetry(encoder(), HOME)
    before = _run(tel, 3.0)
    stall_s = 1.53                                    # the host stopped the loop
    after = [[m.get_type() for m in tel.due(3.0 + stall_s + k * 0.02, STATE)] for k in range(250)]
    # the call after the stall finds every stream overdue and sends each once; then the stagger again
    assert len(after[0]) == len(set(after[0])) == 10 and max(len(c) for c in after[1:]) == 2
    assert max(len(c) for c in before) == 2
    rates = TelemetryRates()
    for name in TelemetryRates.__slots__:
        steps = [k for k, c in enumerate(after) if name in c]
        if getattr(rates, name) > 0:
            gaps = [b - a for a, b in zip(steps, steps[1:])]
            assert steps and min(gaps, default=99) >= round(50 / getattr(rates, name)) - 1, name
