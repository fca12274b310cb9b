"""Failsafes as events, run level: the runner in-process (a virtual CAN bus, a fake
ground-station link) through a 2.5 s navigation outage (the source keeps its SYSTEM_TIME
ticks, its fixes pause) gives one entry and one exit event, one STATUSTEXT each and the
counts in the summary; a CAN conflict is an entry and, once it stops, an exit."""

from __future__ import annotations

import dataclasses
import time

import pytest

from autopilot.clock import LockstepClock
from autopilot.runner import AutopilotRunner
from autopilot.setup import autopilot_setup
from core.scenario import load_scenario
from drivers.can_bus import open_bus
from sitl.sensors import SensorConfig, SensorSuite

from fakes import RecordingLink
from test_can_trust import OWN, _cmd, _virtual
from test_nav_trust import ENC, paper_circle, wire

NAV = ("GLOBAL_POSITION_INT", "ATTITUDE")


class Rig:
    def __init__(self, **autopilot) -> None:
        sc = autopilot_setup(load_scenario("paper_circle").autopilot_view())
        sc = dataclasses.replace(sc, config=dataclasses.replace(sc.config, **autopilot))
        self.can = _virtual()
        self.bus = open_bus(self.can)
        self.log: list[str] = []
        self.gcs = RecordingLink()
        self.runner = AutopilotRunner(sc, RecordingLink(), self.bus, LockstepClock(), log=self.log.append, gcs=self.gcs)
        self.suite = SensorSuite(SensorConfig(nav_rate_hz=50.0, imu_rate_hz=50.0))
        self.k = 0

    def messages(self, t: float, nav: bool) -> list:
        """The SITL's messages at ``t`` (without the navigation ones unless ``nav``)."""
        state, acc = paper_circle(t)
        return [m for m in self.suite.sample(t, state, acc) if nav or m.get_type() not in NAV]

    def step(self, nav: bool = True) -> None:
        r, t = self.runner, self.k * 0.02
        for m in wire(self.messages(t, nav) + [ENC.system_time_encode(0, int(round(t * 1000)))], src=(1, 220)):
            r._feed(m)
        while r.schedule.due(r.clock.now()):
            r.step(r.schedule.next_deadline_s)
        r._drain_can()
        self.k += 1


@pytest.fixture
def rig():
    made = []

    def make(**kw):
        made.append(Rig(**kw))
        return made[-1]
    yield make
    for r in made:
        r.bus.shutdown()


def test_a_navigation_outage_of_2_5_s_is_one_entry_and_one_exit(rig):
    r = rig()
    for _ in range(250):                  # 5 s of tracking
        r.step()
    for _ in range(125):                  # 2.5 s without fixes (50 Hz), the ticks go on
        r.step(nav=False)
    for _ in range(250):
        r.step()
    run = r.runner
    fs_lines = [line for line in r.log if "FAILSAFE" in line]
    ok_lines = [line for line in r.log if "navigation OK" in line]
    assert len(fs_lines) == 1 and "navigation stale (age 0.52 s > 0.5 s): zero thrust" in fs_lines[0]
    assert len(ok_lines) == 2       # the first fix, and the end of the outage with its duration
    assert "navigation OK (nav_stale cleared after 2.02 s): tracking" in ok_lines[1]
    texts = r.gcs.texts()
    assert sum("FAILSAFE" in t for t in texts) == 1 and sum("nav_stale cleared" in t for t in texts) == 1
    events = [text for _, text in run.events]
    assert sum("FAILSAFE" in t for t in events) == 1 and sum("nav_stale cleared" in t for t in events) == 1
    s = run.summary()
    assert s["failsafes"]["nav_stale"] == {"entries": 1, "total_s": pytest.approx(2.02),
                                           "longest_s": pytest.approx(2.02), "active": False}
    assert list(s["failsafes"]) == ["nav_untrusted", "nav_stale", "source_silent", "can_conflict", "gcs_lost",
                                    "battery_critical", "battery_low", "fence_breach"]
    assert all(v["entries"] == 0 for k, v in s["failsafes"].items() if k != "nav_stale")
    assert s["counters"]["failsafe_steps"] == 101 and run.failsafe is None
    assert s["failsafe_texts_not_sent"] == 0


def test_a_can_conflict_is_one_entry_and_one_exit(rig):
    r = rig(can_conflict_action="hold")
    with open_bus(r.can) as rogue:
        for _ in range(100):
            r.step()
        for k in range(10):               # 10 transfers over 0.2 s: one conflict
            for f in _cmd(OWN, tid=k):
                rogue.send(f)
            time.sleep(0.01)
            r.step()
        for _ in range(100):              # quiet for 2 s (hold_s 1 s): the conflict ends
            r.step()
    lines = [line for line in r.log if "FAILSAFE" in line or "can_conflict" in line]
    assert len(lines) == 2 and lines[0].endswith(": HOLD") and "can_conflict cleared after" in lines[1]
    c = r.runner.summary()["failsafes"]["can_conflict"]
    assert c["entries"] == 1 and not c["active"] and 1.0 < c["total_s"] < 1.3
    texts = r.gcs.texts()
    assert sum(t.startswith("FAILSAFE: CAN node-id conflict") for t in texts) == 1
    assert sum("can_conflict cleared" in t for t in texts) == 1
