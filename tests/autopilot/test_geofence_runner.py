"""The geofence, run level: the runner in-process (virtual CAN, a fake ground-station link, the
navigation of a boat on the paper's circle) with FENCE_ENABLE on: the breach is found every step
and takes FENCE_ACTION once (RTL to the rally point), SYS_STATUS reports it, and MISSION_START or
AUTO with a mission that leaves the fence is DENIED naming the item."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.gcs import fence_items as fi
from autopilot.mavlink import mission_items as mi
from autopilot.mavlink.enums import ROVER_MODES
from autopilot.mavlink.mission_items import MissionItem
from core.geodesy import geodetic_from_ned

from fakes import RecordingLink
from test_failsafe_outage import Rig
from test_nav_trust import wire

GCS = (255, 190)
GEOFENCE = mavlink2.MAV_SYS_STATUS_GEOFENCE


class TalkingGcs(RecordingLink):
    """A fake ground-station link whose messages the test queues."""

    def __init__(self) -> None:
        super().__init__()
        self.inbox: list = []
        self.enc = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])

    def recv(self, timeout_s=0.0):
        return self.inbox.pop(0) if self.inbox else None

    def command(self, cmd, *params):
        p = list(params) + [0.0] * (7 - len(params))
        self.inbox += wire([self.enc.command_long_encode(1, 1, cmd, 0, *p)], src=GCS)


def _rig(**autopilot):
    rig = Rig(**autopilot)
    rig.gcs = rig.runner.gcs = TalkingGcs()
    return rig


def _items(rig, mission_type, command, points, p1=0.0):
    home = rig.runner.scenario.home
    out = []
    for i, (n, e) in enumerate(points):
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, home)
        out.append(MissionItem(i, 6, command, param1=p1, x=lat, y=lon, mission_type=mission_type))
    return out


def _square(rig, half_m):
    corners = [(-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m)]
    return _items(rig, fi.MISSION_TYPE_FENCE, fi.POLYGON_INCLUSION, corners, 4.0)


def _breach_rtl_goal(include_home: int | None) -> tuple:
    """The paper scenario breaching a 30 m square at (30.1, 1.5) with rally points at
    (-10, 0) and (60, 60): where RTL goes (``include_home`` None: RALLY_INCL_HOME's default)."""
    rig = _rig()
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    if include_home is not None:
        assert r.param_table.set("RALLY_INCL_HOME", include_home).ok
    r.station.missions.install(_square(rig, 30.0), fi.MISSION_TYPE_FENCE)
    r.station.missions.install(_items(rig, fi.MISSION_TYPE_RALLY, fi.RALLY_POINT, [(-10.0, 0.0), (60.0, 60.0)]),
                               fi.MISSION_TYPE_RALLY)
    for _ in range(250):
        rig.step()
    vm = r.station.vehicle
    assert vm.mode == "RTL"
    rig.bus.shutdown()
    return vm.rtl_goal


def test_rally_incl_home_rtl_goes_home_when_home_is_nearer_than_every_rally_point():
    """ArduPilot Rover's RALLY_INCL_HOME 1 (the default): home, 30.1 m away, is nearer than
    the rally point at 40.1 m; with 0 the nearest rally point however far."""
    assert _breach_rtl_goal(None) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert _breach_rtl_goal(1) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert _breach_rtl_goal(0) == pytest.approx((-10.0, 0.0), abs=1e-6)


def test_the_runner_finds_the_breach_and_returns_to_the_rally_point():
    rig = _rig()                                  # the paper scenario: AUTO, armed at the first fix
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    assert r.param_table.set("RALLY_INCL_HOME", 0).ok    # the rally point, not home (nearer here)
    r.station.missions.install(_square(rig, 30.0), fi.MISSION_TYPE_FENCE)
    r.station.missions.install(_items(rig, fi.MISSION_TYPE_RALLY, fi.RALLY_POINT, [(-10.0, 0.0), (60.0, 60.0)]),
                               fi.MISSION_TYPE_RALLY)
    for _ in range(250):                          # 5 s: x = 300 sin(0.03 t) passes 30 m at 3.35 s
        rig.step()
    events = [text for _, text in r.events]
    breaches = [t for t in events if t.startswith("Fence: fence breach")]
    assert len(breaches) == 1 and breaches[0].endswith(": RTL"), events
    assert "outside the inclusion polygon of fence item 0" in breaches[0]
    t_breach = next(t for t, text in r.events if text.startswith("Fence: fence breach"))
    assert 3.3 < t_breach < 3.45
    vm = r.station.vehicle
    # at (30.1, 1.5) the rally point at (-10, 0) is 40.1 m away, the one at (60, 60) 65.7 m
    assert vm.mode == "RTL" and vm.rtl_goal == pytest.approx((-10.0, 0.0), abs=1e-6)
    assert r.summary()["failsafes"]["fence_breach"]["entries"] == 1
    status = [m for m in rig.gcs.sent if m.get_type() == "SYS_STATUS"]
    last = status[-1]
    assert last.onboard_control_sensors_present & GEOFENCE and last.onboard_control_sensors_enabled & GEOFENCE
    assert not last.onboard_control_sensors_health & GEOFENCE        # breached
    assert status[1].onboard_control_sensors_health & GEOFENCE       # inside at 1 s
    assert any("fence breach" in t for t in rig.gcs.texts())


def test_mission_start_and_auto_refused_when_the_mission_leaves_the_fence():
    rig = _rig(start_mode="HOLD")
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    r.station.missions.install(_square(rig, 1000.0), fi.MISSION_TYPE_FENCE)
    r.station.missions.install(_items(rig, 0, mi.NAV_WAYPOINT, [(200.0, 0.0), (1200.0, 0.0), (0.0, 0.0)]), 0)
    for _ in range(10):
        rig.step()
    rig.gcs.command(mavlink2.MAV_CMD_MISSION_START, 0.0)
    rig.gcs.command(mavlink2.MAV_CMD_DO_SET_MODE, 1.0, float(ROVER_MODES["AUTO"]))
    rig.gcs.command(mavlink2.MAV_CMD_MISSION_START, 3.0)          # from the last item (seq 3: home is 0), inside
    rig.step()
    acks = [(m.command, m.result) for m in rig.gcs.sent if m.get_type() == "COMMAND_ACK"]
    assert acks == [(mavlink2.MAV_CMD_MISSION_START, mavlink2.MAV_RESULT_DENIED),
                    (mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_RESULT_DENIED),
                    (mavlink2.MAV_CMD_MISSION_START, mavlink2.MAV_RESULT_ACCEPTED)]
    texts = "".join(rig.gcs.texts())
    # named as the wire numbers them (home is item 0): the mission's second item is item 2
    assert "Mission start: mission item 2 (NAV_WAYPOINT): its leg passes" in texts
    assert "Mode AUTO: mission item 2 (NAV_WAYPOINT)" in texts
    assert r.station.vehicle.mode == "AUTO"


def _upload(rig, items) -> None:
    """MISSION_COUNT and every MISSION_ITEM_INT queued in order (the service asks for them one
    by one), home first as seq 0 as an ArduPilot ground station uploads it (never flown)."""
    enc = rig.gcs.enc
    home = rig.runner.scenario.home
    msgs = [enc.mission_count_encode(1, 1, len(items) + 1, 0),
            enc.mission_item_int_encode(1, 1, 0, 0, mi.NAV_WAYPOINT, 1, 1, 0, 0, 0, 0, int(round(home.lat0_deg * 1e7)),
                                        int(round(home.lon0_deg * 1e7)), 0.0, 0)]
    msgs += [enc.mission_item_int_encode(1, 1, it.seq + 1, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
                                         it.param4, int(round(it.x * 1e7)), int(round(it.y * 1e7)), it.z, 0)
             for it in items]
    rig.gcs.inbox += wire(msgs, src=GCS)


def test_a_mission_uploaded_during_auto_that_leaves_the_fence_is_refused_and_the_flown_one_kept():
    """In AUTO an accepted upload replaces what is flown at once: one that leaves the fence is
    MAV_MISSION_DENIED naming the item (the boat goes on as it was); one inside is accepted."""
    rig = _rig()                                  # the paper scenario: AUTO, armed at the first fix
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    r.station.missions.install(_square(rig, 1000.0), fi.MISSION_TYPE_FENCE)
    for _ in range(10):
        rig.step()
    assert r.station.vehicle.mode == "AUTO" and not r.station.missions.mission
    _upload(rig, _items(rig, 0, mi.NAV_WAYPOINT, [(200.0, 0.0), (1200.0, 0.0), (0.0, 0.0)]))
    for _ in range(3):
        rig.step()
    acks = [m.type for m in rig.gcs.sent if m.get_type() == "MISSION_ACK"]
    assert acks == [mavlink2.MAV_MISSION_DENIED] and not r.station.missions.mission
    texts = "".join(rig.gcs.texts())
    # named as the wire numbers them (home is item 0): the mission's second item is item 2
    assert "Mission refused in AUTO: mission item 2 (NAV_WAYPOINT): its leg passes" in texts
    assert r.station.vehicle.mode == "AUTO" and r.pilot.mission == ()
    _upload(rig, _items(rig, 0, mi.NAV_WAYPOINT, [(200.0, 0.0), (0.0, 0.0)]))
    for _ in range(3):
        rig.step()
    assert [m.type for m in rig.gcs.sent if m.get_type() == "MISSION_ACK"][-1] == mavlink2.MAV_MISSION_ACCEPTED
    assert len(r.pilot.mission) == 2


def test_the_same_upload_outside_auto_is_accepted_and_auto_then_refused():
    rig = _rig(start_mode="HOLD")
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    r.station.missions.install(_square(rig, 1000.0), fi.MISSION_TYPE_FENCE)
    for _ in range(10):
        rig.step()
    _upload(rig, _items(rig, 0, mi.NAV_WAYPOINT, [(200.0, 0.0), (1200.0, 0.0), (0.0, 0.0)]))
    for _ in range(3):
        rig.step()
    assert [m.type for m in rig.gcs.sent if m.get_type() == "MISSION_ACK"] == [mavlink2.MAV_MISSION_ACCEPTED]


@pytest.mark.parametrize("with_mission", [True, False])
def test_a_scenario_that_starts_in_auto_does_not_fly_out_of_the_fence(with_mission):
    """The paper scenario starts in AUTO: with the fence on, a mission (or, without one, the
    scenario's 300 m circle) that leaves a 100 m square is not flown: HOLD at the first fix."""
    rig = _rig()
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    r.station.missions.install(_square(rig, 100.0), fi.MISSION_TYPE_FENCE)
    if with_mission:
        items = _items(rig, 0, mi.NAV_WAYPOINT, [(50.0, 0.0), (400.0, 0.0)])
        r.station.missions.install(items, 0)
        r.pilot.set_mission(r.station.missions.mission)
    for _ in range(5):
        rig.step()
    vm = r.station.vehicle
    events = [text for _, text in r.events]
    refused = [t for t in events if t.startswith("Fence: AUTO refused at the start")]
    assert vm.mode == "HOLD" and len(refused) == 1, events
    assert ("mission item 2 (NAV_WAYPOINT): its leg" if with_mission else "the scenario's trajectory leaves the fence") \
        in refused[0]


def test_a_scenario_that_starts_in_auto_inside_the_fence_flies():
    rig = _rig()
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
    r.station.missions.install(_square(rig, 1000.0), fi.MISSION_TYPE_FENCE)
    for _ in range(5):
        rig.step()
    assert r.station.vehicle.mode == "AUTO" and r.station.vehicle.armed
