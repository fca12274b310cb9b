"""ArduPilot's mission numbering (autopilot/gcs/mission_numbering.py) in the mission protocol:
home is item 0 both ways, the mission flies from item 1, and set-current, MISSION_CURRENT,
MISSION_ITEM_REACHED and DO_JUMP count that way. Real MAVLink 2 round trips, no sockets."""

from __future__ import annotations

import pytest

from autopilot.gcs import identity
from autopilot.mavlink import mission_items as mi
from autopilot.gcs.home import home_at, home_item
from autopilot.mavlink.mission_items import MavMissionResult as R
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.mission_numbering import ARDUPILOT, STANDARD
from autopilot.gcs.mission_protocol import MissionService
from core.geodesy import Home
from test_mission_protocol import MissionWire

ORIGIN = Home(63.4305, 10.3951, 12.0)
HOME = home_at(ORIGIN, 5.0, -3.0)


def wp(seq, lat, lon, frame=mi.FRAME_GLOBAL_RELATIVE_ALT_INT, accept=3.0):
    return MissionItem(seq=seq, frame=frame, command=mi.NAV_WAYPOINT, param2=accept, x=lat, y=lon, z=0.0)


def qgc_plan():
    """What QGroundControl uploads for an ArduPilot vehicle: its planned home as item 0 (current
    1, wherever it was put), then the mission; a DO_JUMP to seq 1 loops to the first waypoint."""
    return [MissionItem(seq=0, frame=mi.FRAME_GLOBAL, command=mi.NAV_WAYPOINT, current=1, x=63.5, y=10.5, z=40.0),
            wp(1, 63.4306, 10.3952), wp(2, 63.4307, 10.3953),
            MissionItem(seq=3, frame=mi.FRAME_MISSION, command=mi.DO_JUMP, param1=1.0, param2=2.0),
            wp(4, 63.4305, 10.3951)]


@pytest.fixture
def w():
    return MissionWire(numbering=ARDUPILOT, home_item=lambda: home_item(HOME))


def test_the_identity_says_ardupilot_so_home_is_item_0():
    assert identity.MISSION_NUMBERING is ARDUPILOT and ARDUPILOT.home_item and not STANDARD.home_item
    assert [ARDUPILOT.index(s, 3) for s in (0, 1, 2, 3, 4, -1)] == [0, 0, 1, 2, None, None]
    assert [STANDARD.index(s, 3) for s in (0, 2, 3)] == [0, 2, None]
    with pytest.raises(ValueError, match="home_item"):
        MissionService(MissionWire().vehicle_mav, numbering=ARDUPILOT)


def test_an_uploaded_item_0_is_homes_slot_never_flown(w):
    assert w.upload(qgc_plan()).type == R.MAV_MISSION_ACCEPTED
    m = w.svc.mission
    assert len(m) == 4 and [it.seq for it in m] == [0, 1, 2, 3]
    assert (m[0].x, m[0].y) == pytest.approx((63.4306, 10.3952), abs=1e-7)        # the first waypoint flies first
    assert m[2].command == mi.DO_JUMP and m[2].param1 == 0.0                      # seq 1 on the wire: item 0
    assert mi.execution_order(m) == [0, 1, 2, 0, 1, 2, 0, 1, 2, 3]


def test_a_download_writes_home_in_item_0_and_gives_back_the_plan(w):
    plan = qgc_plan()
    w.upload(plan)
    got = w.download()
    assert len(got) == 5 and [m.seq for m in got] == [0, 1, 2, 3, 4]
    home = got[0]
    assert (home.command, home.frame) == (mi.NAV_WAYPOINT, mi.FRAME_GLOBAL)
    assert (home.x / 1e7, home.y / 1e7, home.z) == pytest.approx((HOME.lat_deg, HOME.lon_deg, 12.0), abs=1e-7)
    assert got[1].current == 1 and home.current == 0                            # item 1 is the current one
    for sent, back in zip(plan[1:], got[1:]):
        assert (back.command, back.frame, back.param1, back.param2) == (sent.command, sent.frame, sent.param1,
                                                                        sent.param2)
        if sent.command == mi.NAV_WAYPOINT:
            assert (back.x / 1e7, back.y / 1e7) == pytest.approx((sent.x, sent.y), abs=1e-7)
    assert got[3].param1 == 1.0                                                  # the jump's target, as sent


def test_counts_and_an_empty_mission(w):
    assert w.send(w.gcs_mav.mission_request_list_encode(1, 1, 0))[0].count == 1     # home only
    assert w.upload([qgc_plan()[0]]).type == R.MAV_MISSION_ACCEPTED and w.svc.mission == ()
    cur = w.to_gcs([w.svc.current_message()])[0]
    assert (cur.seq, cur.total) == (0, 0)
    w.upload(qgc_plan())
    cur = w.to_gcs([w.svc.current_message()])[0]
    assert (cur.seq, cur.total) == (1, 4)           # total leaves home out; on the last item seq == total
    w.svc.note_progress(3)
    assert w.to_gcs([w.svc.current_message()])[0].seq == 4
    assert w.to_gcs([w.svc.reached_message(3)])[0].seq == 4


def test_set_current_counts_from_home(w):
    w.upload(qgc_plan())
    out = w.send(w.gcs_mav.mission_set_current_encode(1, 1, 2))
    assert [m.get_type() for m in out] == ["MISSION_CURRENT"] and out[0].seq == 2 and w.svc.current_seq == 1
    out = w.send(w.gcs_mav.mission_set_current_encode(1, 1, 0))      # home: the mission restarts
    assert out[0].seq == 1 and w.svc.current_seq == 0
    out = w.send(w.gcs_mav.mission_set_current_encode(1, 1, 5))
    assert [m.get_type() for m in out] == ["STATUSTEXT"] and "seq 5" in out[0].text and w.svc.current_seq == 0


def test_a_jump_to_home_and_bad_items_are_refused_with_their_codes(w):
    plan = qgc_plan()
    plan[3] = MissionItem(seq=3, frame=mi.FRAME_MISSION, command=mi.DO_JUMP, param1=0.0, param2=1.0)
    assert w.upload(plan).type == R.MAV_MISSION_INVALID_PARAM1
    plan = qgc_plan()
    plan[2] = wp(2, 95.0, 10.0)
    assert w.upload(plan).type == R.MAV_MISSION_INVALID_PARAM5_X and w.svc.mission == ()
    # the home slot is not validated: ArduPilot overwrites it with its own home
    plan = qgc_plan()
    plan[0] = MissionItem(seq=0, frame=mi.FRAME_GLOBAL, command=mi.NAV_WAYPOINT, x=0.0, y=0.0)
    assert w.upload(plan).type == R.MAV_MISSION_ACCEPTED


def test_fence_and_rally_have_no_home_item(w):
    from autopilot.gcs import fence_items as fi
    rally = [MissionItem(seq=0, frame=mi.FRAME_GLOBAL_RELATIVE_ALT, command=fi.RALLY_POINT, x=63.4306, y=10.3952,
                         mission_type=fi.MISSION_TYPE_RALLY)]
    out = w.send(w.count(1, mission_type=fi.MISSION_TYPE_RALLY))
    assert out[0].seq == 0
    out = w.send(w.item_int(rally[0]))
    assert out[0].type == R.MAV_MISSION_ACCEPTED and len(w.svc.plan(fi.MISSION_TYPE_RALLY)) == 1
    assert w.send(w.gcs_mav.mission_request_list_encode(1, 1, fi.MISSION_TYPE_RALLY))[0].count == 1
