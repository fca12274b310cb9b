"""Issue 11 items 1-3 over real pymavlink messages (no sockets): one ArduPilot-Rover identity,
AUTOPILOT_VERSION, REQUEST_MESSAGE answers, mission progress (MISSION_CURRENT state and
mode, MISSION_ITEM_REACHED), DO_CHANGE_SPEED re-planning the mission in progress."""

from __future__ import annotations

import math
from importlib import metadata

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot.gcs import identity
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.pilot import Pilot
from autopilot.gcs.station import GroundStation
from autopilot.gcs.telemetry import VehicleState
from autopilot.gcs.vehicle import VehicleContext
from autopilot.guidance.trajectory import paper_circle
from autopilot.params.spec import ParamSpec
from autopilot.params.table import ParamTable
from core.geodesy import Home, geodetic_from_ned

HOME = Home(63.4305, 10.3951, 0.0)
CTX = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=0.0, y_m=0.0, psi_rad=0.0,
                     mission_count=3)
NAV = VehicleState(x_m=1.0, y_m=2.0, psi_rad=0.1)
R = m2


def gcs_msg(build, src=255):
    gcs = m2.MAVLink(None, srcSystem=src, srcComponent=190)
    return m2.MAVLink(None).parse_buffer(build(gcs).pack(gcs))[0]


def waypoints(points=((10.0, 0.0), (10.0, 10.0), (0.0, 10.0)), accept_m=1.0):
    items = []
    for seq, (n, e) in enumerate(points):
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
        items.append(MissionItem(seq=seq, frame=6, command=16, param2=accept_m, x=lat, y=lon))
    return items


@pytest.fixture
def station():
    table = ParamTable([ParamSpec("ASMC_LAMBDA", 4.5, 0.1, 20.0, "m/s", "approach speed")])
    return GroundStation(m2.MAVLink(None, srcSystem=1, srcComponent=1), HOME, table, mission=waypoints(),
                         uid=identity.uid_for("otter"))


def command(stn, cmd, *p, t=0.0, state=NAV, ctx=CTX, as_int=False):
    p = tuple(p) + (0.0,) * (7 - len(p))
    if as_int:
        build = lambda g: g.command_int_encode(1, 1, 0, cmd, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6])  # noqa: E731
    else:
        build = lambda g: g.command_long_encode(1, 1, cmd, 0, *p)  # noqa: E731
    return stn.handle(gcs_msg(build), t, ctx, state)


def kinds(msgs):
    return [m.get_type() for m in msgs]


# --- 1. one identity ------------------------------------------------------------------------

def test_heartbeat_says_ardupilot_rover_boat(station):
    hb = station.telemetry.build("HEARTBEAT", 0.0, VehicleState(mode="GUIDED"))
    assert (hb.type, hb.autopilot) == (R.MAV_TYPE_SURFACE_BOAT, R.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert hb.custom_mode == 15 and hb.base_mode & R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


@pytest.mark.parametrize("p, result, mode", [
    ((129, 4, 4), R.MAV_RESULT_DENIED, "HOLD"),         # PX4: main 4 (AUTO) sub 4 (MISSION): not a Rover mode
    ((1, 15, 0), R.MAV_RESULT_ACCEPTED, "GUIDED"),      # Rover GUIDED, as ArduPilot clients send it
    ((129, 15, 0), R.MAV_RESULT_ACCEPTED, "GUIDED"),    # the armed flag in base mode changes nothing
    ((1, 5, 0), R.MAV_RESULT_DENIED, "HOLD"),           # Rover LOITER: a Rover mode this boat has not
    ((1, 99, 0), R.MAV_RESULT_DENIED, "HOLD"),
])
def test_a_mode_command_not_understood_is_refused(station, p, result, mode):
    out = command(station, R.MAV_CMD_DO_SET_MODE, *p)
    assert out[0].get_type() == "COMMAND_ACK" and out[0].result == result
    assert station.vehicle.mode == mode
    if result != R.MAV_RESULT_ACCEPTED:
        assert "STATUSTEXT" in kinds(out)


# --- 2. AUTOPILOT_VERSION and REQUEST_MESSAGE ----------------------------------------------

def check_version(msg):
    assert msg.get_type() == "AUTOPILOT_VERSION"
    caps = msg.capabilities
    for bit in ("MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_C_CAST", "MAVLINK2", "SET_POSITION_TARGET_LOCAL_NED",
                "SET_POSITION_TARGET_GLOBAL_INT", "MISSION_FLOAT", "MISSION_FENCE", "MISSION_RALLY", "FTP"):
        assert caps & getattr(R, "MAV_PROTOCOL_CAPABILITY_" + bit), bit
    for bit in ("PARAM_ENCODE_BYTEWISE", "SET_ATTITUDE_TARGET", "TERRAIN"):
        assert not caps & getattr(R, "MAV_PROTOCOL_CAPABILITY_" + bit), bit
    major, minor, patch = (int(x) for x in metadata.version("usv-asmc").split(".")[:3])
    assert msg.flight_sw_version >> 8 == (major << 16) | (minor << 8) | patch
    assert msg.uid == identity.uid_for("otter") != 0


@pytest.mark.parametrize("as_int", [False, True])
def test_autopilot_version_on_request(station, as_int):
    out = command(station, R.MAV_CMD_REQUEST_MESSAGE, R.MAVLINK_MSG_ID_AUTOPILOT_VERSION, as_int=as_int)
    assert kinds(out) == ["COMMAND_ACK", "AUTOPILOT_VERSION"] and out[0].result == R.MAV_RESULT_ACCEPTED
    check_version(out[1])
    out = command(station, R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, as_int=as_int)
    assert kinds(out) == ["COMMAND_ACK", "AUTOPILOT_VERSION"] and out[0].result == R.MAV_RESULT_ACCEPTED
    check_version(out[1])
    assert command(station, R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0)[0].result == R.MAV_RESULT_DENIED


def test_autopilot_version_once_per_new_ground_station(station):
    hb = lambda g: g.heartbeat_encode(R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # noqa: E731
    assert kinds(station.handle(gcs_msg(hb), 0.0, CTX, NAV)) == ["AUTOPILOT_VERSION"]
    assert station.handle(gcs_msg(hb), 1.0, CTX, NAV) == []
    assert kinds(station.handle(gcs_msg(hb, src=254), 1.5, CTX, NAV)) == ["AUTOPILOT_VERSION"]
    boat = lambda g: g.heartbeat_encode(R.MAV_TYPE_SURFACE_BOAT, R.MAV_AUTOPILOT_GENERIC, 0, 0, 0)  # noqa: E731
    assert station.handle(gcs_msg(boat, src=7), 2.0, CTX, NAV) == []          # not a ground station


@pytest.mark.parametrize("name, state, result", [
    ("GLOBAL_POSITION_INT", NAV, R.MAV_RESULT_ACCEPTED),
    ("GLOBAL_POSITION_INT", VehicleState(), R.MAV_RESULT_TEMPORARILY_REJECTED),   # no fix yet: true
    ("MISSION_CURRENT", VehicleState(), R.MAV_RESULT_ACCEPTED),
    ("HOME_POSITION", VehicleState(), R.MAV_RESULT_ACCEPTED),
    ("OPTICAL_FLOW", NAV, R.MAV_RESULT_UNSUPPORTED),                              # a message we do not send
    ("CAMERA_INFORMATION", NAV, R.MAV_RESULT_UNSUPPORTED),
    ("WIND_COV", NAV, R.MAV_RESULT_UNSUPPORTED),
])
def test_request_message_answers(station, name, state, result):
    out = command(station, R.MAV_CMD_REQUEST_MESSAGE, getattr(R, "MAVLINK_MSG_ID_" + name), state=state)
    assert out[0].result == result
    assert kinds(out[1:]) == ([name] if result == R.MAV_RESULT_ACCEPTED else [])
    assert command(station, R.MAV_CMD_REQUEST_MESSAGE, 123456)[0].result == R.MAV_RESULT_UNSUPPORTED


@pytest.mark.parametrize("text, expected", [
    ("0.1.0", (0 << 24) | (1 << 16) | (0 << 8) | R.FIRMWARE_VERSION_TYPE_DEV),       # 0.y.z: development
    ("1.0.0", (1 << 24) | R.FIRMWARE_VERSION_TYPE_OFFICIAL),
    ("1.2.3.dev4", (1 << 24) | (2 << 16) | (3 << 8) | R.FIRMWARE_VERSION_TYPE_DEV),
    ("2.0", (2 << 24) | R.FIRMWARE_VERSION_TYPE_OFFICIAL),
    ("junk", R.FIRMWARE_VERSION_TYPE_DEV),
])
def test_flight_sw_version_layout(text, expected):
    assert identity.flight_sw_version(text) == expected


def test_uid_is_stable_and_per_boat():
    assert identity.uid_for("otter") == identity.uid_for("otter")
    assert len({identity.uid_for("otter"), identity.uid_for("otter", 2), identity.uid_for("viknes")}) == 3


# --- 3. mission progress --------------------------------------------------------------------

def test_mission_current_states_and_items_reached(station):
    def current(out):
        msgs = [m for m in out if m.get_type() == "MISSION_CURRENT"]
        return (msgs[-1].mission_state, msgs[-1].mission_mode) if msgs else None

    assert station.mission_current().mission_state == R.MISSION_STATE_NOT_STARTED
    assert command(station, R.MAV_CMD_MISSION_START, 0, 2)[0].result == R.MAV_RESULT_ACCEPTED
    out = station.progress(0)
    assert current(out) == (R.MISSION_STATE_ACTIVE, 1)
    assert station.progress(0) == []                                   # nothing changed: nothing sent
    out = station.progress(1, reached=[0])
    # ArduPilot's numbering (home is item 0): the mission's item 0 is seq 1 on the wire
    assert kinds(out) == ["MISSION_ITEM_REACHED", "MISSION_CURRENT"] and out[0].seq == 1 and out[1].seq == 2
    command(station, R.MAV_CMD_DO_SET_MODE, 1, 4)                      # HOLD mid-mission: paused
    assert current(station.progress(None)) == (R.MISSION_STATE_PAUSED, 2)
    command(station, R.MAV_CMD_DO_SET_MODE, 1, 10)
    out = station.progress(2, reached=[1])
    out += station.progress(2, reached=[2], complete=True)
    assert [m.seq for m in out if m.get_type() == "MISSION_ITEM_REACHED"] == [2, 3]
    assert current(out) == (R.MISSION_STATE_COMPLETE, 1)
    command(station, R.MAV_CMD_DO_SET_MODE, 1, 4)                      # the boat holds when done
    assert current(station.progress(None, complete=True)) == (R.MISSION_STATE_COMPLETE, 2)
    assert station.poll(10.0, CTX, NAV) and current(station.poll(11.0, CTX, NAV))[0] == R.MISSION_STATE_COMPLETE
    station.handle(gcs_msg(lambda g: g.mission_clear_all_encode(1, 1)), 12.0, CTX, NAV)
    assert station.mission_current().mission_state == R.MISSION_STATE_NO_MISSION


def pilot(speed_mps=2.0):
    return Pilot(paper_circle(), HOME, speed_mps=speed_mps, turn_radius_m=5.0)


def test_pilot_reports_every_item_reached_once_in_order():
    p = pilot()
    p.set_mission(waypoints(((20.0, 0.0), (20.0, 20.0), (0.0, 20.0)), accept_m=2.0))
    reached, t = [], 0.0
    while not p.mission_complete and t < 200.0:
        p.decide(t, (0.0, 0.0), "AUTO", True)
        got = p.take_reached(t)
        for seq in got:       # reached inside the item's acceptance radius
            n, e = ((20.0, 0.0), (20.0, 20.0), (0.0, 20.0))[seq]
            r = p.reference.sample(t - p.t0)
            assert math.hypot(r.x_m - n, r.y_m - e) <= 2.0 + 2.0 * 0.1 * 2.0   # one step of travel
        reached += got
        t += 0.1
    assert p.mission_complete and reached == [0, 1, 2]
    assert p.take_reached(t) == []


def test_change_speed_replans_the_mission_in_progress():
    p = pilot(speed_mps=2.0)
    p.set_mission(waypoints(((200.0, 0.0), (200.0, 200.0)), accept_m=2.0))
    for k in range(400):                                  # 40 s: cruising on the first leg at 2 m/s
        d = p.decide(0.1 * k, (0.0, 0.0), "AUTO", True)
    assert math.hypot(d.reference.vx_mps, d.reference.vy_mps) == pytest.approx(2.0)
    here = (d.reference.x_m, d.reference.y_m)
    p.command_speed(1.0, 40.0)
    d = p.decide(40.0, here, "AUTO", True)
    assert (d.reference.x_m, d.reference.y_m) == pytest.approx(here, abs=1e-6)     # from where the boat is
    assert math.hypot(d.reference.vx_mps, d.reference.vy_mps) == pytest.approx(2.0)   # no jump in speed
    for k in range(1, 200):
        d = p.decide(40.0 + 0.1 * k, here, "AUTO", True)
    assert math.hypot(d.reference.vx_mps, d.reference.vy_mps) == pytest.approx(1.0)   # then the new speed
    assert p.current_item(60.0) == 0 and p.start_seq == 0
    p.command_speed(None, 60.0)                                               # -2: the default again
    for k in range(1, 100):
        d = p.decide(60.0 + 0.1 * k, here, "AUTO", True)
    assert math.hypot(d.reference.vx_mps, d.reference.vy_mps) == pytest.approx(2.0)
