"""The ground-station router over real pymavlink messages (no sockets)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot.params.spec import ParamSpec
from autopilot.params.table import ParamTable
from autopilot.gcs.station import GroundStation
from autopilot.gcs.telemetry import VehicleState
from autopilot.gcs.vehicle import VehicleContext
from core.geodesy import Home
from mavlink_wire import GCS, VEHICLE, encoder

HOME = Home(63.4305, 10.3951, 0.0)


def gcs_msg(build):
    gcs = encoder(GCS)
    parsed = m2.MAVLink(None).parse_buffer(build(gcs).pack(gcs))
    return parsed[0]


@pytest.fixture
def station():
    table = ParamTable([ParamSpec("ASMC_LAMBDA", 4.5, 0.1, 20.0, "m/s", "approach speed"),
                        ParamSpec("FS_NAV_TIMEOUT", 0.5, 0.05, 10.0, "s", "navigation timeout")])
    return GroundStation(encoder(VEHICLE), HOME, table)


def kinds(msgs):
    return [m.get_type() for m in msgs]


OK_CTX = VehicleContext(nav_fresh=True, mission_valid=False, escs_reporting=True, x_m=0.0, y_m=0.0, psi_rad=0.0)


def test_parameters_list_and_set(station):
    st = VehicleState()
    out = station.handle(gcs_msg(lambda g: g.param_request_list_encode(1, 1)), 0.0, OK_CTX, st)
    for k in range(20):
        out += station.poll(0.02 * k, OK_CTX, st)
    values = [m for m in out if m.get_type() == "PARAM_VALUE"]
    assert sorted(m.param_id for m in values) == ["ASMC_LAMBDA", "FS_NAV_TIMEOUT"]
    out = station.handle(gcs_msg(lambda g: g.param_set_encode(1, 1, b"ASMC_LAMBDA", 30.0, 9)), 1.0, OK_CTX, st)
    refused = [m for m in out if m.get_type() == "PARAM_VALUE"][0]
    assert refused.param_value == pytest.approx(4.5) and "STATUSTEXT" in kinds(out)
    out = station.handle(gcs_msg(lambda g: g.param_set_encode(1, 1, b"ASMC_LAMBDA", 3.0, 9)), 1.1, OK_CTX, st)
    assert [m for m in out if m.get_type() == "PARAM_VALUE"][0].param_value == pytest.approx(3.0)
    assert station.drain_events().params_changed


def test_message_interval_request_and_home(station):
    st = VehicleState(x_m=1.0, y_m=2.0, psi_rad=0.1)
    att = m2.MAVLINK_MSG_ID_ATTITUDE
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 511, 0, att, 50_000, 0, 0, 0, 0, 0)), 0.0, OK_CTX, st)
    assert out[0].get_type() == "COMMAND_ACK" and out[0].result == 0
    assert station.telemetry.rates["ATTITUDE"] == pytest.approx(20.0)
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 512, 0, m2.MAVLINK_MSG_ID_HOME_POSITION,
                                                               0, 0, 0, 0, 0, 0)), 0.0, OK_CTX, st)
    assert kinds(out) == ["COMMAND_ACK", "HOME_POSITION"] and out[1].latitude == int(round(63.4305e7))
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 410, 0, 0, 0, 0, 0, 0, 0, 0)), 0.0, OK_CTX, st)
    assert kinds(out) == ["COMMAND_ACK", "HOME_POSITION"]
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 511, 0, 999999, 1000, 0, 0, 0, 0, 0)), 0.0, OK_CTX, st)
    assert out[0].result == 3  # UNSUPPORTED: no such message


def test_arming_needs_fresh_navigation_and_mission_upload_clears(station):
    st = VehicleState()
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)), 0.0,
                         VehicleContext(), st)
    assert out[0].get_type() == "COMMAND_ACK" and out[0].result != 0 and not station.vehicle.armed
    out = station.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)), 0.1, OK_CTX, st)
    assert out[0].result == 0 and station.vehicle.armed
    out = station.handle(gcs_msg(lambda g: g.mission_count_encode(1, 1, 0, 0)), 0.2, OK_CTX, st)
    assert out and out[-1].get_type() == "MISSION_ACK" and out[-1].type == 0


def _three_waypoints():
    from autopilot.mavlink.mission_items import MissionItem
    from core.geodesy import geodetic_from_ned

    items = []
    for seq, (n, e) in enumerate(((10.0, 0.0), (10.0, 10.0), (0.0, 10.0))):
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
        items.append(MissionItem(seq=seq, frame=6, command=16, param2=1.0, x=lat, y=lon))
    return items


@pytest.fixture
def station_with_mission():
    table = ParamTable([ParamSpec("ASMC_LAMBDA", 4.5, 0.1, 20.0, "m/s", "approach speed")])
    return GroundStation(encoder(VEHICLE), HOME, table, mission=_three_waypoints())


@pytest.mark.parametrize("seq", [float("nan"), float("inf"), -1.0, 1.5, 4.0, 1e30])     # (3 items: seq 1..3)
def test_set_mission_current_with_a_bad_item_is_refused_not_a_crash(station_with_mission, seq):
    st = VehicleState()
    out = station_with_mission.handle(gcs_msg(lambda g: g.command_long_encode(1, 1, 224, 0, seq, 0, 0, 0, 0, 0, 0)),
                                      0.0, OK_CTX, st)
    assert kinds(out) == ["COMMAND_ACK"] and out[0].result == 4            # MAV_RESULT_FAILED
    assert station_with_mission.missions.current_seq == 0
    assert not station_with_mission.drain_events().mission_changed


@pytest.mark.parametrize("how", ["command", "message", "mission_start"])
def test_set_mission_current_restarts_at_that_item_once(station_with_mission, how):
    """DO_SET_MISSION_CURRENT, MISSION_SET_CURRENT and MISSION_START(first) move the current
    item, counted as ArduPilot counts it (home is 0: wire seq 3 is the third item); the pilot
    hears of it once, as a restart (not as a new mission)."""
    stn = station_with_mission
    st = VehicleState()
    ctx = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=0.0, y_m=0.0, psi_rad=0.0,
                         mission_count=3)
    build = {"command": lambda g: g.command_long_encode(1, 1, 224, 0, 3, 0, 0, 0, 0, 0, 0),
             "message": lambda g: g.mission_set_current_encode(1, 1, 3),
             "mission_start": lambda g: g.command_long_encode(1, 1, 300, 0, 3, 3, 0, 0, 0, 0, 0)}[how]
    out = stn.handle(gcs_msg(build), 1.0, ctx, st)
    assert "MISSION_CURRENT" in kinds(out) and stn.missions.current_seq == 2
    assert [m.seq for m in out if m.get_type() == "MISSION_CURRENT"][-1] == 3
    ev = stn.drain_events()
    assert ev.mission_changed and (1.0, "mission continues at item 3") in ev.texts
    assert not any("items accepted" in text for _, text in ev.texts)
    if how == "mission_start":
        assert stn.vehicle.mode == "AUTO"
    # a later download is not a change
    stn.handle(gcs_msg(lambda g: g.mission_request_list_encode(1, 1, 0)), 2.0, ctx, st)
    assert not stn.drain_events().mission_changed
