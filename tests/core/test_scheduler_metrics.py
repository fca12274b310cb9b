"""The fixed-rate schedule: deadlines without drift, overruns, skipped deadlines."""

import pytest

from core.scheduler import FixedRateSchedule


def test_deadlines_do_not_drift():
    s = FixedRateSchedule(0.02, t0_s=1.0)
    t = 1.0
    for k in range(1000):
        assert s.due(t)
        s.complete(t, t + 0.005)            # each step takes 5 ms and starts 0.3 ms late
        t = s.next_deadline_s + 0.0003
    assert s.next_deadline_s == pytest.approx(1.0 + 1000 * 0.02)
    st = s.stats()
    assert st["overruns"] == 0 and st["missed"] == 0 and st["steps"] == 1000
    assert st["period_p99_s"] == pytest.approx(0.02, abs=1e-9)


def test_overrun_skips_missed_deadlines():
    s = FixedRateSchedule(0.02)
    s.complete(0.0, 0.001)
    assert not s.due(0.019) and s.due(0.02)
    s.complete(0.02, 0.075)                 # runs past the deadlines at 0.04 and 0.06
    assert s.overruns == 1 and s.missed == 2
    assert s.next_deadline_s == pytest.approx(0.08)


def test_bad_period():
    with pytest.raises(ValueError):
        FixedRateSchedule(0.0)


def test_online_tracking_metrics_equal_the_array_ones():
    import numpy as np

    from core.metrics import TrackingMetrics, summary

    rng = np.random.default_rng(3)
    t = np.arange(0, 30.0, 0.02)
    xe, ye = rng.normal(size=t.size) * 5, np.cos(t) * 3
    cu = rng.normal(size=t.size) * 300
    u = np.clip(cu, -250, 250)
    m = TrackingMetrics(steady_after_s=10.0)
    for k in range(t.size):
        m.add(t[k], xe[k], ye[k], cu[k] != u[k])
    a, b = m.summary(), summary(t, xe, ye, cu, u, np.zeros_like(t), np.zeros_like(t), 10.0)
    for key in a:
        assert a[key] == pytest.approx(b[key], rel=1e-12)


def test_statistics_window_is_bounded():
    s = FixedRateSchedule(0.02, window=100)
    t = 0.0
    for k in range(1000):
        s.complete(t, t + (0.001 if k < 900 else 0.002))
        t += 0.02
    assert len(s.periods_s) == 100 and len(s.durations_s) == 100
    assert s.stats()["step_p50_s"] == pytest.approx(0.002)  # the last 100 steps only
