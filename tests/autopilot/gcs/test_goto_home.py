"""Go-to and home as QGroundControl uses them on an ArduPilot boat, at the ground-station router
(no sockets): MAV_CMD_DO_REPOSITION (COMMAND_INT and COMMAND_LONG) and the guided mission
item (current = 2) moving the GUIDED goal, fence-checked; MAV_CMD_DO_SET_HOME; HOME_POSITION
on request, as a stream, on arming and when home moves; EXTENDED_SYS_STATE and
MESSAGE_INTERVAL for the streams QGroundControl sets."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot.gcs import fence_items as fi
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.station import GroundStation
from autopilot.gcs.telemetry import VehicleState
from autopilot.gcs.vehicle import VehicleContext
from autopilot.geofence import FenceSettings, Geofence
from autopilot.params.apply import build_param_table
from core.geodesy import Home, geodetic_from_ned
from mavlink_wire import GCS, VEHICLE, encoder

HOME = Home(63.4305, 10.3951, 0.0)
R = m2
CTX = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=3.0, y_m=4.0, psi_rad=0.0,
                     mission_count=0)
STATE = VehicleState(x_m=3.0, y_m=4.0, psi_rad=0.0)


def parsed(build):
    g = encoder(GCS)
    return m2.MAVLink(None).parse_buffer(build(g).pack(g))[0]


def kinds(out):
    return [m.get_type() for m in out]


def latlon(n, e):
    lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
    return lat, lon


@pytest.fixture
def stn():
    return GroundStation(encoder(VEHICLE), HOME, build_param_table(), initial_mode="HOLD")


def send(stn, build, ctx=CTX, t=0.0):
    return stn.handle(parsed(build), t, ctx, STATE)


def reposition_int(n, e, flags=1, speed=-1.0, frame=0):
    lat, lon = latlon(n, e)
    return lambda g: g.command_int_encode(1, 1, frame, R.MAV_CMD_DO_REPOSITION, 0, 0, speed, flags, 0, math.nan,
                                          int(round(lat * 1e7)), int(round(lon * 1e7)), 10.0)


def reposition_long(n, e, flags=1, speed=-1.0):
    lat, lon = latlon(n, e)
    return lambda g: g.command_long_encode(1, 1, R.MAV_CMD_DO_REPOSITION, 0, speed, flags, 0, math.nan, lat, lon, 10.0)


def ack(out, command):
    return next(m for m in out if m.get_type() == "COMMAND_ACK" and m.command == command).result


@pytest.mark.parametrize("build", [reposition_int, reposition_long])
def test_do_reposition_switches_to_guided_and_moves_the_goal(stn, build):
    out = send(stn, build(40.0, -20.0))
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_ACCEPTED
    vm = stn.vehicle
    tol = 0.01 if build is reposition_int else 0.5          # COMMAND_LONG carries float32 degrees (~0.4 m here)
    assert vm.mode == "GUIDED" and vm.guided_target == pytest.approx((40.0, -20.0), abs=tol)
    # in GUIDED, without the change-mode flag, the goal moves again
    out = send(stn, build(10.0, 10.0, flags=0, speed=1.5))
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_ACCEPTED
    assert vm.guided_target == pytest.approx((10.0, 10.0), abs=tol) and vm.speed_mps == 1.5


def test_do_reposition_refusals(stn):
    vm = stn.vehicle
    out = send(stn, reposition_int(40.0, 0.0, flags=0))          # not GUIDED, no change-mode flag: as Rover
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_DENIED and vm.mode == "HOLD"
    assert any("not in GUIDED" in m.text for m in out if m.get_type() == "STATUSTEXT")
    out = send(stn, reposition_int(40.0, 0.0, frame=R.MAV_FRAME_LOCAL_NED))
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_DENIED
    out = send(stn, reposition_int(40.0, 0.0, speed=50.0))
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_DENIED and vm.mode == "HOLD"
    stale = VehicleContext(nav_fresh=False, x_m=3.0, y_m=4.0)
    out = send(stn, reposition_int(40.0, 0.0), ctx=stale)        # GUIDED needs navigation
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_TEMPORARILY_REJECTED and vm.mode == "HOLD"


def fenced_ctx(half_m=50.0, margin_m=2.0):
    fence = Geofence(HOME, FenceSettings(enable=True, margin_m=margin_m))
    corners = [(-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m)]
    fence.install([MissionItem(i, 6, fi.POLYGON_INCLUSION, param1=4.0, x=latlon(*c)[0], y=latlon(*c)[1],
                               mission_type=fi.MISSION_TYPE_FENCE) for i, c in enumerate(corners)])
    import functools
    return VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=3.0, y_m=4.0, psi_rad=0.0,
                          goal_refusal=functools.partial(fence.goal_refusal, (3.0, 4.0)))


def test_go_to_is_fence_checked_both_ways(stn):
    ctx = fenced_ctx()
    out = send(stn, reposition_int(80.0, 0.0), ctx=ctx)            # outside: refused, mode unchanged
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_FAILED and stn.vehicle.mode == "HOLD"
    assert "30.0 m outside the fence" in "".join(m.text for m in out if m.get_type() == "STATUSTEXT")
    out = send(stn, reposition_int(49.0, 0.0), ctx=ctx)            # inside, within FENCE_MARGIN
    assert ack(out, R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_FAILED
    assert ack(send(stn, reposition_int(30.0, 0.0), ctx=ctx), R.MAV_CMD_DO_REPOSITION) == R.MAV_RESULT_ACCEPTED
    lat, lon = latlon(80.0, 0.0)
    out = send(stn, lambda g: g.mission_item_encode(1, 1, 0, 3, 16, 2, 1, 0, 0, 0, 0, lat, lon, 5.0, 0), ctx=ctx)
    assert kinds(out)[0] == "MISSION_ACK" and out[0].type == R.MAV_MISSION_ERROR
    assert stn.vehicle.guided_target == pytest.approx((30.0, 0.0), abs=0.01)


def test_the_guided_mission_item_as_qgroundcontrol_sends_it(stn):
    """After DO_REPOSITION (or when it is unsupported) QGroundControl switches to GUIDED and sends
    MISSION_ITEM seq 0, current 2, frame GLOBAL_RELATIVE_ALT, and waits for MISSION_ACK."""
    lat, lon = latlon(25.0, 15.0)
    item = lambda g: g.mission_item_encode(1, 1, 0, 3, 16, 2, 1, 0, 0, 0, 0, lat, lon, 5.0, 0)  # noqa: E731
    out = send(stn, item)                                          # HOLD: ArduPilot answers ERROR
    assert kinds(out)[0] == "MISSION_ACK" and out[0].type == R.MAV_MISSION_ERROR
    assert (out[0].target_system, out[0].target_component) == GCS
    send(stn, lambda g: g.command_long_encode(1, 1, R.MAV_CMD_DO_SET_MODE, 0, 1, 15, 0, 0, 0, 0, 0))
    out = send(stn, item)
    assert kinds(out) == ["MISSION_ACK"] and out[0].type == R.MAV_MISSION_ACCEPTED
    assert stn.vehicle.guided_target == pytest.approx((25.0, 15.0), abs=0.5)      # float32 degrees: ~0.4 m
    # the INT form, and current 3 (an altitude change: nothing for a boat)
    lat2, lon2 = latlon(5.0, 5.0)
    out = send(stn, lambda g: g.mission_item_int_encode(1, 1, 0, 6, 16, 2, 1, 0, 0, 0, 0, int(lat2 * 1e7),
                                                        int(lon2 * 1e7), 0, 0))
    assert out[0].type == R.MAV_MISSION_ACCEPTED and stn.vehicle.guided_target == pytest.approx((5, 5), abs=0.01)
    out = send(stn, lambda g: g.mission_item_encode(1, 1, 0, 3, 16, 3, 1, 0, 0, 0, 0, lat, lon, 50.0, 0))  # alt
    assert out[0].type == R.MAV_MISSION_ACCEPTED and stn.vehicle.guided_target == pytest.approx((5, 5), abs=0.01)
    # not a waypoint, or off the globe: the item's own code; the stored mission is untouched
    out = send(stn, lambda g: g.mission_item_encode(1, 1, 0, 3, 17, 2, 1, 0, 0, 0, 0, lat, lon, 5.0, 0))
    assert out[0].type == R.MAV_MISSION_UNSUPPORTED
    out = send(stn, lambda g: g.mission_item_encode(1, 1, 0, 3, 16, 2, 1, 0, 0, 0, 0, 95.0, lon, 5.0, 0))
    assert out[0].type == R.MAV_MISSION_INVALID_PARAM5_X
    assert stn.missions.mission == () and stn.missions.changed == 0


def test_do_set_home_moves_home_rtl_and_item_0_and_tells_the_gcs(stn):
    vm = stn.vehicle
    assert vm.home_point.xy == (0.0, 0.0) and vm.rtl_xy == (0.0, 0.0)
    lat, lon = latlon(30.0, -40.0)
    out = send(stn, lambda g: g.command_int_encode(1, 1, 0, R.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0,
                                                   int(round(lat * 1e7)), int(round(lon * 1e7)), 7.0))
    assert ack(out, R.MAV_CMD_DO_SET_HOME) == R.MAV_RESULT_ACCEPTED
    home = [m for m in out if m.get_type() == "HOME_POSITION"]
    assert len(home) == 1 and (home[0].x, home[0].y) == pytest.approx((30.0, -40.0), abs=0.02)
    assert home[0].altitude == 7000 and vm.rtl_xy == pytest.approx((30.0, -40.0), abs=0.02)
    assert stn.drain_events().home_changed
    # the mission's item 0 is the new home
    item0 = stn.missions._on_request(parsed(lambda g: g.mission_request_int_encode(1, 1, 0, 0)), 0.0, GCS, 0)[0]
    assert (item0.x, item0.y) == (int(round(lat * 1e7)), int(round(lon * 1e7)))
    # param1 1: where the boat is
    out = send(stn, lambda g: g.command_long_encode(1, 1, R.MAV_CMD_DO_SET_HOME, 0, 1, 0, 0, 0, 0, 0, 0))
    assert ack(out, R.MAV_CMD_DO_SET_HOME) == R.MAV_RESULT_ACCEPTED and vm.rtl_xy == (3.0, 4.0)
    for bad in ((0, 95.0, 10.0), (2, lat, lon), (0, 64.0, 10.3951)):               # off the globe, p1, 63 km
        out = send(stn, lambda g: g.command_long_encode(1, 1, R.MAV_CMD_DO_SET_HOME, 0, bad[0], 0, 0, 0, bad[1],
                                                        bad[2], 0))
        assert ack(out, R.MAV_CMD_DO_SET_HOME) == R.MAV_RESULT_DENIED, bad
    out = send(stn, lambda g: g.command_long_encode(1, 1, R.MAV_CMD_DO_SET_HOME, 0, 1, 0, 0, 0, 0, 0, 0),
               ctx=VehicleContext())
    assert ack(out, R.MAV_CMD_DO_SET_HOME) == R.MAV_RESULT_TEMPORARILY_REJECTED and vm.rtl_xy == (3.0, 4.0)


def test_home_position_on_arming_and_as_a_stream(stn):
    out = send(stn, lambda g: g.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert ack(out, 400) == R.MAV_RESULT_ACCEPTED and kinds(out).count("HOME_POSITION") == 1
    assert "HOME_POSITION" not in kinds(stn.poll(1.0, CTX, STATE))            # not streamed by default
    out = send(stn, lambda g: g.command_long_encode(1, 1, 511, 0, R.MAVLINK_MSG_ID_HOME_POSITION, 1e6, 0, 0, 0, 0, 0))
    assert ack(out, 511) == R.MAV_RESULT_ACCEPTED
    sent = [k for t in (1.0, 1.5, 2.0, 2.5, 3.0) for k in kinds(stn.poll(t, CTX, STATE)) if k == "HOME_POSITION"]
    assert len(sent) == 3                                                       # 1 Hz
    out = send(stn, lambda g: g.command_long_encode(1, 1, 512, 0, R.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
                                                    R.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0))
    interval = [m for m in out if m.get_type() == "MESSAGE_INTERVAL"]
    assert interval[0].message_id == R.MAVLINK_MSG_ID_HOME_POSITION and interval[0].interval_us == 1_000_000
    out = send(stn, lambda g: g.command_long_encode(1, 1, 512, 0, R.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
                                                    R.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 0, 0, 0, 0, 0))
    assert [m for m in out if m.get_type() == "MESSAGE_INTERVAL"][0].interval_us == -1          # off


def test_extended_sys_state_says_nothing_about_landing(stn):
    """QGroundControl asks for it at 1 Hz; a boat has no landed state (ArduPilot Rover's
    UNDEFINED), so QGC takes "flying" from the heartbeat (armed and ACTIVE) and offers Go-to."""
    out = send(stn, lambda g: g.command_long_encode(1, 1, 511, 0, R.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1e6,
                                                    0, 0, 0, 0, 0))
    assert ack(out, 511) == R.MAV_RESULT_ACCEPTED
    ess = [m for m in stn.poll(0.0, CTX, STATE) if m.get_type() == "EXTENDED_SYS_STATE"]
    assert len(ess) == 1 and ess[0].landed_state == R.MAV_LANDED_STATE_UNDEFINED
    assert ess[0].vtol_state == R.MAV_VTOL_STATE_UNDEFINED
