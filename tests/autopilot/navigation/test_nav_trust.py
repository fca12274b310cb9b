"""Trusted navigation: the SITL's honest messages are never refused (50 Hz and 10 Hz, the
paper circle at 9 m/s and the Otter, noise, latency, dropouts); a 10 km jump, a 50 m jump,
a frozen fix, fixes stamped ahead, and a second sender (system 77) are refused and counted
with the estimate staying on the boat; a source that keeps being refused trips the failsafe."""

from __future__ import annotations

import dataclasses
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.config import AutopilotConfig, ConfigError, autopilot_config
from autopilot.navigation import NavEstimator
from autopilot.navigation.trust import NavTrust, TrustLimits
from core.geodesy import Home, geodetic_from_ned
from sitl.sensors import SensorConfig, SensorSuite

from test_sensors_estimator import NOISY, wire

HOME = Home(63.4305, 10.3951, 0.0)
SOURCE = (1, 220)            # the SITL: system 1, MAV_COMP_ID_GPS
ENC = mavlink2.MAVLink(None, srcSystem=1, srcComponent=220)


def paper_circle(t):
    """The paper's 300 m circle at 9 m/s (r = 0.03 rad/s)."""
    psi = 0.03 * t
    return [300.0 * math.sin(psi), -300.0 * math.cos(psi) + 300.0, psi, 9.0, 0.0, 0.03], (0.0, 0.0)


def otter(t):
    """The Otter at up to 2 m/s, accelerating from rest and turning."""
    u = min(2.0, 0.2 * t)
    return [0.1 * t * t if t < 10 else 10.0 + 2.0 * (t - 10.0), 0.0, 0.1 * math.sin(0.2 * t), u, 0.05,
            0.02 * math.cos(0.2 * t)], (0.2 if t < 10 else 0.0, 0.0)


class Link:
    """Feeds an estimator as the runner does: a step's messages at the previous tick's time,
    then its SYSTEM_TIME (the source's clock) at the new one."""

    def __init__(self, est: NavEstimator, dt_s: float = 0.02) -> None:
        self.est, self.dt_s, self.now_s = est, dt_s, 0.0
        self.refused = 0

    def step(self, t_s: float, msgs: list, src=SOURCE) -> None:
        msgs = list(msgs) + [ENC.system_time_encode(0, int(round(t_s * 1000)))]
        for m in wire(msgs, src=src):
            self.refused += not self.est.feed(m, self.now_s)
        self.now_s = t_s


def trusted(**kw) -> NavEstimator:
    return NavEstimator(HOME, max_age_s=0.5, extrapolate=True, trust=NavTrust(TrustLimits(source=SOURCE, **kw)))


def fly(est, truth, t_end_s, cfg=None, dt_s=0.02, attack=None):
    """Run the honest source for ``t_end_s`` (``cfg`` default: the sensors at HOME);
    ``attack(t, link)`` may add messages each step. Returns the link and the largest
    distance of the estimate from the truth."""
    suite, link = SensorSuite(cfg or SensorConfig(home=HOME)), Link(est, dt_s)
    worst = 0.0
    for k in range(int(round(t_end_s / dt_s)) + 1):
        t = k * dt_s
        state, acc = truth(t)
        link.step(t, suite.sample(t, state, acc))
        if attack is not None:
            attack(t, link)
        meas = est.measurement(link.now_s)
        if meas is not None:
            worst = max(worst, math.hypot(meas.x_m - state[0], meas.y_m - state[1]))
    return link, worst


REFUSALS = ("foreign", "unsigned", "future", "stale_stamp", "jump", "frozen", "out_of_order")


@pytest.mark.parametrize("truth,nav_hz,cfg", [
    (paper_circle, 50.0, {}), (paper_circle, 10.0, {}), (otter, 10.0, {}), (otter, 50.0, {}),
    (paper_circle, 10.0, dict(position_noise_std_m=0.5, velocity_noise_std_mps=0.1, latency_s=0.04,
                              dropout_probability=0.2, seed=3)),
], ids=["paper-50Hz", "paper-10Hz", "otter-10Hz", "otter-50Hz", "paper-noisy-late-lossy"])
def test_honest_fixes_are_never_refused(truth, nav_hz, cfg):
    est = trusted()
    sc = dataclasses.replace(NOISY if cfg else SensorConfig(home=HOME), nav_rate_hz=nav_hz, imu_rate_hz=50.0, **cfg)
    link, worst = fly(est, truth, 60.0, sc)
    assert link.refused == 0 and all(est.stats[k] == 0 for k in REFUSALS), est.stats
    assert est.stats["position"] >= 0.75 * 60 * nav_hz
    assert est.trust.condition(link.now_s) is None
    assert worst < (3.0 if cfg else 0.5)   # the truth functions are only roughly kinematic


def _fix(t_s, n_m, e_m, vn=9.0, ve=0.0, stamp_s=None):
    lat, lon, h = geodetic_from_ned(n_m, e_m, 0.0, HOME)
    ms = int(round(1000 * (t_s if stamp_s is None else stamp_s)))
    return ENC.global_position_int_encode(ms, round(lat * 1e7), round(lon * 1e7), round(h * 1000), 0,
                                          int(vn * 100), int(ve * 100), 0, 0)


def _jump(offset_m):
    def attack(t, link):
        if 20.0 <= t < 23.0 and round(t / 0.02) % 5 == 0:   # 10 Hz, for 3 s
            state, _ = paper_circle(t)
            link.step(link.now_s, [_fix(t, state[0] + offset_m, state[1])])
    return attack


@pytest.mark.parametrize("offset_m", [10_000.0, 50.0], ids=["10km", "50m"])
def test_a_jump_from_the_source_is_refused_and_trips_the_failsafe(offset_m):
    est = trusted()
    reasons = []

    def attack(t, link):
        _jump(offset_m)(t, link)
        reasons.append(est.trust.condition(link.now_s))

    link, worst = fly(est, paper_circle, 30.0, attack=attack)
    assert est.stats["jump"] == 30                       # every spoofed fix
    assert worst < 0.3                                   # the estimate stayed on the boat
    tripped = [r for r in reasons if r]
    assert tripped and "position jump beyond the boat's speed" in tripped[0]
    assert reasons[-1] is None                           # cleared once the spoofing stopped


def test_the_jump_allowance_grows_with_the_time_since_the_last_fix():
    trust = NavTrust(TrustLimits(source=SOURCE, max_speed_mps=20.0, accuracy_m=1.0))
    trust.accept_fix(0.0, 0.0, 0.0, 0.0)
    # 20 m/s * 0.1 s + 8.5 * 1 m + 0.05 m = 10.55 m
    assert trust.position_problem(0.1, 0.1, 10.5, 0.0, 1, 1, 0.0, 0.0) is None
    assert trust.position_problem(0.1, 0.1, 10.6, 0.0, 2, 2, 0.0, 0.0) == "jump"
    assert trust.position_problem(2.5, 2.5, 50.0, 0.0, 3, 3, 0.0, 0.0) is None   # 2.5 s later: 58.55 m
    trust.note_accuracy(4.0)                                                     # GPS_RAW_INT.h_acc
    assert trust.position_problem(0.1, 0.1, 36.0, 0.0, 4, 4, 0.0, 0.0) is None   # 2 + 34 + 0.05


def test_a_frozen_fix_is_refused_while_the_imu_says_the_boat_turns():
    est = trusted()
    held = {}
    suite, link = SensorSuite(SensorConfig(home=HOME, nav_rate_hz=10.0)), Link(est)
    for k in range(int(30.0 / 0.02)):
        t = k * 0.02
        state, acc = paper_circle(t)
        msgs = suite.sample(t, state, acc)
        if t >= 20.0:   # the position is replayed from t = 20 s on, with fresh time stamps
            for i, m in enumerate(msgs):
                if m.get_type() == "GLOBAL_POSITION_INT":
                    held.setdefault("m", m)
                    h = held["m"]
                    msgs[i] = ENC.global_position_int_encode(m.time_boot_ms, h.lat, h.lon, h.alt, 0, 0, 0, 0, 0)
        link.step(t, msgs)
    # 1 s of the same position while the gyro integrates 0.03 rad/s ... the frozen check
    # needs the heading change (0.1 rad, 3.3 s) or the reported velocity (0 here)
    assert est.stats["frozen"] > 0
    assert est.stats["frozen"] >= 10 * (30.0 - 20.0 - 3.4) - 1
    assert "position frozen while the boat moves" in est.trust.condition(link.now_s)
    assert est.measurement(link.now_s) is None            # no fix accepted since: stale


def test_a_frozen_fix_is_refused_when_its_own_velocity_says_it_moves():
    trust = NavTrust(TrustLimits(source=SOURCE, frozen_s=1.0))
    out = [trust.position_problem(0.1 * k, 0.1 * k, 0.0, 0.0, 7, 7, 2.0, 0.0) for k in range(15)]
    assert out[:10] == [None] * 10 and out[10:] == ["frozen"] * 5   # 1 s at 2 m/s: 2 m > 1 m


def test_a_boat_at_rest_is_not_frozen():
    est = trusted()
    link, _ = fly(est, lambda t: ([5.0, 5.0, 1.0, 0.0, 0.0, 0.0], (0.0, 0.0)), 20.0,
                  dataclasses.replace(NOISY, position_noise_std_m=0.0))
    assert est.stats["frozen"] == 0 and link.refused == 0


def test_fixes_stamped_ahead_are_refused_and_do_not_take_navigation_over():
    est = trusted()

    def attack(t, link):
        if 20.0 <= t < 25.0 and round(t / 0.02) % 5 == 0:
            state, _ = paper_circle(t)
            link.step(link.now_s, [_fix(t, state[0] + 30.0, state[1], stamp_s=t + 3.0)])

    link, worst = fly(est, paper_circle, 30.0, attack=attack)
    assert est.stats["future"] == 50 and est.stats["out_of_order"] == 0   # honest fixes kept coming
    assert worst < 0.3
    assert est.measurement(link.now_s) is not None


def test_stamps_far_behind_the_source_clock_are_refused():
    trust = NavTrust(TrustLimits(max_ahead_s=0.25, max_behind_s=2.0))
    trust.note_clock(100.0, 10.0)
    assert trust.stamp_problem(100.5 + 0.25, 10.5) is None
    assert trust.stamp_problem(100.5 + 0.26, 10.5) == "future"
    assert trust.stamp_problem(100.5 - 2.0, 10.5) is None
    assert trust.stamp_problem(100.5 - 2.01, 10.5) == "stale_stamp"
    assert trust.stamp_problem(1.7e9, 10.5, usec=True) is None   # UNIX time: not compared


def test_a_second_sender_is_ignored_and_the_estimate_stays_on_the_boat():
    est = trusted()

    def attack(t, link):
        if 20.0 <= t < 23.0:
            state, _ = paper_circle(t)
            link.step(link.now_s, [_fix(t, state[0] + 10_000.0, state[1]),
                                   ENC.attitude_encode(int(t * 1000), 0, 0, 2.0, 0, 0, 0),
                                   ENC.system_time_encode(0, int((t + 100) * 1000))], src=(77, 1))

    link, worst = fly(est, paper_circle, 30.0, attack=attack)
    assert est.stats["foreign"] == 150 * 4               # position, attitude, two SYSTEM_TIMEs a step
    assert est.trust.foreign_senders == {(77, 1)}
    assert worst < 0.3 and est.trust.condition(link.now_s) is None
    assert all(est.stats[k] == 0 for k in REFUSALS if k != "foreign")


def test_only_signed_navigation_when_required():
    est = NavEstimator(HOME, require_imu=False, trust=NavTrust(TrustLimits(source=SOURCE, require_signed=True)))
    m = wire([_fix(1.0, 0.0, 0.0)], src=SOURCE)[0]
    assert not est.feed(m, 1.0) and est.stats["unsigned"] == 1
    m._signed = True   # what pymavlink sets once the signature checked out
    assert est.feed(m, 1.0)


def test_trust_settings_from_the_autopilot_table():
    assert AutopilotConfig().trust_limits() == TrustLimits()
    lim = autopilot_config({"nav_source_system": 3, "nav_source_component": 1, "nav_max_speed_mps": 5.0}).trust_limits()
    assert lim.source == (3, 1) and lim.max_speed_mps == 5.0
    assert autopilot_config({"nav_source_system": 0}).trust_limits().source is None
    for bad in ({"nav_max_speed_mps": 0.0}, {"nav_source_component": 256}, {"nav_reject_count": 0},
                {"nav_require_signed": True}, {"can_conflict_action": "rtl"}, {"esc_node_id": 10}):
        with pytest.raises(ConfigError):
            autopilot_config(bad)


def test_velocity_and_gyro_noise_at_rest_never_make_a_frozen_fix():
    import random
    rng = random.Random(5)
    trust = NavTrust(TrustLimits(source=SOURCE))
    for k in range(20_000):   # 2000 s at 10 Hz; the integrated noise random-walks past 1 m
        t = 0.1 * k
        trust.note_imu(rng.gauss(0.0, 0.005), t)
        assert trust.position_problem(t, t, 0.0, 0.0, 7, 7, rng.gauss(0.0, 0.1), rng.gauss(0.0, 0.1)) is None


def _resume(est, pause_s: float, catch_up_rx_s: float = 0.002):
    """The paper circle's source at 50 Hz for 10 s, then silent for ``pause_s`` of the
    autopilot's time (a stalled SITL: its simulated time stands still), then resuming where
    it stopped and catching up (a burst every ``catch_up_rx_s``) until it is back on the
    wall clock, then 5 s more. Returns the link and, per step after the pause, (now_s, the
    failsafe's trust condition, whether a measurement is available)."""
    suite, link = SensorSuite(SensorConfig(home=HOME)), Link(est)
    after = []
    t = now = 0.0
    paused = False
    while t < 15.0 + 1e-9:
        if t > 10.0 and not paused:
            now, paused = now + pause_s, True      # the silence
        state, acc = paper_circle(t)
        msgs = list(suite.sample(t, state, acc)) + [ENC.system_time_encode(0, int(round(t * 1000)))]
        for m in wire(msgs, src=SOURCE):
            link.refused += not est.feed(m, now)
        if paused:
            after.append((now, est.trust.condition(now), est.measurement(now) is not None))
        t = round(t + 0.02, 10)
        # catching up: bursts back to back until the simulated time is on the wall clock again
        now = now + catch_up_rx_s if now > t else t
    return link, after


def test_a_resumed_source_backlog_is_taken_not_refused():
    """After a 3 s SITL stall the first burst is stamped 3 s behind the source's clock as
    carried on: it is the source's backlog (counted), not a refusal; no trust failsafe, and
    navigation is back with the first fix."""
    est = trusted()
    link, after = _resume(est, pause_s=3.0)
    assert link.refused == 0 and all(est.stats[k] == 0 for k in REFUSALS), est.stats
    assert est.trust.resumed == 1
    assert 1 <= est.trust.backlog <= 3       # the first burst: its fix, attitude, IMU sample (those due)
    assert all(cond is None for _, cond, _ in after)
    # navigation is back with the first position fix (10 Hz: within 5 catch-up bursts, 10 ms)
    # and stays
    first = next(i for i, (_, _, ok) in enumerate(after) if ok)
    assert after[first][0] - after[0][0] <= 0.01 and all(ok for _, _, ok in after[first:])


def test_a_stall_shorter_than_the_latency_allowance_is_no_resumption():
    est = trusted()
    link, after = _resume(est, pause_s=1.5)
    assert est.trust.resumed == 0 and est.trust.backlog == 0 and link.refused == 0


def test_stamps_behind_by_more_than_the_silence_are_still_refused():
    trust = NavTrust(TrustLimits(max_ahead_s=0.25, max_behind_s=2.0))
    trust.note_clock(100.0, 10.0)
    # silent 3 s, then a stamp 3 s + 2 s behind the carried clock: the most a resumed source may be
    assert trust.stamp_problem(100.0 - 2.0, 13.0) is None and trust.resumed == 1 and trust.backlog == 1
    assert trust.stamp_problem(100.0 - 2.01, 13.0) == "stale_stamp"
    trust.note_clock(100.02, 13.0)                     # the source's clock again: resumed
    assert trust.stamp_problem(100.02 - 0.5, 13.0) is None and trust.backlog == 1
    assert trust.stamp_problem(100.02 - 2.01, 13.0) == "stale_stamp"
    # without a SYSTEM_TIME: the offset of the last accepted fix, re-based by the next one
    trust = NavTrust(TrustLimits(max_ahead_s=0.25, max_behind_s=2.0))
    assert trust.stamp_problem(50.0, 10.0) is None       # as the estimator: checked, then accepted
    trust.accept_fix(50.0, 10.0, 0.0, 0.0)
    assert trust.stamp_problem(50.02, 14.0) is None and trust.backlog == 1   # silent 4 s: 3.98 s behind
    trust.accept_fix(50.02, 14.0, 0.0, 0.0)
    assert trust.stamp_problem(50.04 - 2.5, 14.02) == "stale_stamp"
