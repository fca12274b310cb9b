"""The geofence, run level: the runner in-process (virtual CAN, a fake ground-station link, the
navigation of a boat on the paper's circle) with FENCE_ENABLE on: the breach is found every step
and takes FENCE_ACTION once (RTL to the rally point), SYS_STATUS reports it, and MISSION_START or
AUTO with a mission that leaves the fence is DENIED naming the item."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.gcs import fence_items as fi
from autopilot.gcs import mission_items as mi
from autopilot.gcs.mavlink_enums import ROVER_MODES
from autopilot.gcs.mission_items import MissionItem
from core.geodesy import geodetic_from_ned

from test_failsafe_outage import FakeGcs, Rig
from test_nav_trust import wire

GCS = (255, 190)
GEOFENCE = mavlink2.MAV_SYS_STATUS_GEOFENCE


class TalkingGcs(FakeGcs):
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


def test_the_runner_finds_the_breach_and_returns_to_the_rally_point():
    rig = _rig()                                  # the paper scenario: AUTO, armed at the first fix
    r = rig.runner
    assert r.param_table.set("FENCE_ENABLE", 1).ok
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
