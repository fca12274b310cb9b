"""Trusted CAN: ESC feedback only from the configured ESC node; a node-id conflict or a
second RawCommand publisher is detected within one control period (event, STATUSTEXT,
disarm or HOLD, in the summary). Real python-can buses: ``virtual`` and a can_remote
server on loopback, with foreign frames injected from another bus."""

from __future__ import annotations

import dataclasses
import time
import uuid

import pytest

from autopilot.can_monitor import CanMonitor
from autopilot.clock import LockstepClock
from autopilot.runner import AutopilotRunner
from autopilot.setup import autopilot_setup
from core.scenario import load_scenario
from drivers.can_bus import CanConfig, CanRemoteServer, find_free_port, open_bus
from drivers.dronecan_codec import (Decoder, RawCommand, encode_esc_status, encode_node_status,
                                    encode_raw_command)
from sitl.sensors import SensorConfig, SensorSuite

from fakes import RecordingLink
from test_nav_trust import ENC, _fix, paper_circle, wire

OWN, ESC, ROGUE = 10, 20, 42


def _esc(node, i=0, rpm=1000, tid=0):
    return encode_esc_status(i, rpm, 12.0, 1.0, 300.0, 10, 0, node, tid)


def _cmd(node, raw=(-600, -600), tid=0):
    return encode_raw_command(list(raw), node, tid)


def _decoded(frames):
    dec = Decoder()
    return [m for m in (dec.feed(f) for f in frames) if m is not None]


# -- the pure core --------------------------------------------------------------------------

def test_monitor_takes_esc_status_only_from_the_esc_node():
    mon = CanMonitor(OWN, (ESC,))
    assert [mon.feed(m, 0.0) for m in _decoded(_esc(ESC) + _esc(33) + _esc(ESC, 1))] == [True, False, True]
    assert mon.stats["esc_status"] == 2 and mon.stats["foreign_esc_status"] == 1
    assert mon.condition(0.0) is None and mon.take_new() == []


def test_monitor_detects_a_node_id_conflict_at_the_publishers_second_transfer():
    mon = CanMonitor(OWN, (ESC,), hold_s=1.0)
    for k, t in enumerate((1.0, 1.02, 1.04)):      # a publisher numbers its transfers 0, 1, 2
        for m in _decoded(_cmd(OWN, tid=k)):
            mon.feed(m, t)
        assert (mon.condition(t) is None) == (k == 0)
    assert mon.condition(1.04).startswith("CAN node-id conflict: node 10 (this autopilot's id) sent a RawCommand")
    assert [t for t, _ in mon.take_new()] == [1.02] and mon.take_new() == []
    for m in _decoded(encode_node_status(5, 0, 0, 0, OWN, 7) + encode_node_status(6, 0, 0, 0, OWN, 8)):
        mon.feed(m, 1.5)                          # the same trip: no new event
    assert mon.take_new() == [] and mon.stats["node_id_conflicts"] == 5
    assert mon.condition(2.5) is not None and mon.condition(2.51) is None   # nothing for 1 s: cleared
    with pytest.raises(ValueError):
        CanMonitor(OWN, (OWN,))


def test_monitor_confirms_a_second_publisher_but_not_lone_frames_of_garbage():
    mon = CanMonitor(OWN, (ESC,), hold_s=1.0)
    for node, tid, t in ((ROGUE, 3, 0.0), (43, 9, 0.1), (ROGUE, 7, 0.5), (ROGUE, 12, 1.6), (43, 10, 1.5)):
        for m in _decoded(_cmd(node, tid=tid)):
            mon.feed(m, t)
    assert mon.take_new() == []                   # ids not consecutive, or over 1 s apart
    assert mon.stats["foreign_raw_commands"] == 5 and mon.publishers == {ROGUE, 43}
    for tid, t in ((20, 2.0), (25, 2.1)):        # three of any ids within 1 s
        for m in _decoded(_cmd(ROGUE, tid=tid)):
            mon.feed(m, t)
    assert mon.take_new() == [(2.1, "second RawCommand publisher on CAN: node 42")]


# -- real buses -------------------------------------------------------------------------------

def _virtual():
    return CanConfig("virtual", f"trust-{uuid.uuid4().hex}-bus")


def _drain(bus, mon, now_s=0.0, timeout_s=1.0, want=1):
    """Receive until ``want`` transfers decoded (or the time is up); feed the monitor."""
    dec, got = Decoder(), []
    deadline = time.monotonic() + timeout_s
    while len(got) < want and time.monotonic() < deadline:
        f = bus.recv(timeout=0.05)
        if f is not None and (m := dec.feed(f)) is not None:
            got.append((m, mon.feed(m, now_s)))
    return got


def test_foreign_frames_on_a_virtual_bus_are_told_apart():
    cfg = _virtual()
    with open_bus(cfg) as autopilot, open_bus(cfg) as esc, open_bus(cfg) as rogue:
        mon = CanMonitor(OWN, (ESC,))
        for f in _cmd(OWN, (100, 100)):
            autopilot.send(f)              # its own command: never comes back to it
        for f in _esc(ESC) + _esc(33):
            esc.send(f)
        for f in _cmd(OWN) + _cmd(ROGUE):
            rogue.send(f)
        got = _drain(autopilot, mon, want=4)
    kinds = [(type(m).__name__, m.source_node_id, used) for m, used in got]
    assert kinds == [("EscStatus", ESC, True), ("EscStatus", 33, False), ("RawCommand", OWN, False),
                     ("RawCommand", ROGUE, False)]
    assert mon.stats == {"esc_status": 1, "foreign_esc_status": 1, "node_id_conflicts": 1, "foreign_raw_commands": 1,
                         "battery_info": 0, "foreign_battery_info": 0}


def test_can_remote_does_not_echo_a_clients_own_frames_but_delivers_a_rogues():
    with CanRemoteServer(port=find_free_port()) as server:
        cfg = server.client_config()
        with open_bus(cfg) as autopilot, open_bus(cfg) as esc, open_bus(cfg) as rogue:
            mon = CanMonitor(OWN, (ESC,))
            for f in _cmd(OWN, (100, 100)):
                autopilot.send(f)
            seen_by_esc = _drain(esc, CanMonitor(ESC, (99,)), want=1)
            assert [type(m) for m, _ in seen_by_esc] == [RawCommand]   # it went out on the bus ...
            assert autopilot.recv(timeout=0.3) is None                   # ... and not back to its sender
            for f in _cmd(OWN, tid=0) + _cmd(OWN, tid=1):
                rogue.send(f)
            got = _drain(autopilot, mon, want=2, timeout_s=3.0)
    assert [m.source_node_id for m, _ in got] == [OWN, OWN]
    assert mon.condition(0.0).startswith("CAN node-id conflict")


# -- the runner, in-process on a virtual bus -------------------------------------------------

class Harness:
    """The autopilot runner's loop (``run``) driven step by step, with the SITL's messages."""

    def __init__(self, **autopilot):
        sc = autopilot_setup(load_scenario("paper_circle").autopilot_view())
        sc = dataclasses.replace(sc, config=dataclasses.replace(sc.config, **autopilot))
        self.cfg = _virtual()
        self.bus = open_bus(self.cfg)
        self.events = []
        self.runner = AutopilotRunner(sc, RecordingLink(), self.bus, LockstepClock(), log=self.events.append)
        self.suite = SensorSuite(SensorConfig(nav_rate_hz=50.0, imu_rate_hz=50.0))
        self.k = 0

    def step(self, extra=(), src=(1, 220)):
        r, t = self.runner, self.k * 0.02
        state, acc = paper_circle(t)
        for m in wire(self.suite.sample(t, state, acc) + [ENC.system_time_encode(0, int(round(t * 1000)))],
                      src=(1, 220)):
            r._feed(m)
        for m in wire(list(extra), src=src) if extra else []:
            r._feed(m)
        while r.schedule.due(r.clock.now()):
            r.step(r.schedule.next_deadline_s)
        r._drain_can()
        self.k += 1

    def close(self):
        self.bus.shutdown()


@pytest.fixture
def harness():
    made = []

    def make(**kw):
        made.append(Harness(**kw))
        return made[-1]
    yield make
    for h in made:
        h.close()


def _commands(bus):
    dec, out = Decoder(), []
    while (f := bus.recv(timeout=0.0)) is not None:
        m = dec.feed(f)
        if isinstance(m, RawCommand) and m.source_node_id == OWN:
            out.append(m.cmd)
    return out


@pytest.mark.parametrize("action", ["disarm", "hold"])
def test_runner_acts_on_a_node_id_conflict_within_one_control_period(harness, action):
    h = harness(can_conflict_action=action)
    with open_bus(h.cfg) as rogue, open_bus(h.cfg) as esc_side:
        for _ in range(100):
            h.step()
        vm = h.runner.station.vehicle
        assert vm.armed and vm.mode == "AUTO" and h.runner.failsafe is None
        _commands(esc_side)
        t_attack = h.runner.clock.now()
        for f in _cmd(OWN, tid=4) + _cmd(OWN, tid=5):   # a publisher's two transfers
            rogue.send(f)
        time.sleep(0.05)                 # on the wire before the next step
        h.step()                         # the next control step: detected after it
        conflicts = h.runner.summary()["trust"]["can_conflicts"]
        assert len(conflicts) == 1 and conflicts[0]["t_s"] - t_attack <= 0.02 + 1e-9
        assert conflicts[0]["reason"].startswith("CAN node-id conflict: node 10")
        assert conflicts[0]["result"] == ("disarmed" if action == "disarm" else "HOLD")
        text = [e for e in h.events if "CAN node-id conflict" in e]
        assert len(text) == 1 and text[0].endswith(": disarmed" if action == "disarm" else ": HOLD")
        assert any("CAN node-id conflict" in t for _, t in h.runner.events)   # also announced (STATUSTEXT)
        for _ in range(5):
            h.step()
        if action == "disarm":
            assert not vm.armed and _commands(esc_side)[-1] == (0, 0)
        else:
            assert vm.mode == "HOLD"


def test_runner_takes_esc_feedback_only_from_the_esc_node(harness):
    h = harness()
    with open_bus(h.cfg) as rogue, open_bus(h.cfg) as esc:
        h.step()
        for f in _esc(ESC, 0, 500) + _esc(ESC, 1, 700):
            esc.send(f)
        for f in _esc(33, 0, 9999):
            rogue.send(f)
        time.sleep(0.05)
        h.step()
    can = h.runner.summary()["trust"]["can"]
    assert h.runner.esc_rpm == [500, 700] and h.runner.counters["esc_status"] == 2
    assert can["foreign_esc_status"] == 1 and can["esc_status"] == 2


def _spoof(h, steps, src, clock_ahead_s=None):
    """``steps`` steps, each with a fix 10 km north of the boat (and a SYSTEM_TIME ahead) from ``src``."""
    for _ in range(steps):
        t = h.k * 0.02
        state, _ = paper_circle(t)
        extra = [_fix(t, state[0] + 10_000.0, state[1])]
        if clock_ahead_s is not None:
            extra.append(ENC.system_time_encode(0, int((t + clock_ahead_s) * 1000)))
        h.step(extra, src=src)


def test_runner_ignores_a_second_navigation_sender(harness):
    h = harness()
    for _ in range(50):
        h.step()
    _spoof(h, 50, (77, 1), clock_ahead_s=50.0)
    r = h.runner
    meas = r.estimator.measurement(r.clock.now())
    state, _ = paper_circle(r.clock.now())
    assert abs(meas.x_m - state[0]) < 0.5 and r.failsafe is None
    nav = r.summary()["navigation"]
    assert nav["foreign"] == 100 and r.summary()["trust"]["navigation_foreign_senders"] == [(77, 1)]
    assert r.clock.now() == pytest.approx(99 * 0.02)      # its SYSTEM_TIME is not the clock
    assert sum("navigation from system 77 component 1 ignored" in e for e in h.events) == 1


def test_runner_trips_the_navigation_failsafe_on_a_jumping_source(harness):
    h = harness()
    for _ in range(50):
        h.step()
    _spoof(h, 10, (1, 220))
    r = h.runner
    assert r.failsafe is not None and r.failsafe.startswith("navigation source rejected: position jump")
    assert r.summary()["navigation"]["jump"] == 10
    state, _ = paper_circle(r.clock.now())
    assert abs(r.estimator.measurement(r.clock.now()).x_m - state[0]) < 0.5
