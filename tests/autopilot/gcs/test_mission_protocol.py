"""Mission protocol: real MAVLink 2 wire round trips between a GCS and MissionService.

Every message is packed by one pymavlink MAVLink object and parsed by another, so field
types, float32 rounding and addressing are those of the wire.
"""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink import mission_items as mi
from autopilot.mavlink.mission_items import MavMissionResult as R
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.mission_protocol import MissionService
from mavlink_wire import GCS, VEHICLE, Wire, encoder



class MissionWire(Wire):
    """A vehicle (MissionService) and a GCS joined by packed bytes."""

    def __init__(self, **kw):
        super().__init__()
        self.svc = MissionService(self.vehicle_mav, **kw)

    def send(self, msg, sender=None):
        """GCS -> vehicle; returns what the vehicle answered, as the GCS parses it."""
        return self.to_gcs(self.svc.handle(self.to_vehicle(msg, sender), self.now))

    def poll(self, now):
        self.now = now
        return self.to_gcs(self.svc.poll(now))

    # GCS-side message builders (addressed to the vehicle)
    def count(self, n, mav=None, mission_type=0):
        return (mav or self.gcs_mav).mission_count_encode(*VEHICLE, n, mission_type)

    def item_int(self, it: MissionItem, mav=None):
        x, y = mi.int_xy(it)
        return (mav or self.gcs_mav).mission_item_int_encode(
            *VEHICLE, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2,
            it.param3, it.param4, x, y, it.z, it.mission_type)

    def item_float(self, it: MissionItem):
        return self.gcs_mav.mission_item_encode(
            *VEHICLE, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2,
            it.param3, it.param4, it.x, it.y, it.z, it.mission_type)

    def upload(self, items, legacy=False):
        """A well-behaved GCS: answer every request; return the final ACK."""
        out = self.send(self.count(len(items)))
        for _ in range(10 * len(items) + 2):
            assert len(out) == 1
            msg = out[0]
            if msg.get_type() == "MISSION_ACK":
                return msg
            assert msg.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST")
            assert (msg.target_system, msg.target_component) == GCS
            it = items[msg.seq]
            out = self.send(self.item_float(it) if legacy else self.item_int(it))
        raise AssertionError("upload did not finish")

    def download(self, legacy=False):
        out = self.send(self.gcs_mav.mission_request_list_encode(*VEHICLE, 0))
        assert [m.get_type() for m in out] == ["MISSION_COUNT"]
        got = []
        for seq in range(out[0].count):
            req = (self.gcs_mav.mission_request_encode if legacy else self.gcs_mav.mission_request_int_encode)(
                *VEHICLE, seq, 0)
            reply = self.send(req)
            assert len(reply) == 1
            got.append(reply[0])
        assert self.send(self.gcs_mav.mission_ack_encode(*VEHICLE, R.MAV_MISSION_ACCEPTED, 0)) == []
        return got


HOME_LAT, HOME_LON = 59.4321098, 10.6543210


def _wp(seq, dn, de, cmd=mi.NAV_WAYPOINT, frame=mi.FRAME_GLOBAL_RELATIVE_ALT_INT, **kw):
    return MissionItem(seq, frame, cmd, x=HOME_LAT + dn, y=HOME_LON + de, **kw)


def _mission():
    """Every supported command once (values exactly representable as float32)."""
    return [
        _wp(0, 0.001, 0.0, current=1, param2=2.5),
        MissionItem(1, mi.FRAME_MISSION, mi.DO_CHANGE_SPEED, param1=1.0, param2=1.5, param3=-1.0),
        _wp(2, 0.001, 0.002, param1=4.0),
        _wp(3, 0.002, 0.002, cmd=mi.NAV_LOITER_TURNS, param1=2.0, param3=-25.0),
        _wp(4, 0.0, 0.003, cmd=mi.NAV_LOITER_TIME, param1=30.0, param3=20.0, frame=mi.FRAME_GLOBAL_INT),
        MissionItem(5, mi.FRAME_MISSION, mi.DO_JUMP, param1=2.0, param2=3.0),
        _wp(6, -0.001, 0.001, cmd=mi.NAV_LOITER_UNLIM, param3=300.0, param4=math.nan),
        MissionItem(7, mi.FRAME_MISSION, mi.NAV_RETURN_TO_LAUNCH),
    ]


def _fields(msg):
    """The fields of a MISSION_ITEM(_INT) message or a MissionItem."""
    return (msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2, msg.param3,
            msg.param4, msg.x, msg.y, msg.z, msg.mission_type)


def _same(a, b):
    return all((x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


def test_result_codes_and_commands_match_pymavlink():
    for code in R:
        assert getattr(mavlink2, code.name) == code.value
    for cmd, name in mi.COMMAND_NAMES.items():
        assert getattr(mavlink2, "MAV_CMD_" + name) == cmd
    for name in ("GLOBAL", "MISSION", "GLOBAL_RELATIVE_ALT", "GLOBAL_INT", "GLOBAL_RELATIVE_ALT_INT"):
        assert getattr(mavlink2, "MAV_FRAME_" + name) == getattr(mi, "FRAME_" + name)


def test_full_upload_then_download_is_identical():
    w = MissionWire()
    items = _mission()
    sent = [w.to_vehicle(w.item_int(it)) for it in items]  # as the wire carries them
    ack = w.upload(items)
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 0)
    assert (ack.target_system, ack.target_component) == GCS
    assert w.svc.changed == 1 and w.svc.current_seq == 0 and not w.svc.uploading
    expected = [MissionItem.from_message(m) for m in sent]
    assert len(w.svc.mission) == len(expected)
    assert all(_same(_fields(a), _fields(b)) for a, b in zip(w.svc.mission, expected))
    assert w.svc.mission[0].lat_deg == pytest.approx(HOME_LAT + 0.001, abs=1e-7)
    got = w.download()
    assert all(m.get_type() == "MISSION_ITEM_INT" and (m.target_system, m.target_component) == GCS for m in got)
    assert len(got) == len(sent)
    for a, b in zip(sent, got):
        assert _same(_fields(a), _fields(b)), (_fields(a), _fields(b))
    assert w.svc.stats["uploads_accepted"] == 1


def test_out_of_order_and_duplicate_items_are_re_requested():
    w = MissionWire()
    items = _mission()[:3]
    out = w.send(w.count(3))
    assert (out[0].get_type(), out[0].seq) == ("MISSION_REQUEST_INT", 0)
    out = w.send(w.item_int(items[1]))            # ahead of sequence: dropped, 0 asked again
    assert (out[0].get_type(), out[0].seq) == ("MISSION_REQUEST_INT", 0)
    assert w.send(w.item_int(items[0]))[0].seq == 1
    assert w.send(w.item_int(items[0]))[0].seq == 1   # a duplicate
    assert w.send(w.item_int(items[1]))[0].seq == 2
    ack = w.send(w.item_int(items[2]))[0]
    assert ack.get_type() == "MISSION_ACK" and ack.type == R.MAV_MISSION_ACCEPTED
    assert [it.command for it in w.svc.mission] == [it.command for it in items]


def test_lost_item_is_re_requested_and_upload_completes():
    w = MissionWire()
    items = _mission()[:2]
    assert w.send(w.count(2))[0].seq == 0
    assert w.poll(0.2) == []
    re = w.poll(0.25)                             # item timeout: 250 ms
    assert [(m.get_type(), m.seq) for m in re] == [("MISSION_REQUEST_INT", 0)]
    assert w.send(w.item_int(items[0]))[0].seq == 1
    assert w.send(w.item_int(items[1]))[0].type == R.MAV_MISSION_ACCEPTED
    assert w.svc.stats["re_requests"] == 1


def test_timeout_retries_then_cancel_keep_the_old_mission():
    w = MissionWire()
    old = _mission()[:2]
    w.upload(old)
    before = (w.svc.mission, w.svc.changed)
    assert w.send(w.count(4))[0].seq == 0
    w.send(w.item_int(_mission()[0]))             # progress at t = 0
    times = [0.25 * k for k in range(1, 7)]
    replies = [w.poll(t) for t in times]
    for r in replies[:5]:                          # five re-requests of seq 1
        assert [(m.get_type(), m.seq) for m in r] == [("MISSION_REQUEST_INT", 1)]
    assert [(m.get_type(), m.type) for m in replies[5]] == [("MISSION_ACK", R.MAV_MISSION_OPERATION_CANCELLED)]
    assert (replies[5][0].target_system, replies[5][0].target_component) == GCS
    assert not w.svc.uploading and w.poll(5.0) == []
    assert (w.svc.mission, w.svc.changed) == before
    assert w.send(w.item_int(_mission()[1])) == []  # a late item is ignored


def test_timeouts_are_configurable():
    w = MissionWire(item_timeout_s=0.1, max_retries=2, default_timeout_s=10.0)
    w.send(w.count(2))
    assert [len(w.poll(t)) for t in (0.05, 0.1, 0.2)] == [0, 1, 1]
    assert w.poll(0.3)[0].type == R.MAV_MISSION_OPERATION_CANCELLED


def test_wrong_items_forever_end_at_the_overall_timeout():
    w = MissionWire()
    items = _mission()
    w.send(w.count(3))
    for k in range(7):
        w.now = 0.25 * k
        out = w.send(w.item_int(items[2]))        # never the expected one
        if w.now < 1.5:
            assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].seq == 0
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == R.MAV_MISSION_OPERATION_CANCELLED
    assert w.svc.mission == () and w.svc.changed == 0


def test_second_count_restarts_the_upload():
    w = MissionWire()
    items = _mission()
    w.send(w.count(5))
    w.send(w.item_int(items[0]))
    w.send(w.item_int(items[1]))
    out = w.send(w.count(2))                      # the same GCS starts again: new transfer
    assert (out[0].get_type(), out[0].seq) == ("MISSION_REQUEST_INT", 0)
    new = [_wp(0, 0.01, 0.0), _wp(1, 0.02, 0.0)]
    assert w.send(w.item_int(new[0]))[0].seq == 1
    assert w.send(w.item_int(new[1]))[0].type == R.MAV_MISSION_ACCEPTED
    assert len(w.svc.mission) == 2 and w.svc.mission[1].lat_deg == pytest.approx(HOME_LAT + 0.02, abs=1e-7)


def test_count_from_another_gcs_mid_upload_is_denied():
    w = MissionWire()
    items = _mission()[:2]
    w.send(w.count(2))
    out = w.send(w.count(3, mav=w.other_gcs_mav), sender=w.other_gcs_mav)
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == R.MAV_MISSION_DENIED
    assert (out[0].target_system, out[0].target_component) == (254, 190)
    assert w.send(w.item_int(items[0]))[0].seq == 1        # the first upload goes on
    assert w.send(w.item_int(items[1]))[0].type == R.MAV_MISSION_ACCEPTED


def _bad(**kw):
    return MissionItem(**{"seq": 1, "frame": mi.FRAME_GLOBAL_RELATIVE_ALT_INT, "command": mi.NAV_WAYPOINT,
                          "x": HOME_LAT, "y": HOME_LON, **kw})


BAD_ITEMS = [
    ("unsupported command (NAV_LAND)", _bad(command=21), R.MAV_MISSION_UNSUPPORTED),
    ("local frame", _bad(frame=1), R.MAV_MISSION_UNSUPPORTED_FRAME),
    ("terrain frame", _bad(frame=10), R.MAV_MISSION_UNSUPPORTED_FRAME),
    ("positional item in MAV_FRAME_MISSION", _bad(frame=mi.FRAME_MISSION), R.MAV_MISSION_UNSUPPORTED_FRAME),
    ("latitude > 90", _bad(x=91.0), R.MAV_MISSION_INVALID_PARAM5_X),
    ("latitude < -90", _bad(x=-90.5), R.MAV_MISSION_INVALID_PARAM5_X),
    ("longitude > 180", _bad(y=181.0), R.MAV_MISSION_INVALID_PARAM6_Y),
    ("altitude infinite", _bad(z=math.inf), R.MAV_MISSION_INVALID_PARAM7),
    ("negative hold time", _bad(param1=-1.0), R.MAV_MISSION_INVALID_PARAM1),
    ("negative acceptance radius", _bad(param2=-2.0), R.MAV_MISSION_INVALID_PARAM2),
    ("pass radius NaN", _bad(param3=math.nan), R.MAV_MISSION_INVALID_PARAM3),
    ("yaw infinite", _bad(param4=math.inf), R.MAV_MISSION_INVALID_PARAM4),
    ("loiter radius infinite", _bad(command=mi.NAV_LOITER_UNLIM, param3=math.inf), R.MAV_MISSION_INVALID_PARAM3),
    ("negative turns", _bad(command=mi.NAV_LOITER_TURNS, param1=-1.0), R.MAV_MISSION_INVALID_PARAM1),
    ("negative loiter time", _bad(command=mi.NAV_LOITER_TIME, param1=-5.0), R.MAV_MISSION_INVALID_PARAM1),
    ("jump beyond the mission", _bad(command=mi.DO_JUMP, frame=2, param1=7.0, param2=1.0),
     R.MAV_MISSION_INVALID_PARAM1),
    ("jump to itself", _bad(command=mi.DO_JUMP, frame=2, param1=1.0, param2=1.0), R.MAV_MISSION_INVALID_PARAM1),
    ("jump to a fraction", _bad(command=mi.DO_JUMP, frame=2, param1=0.5, param2=1.0), R.MAV_MISSION_INVALID_PARAM1),
    ("jump forever", _bad(command=mi.DO_JUMP, frame=2, param1=0.0, param2=-1.0), R.MAV_MISSION_INVALID_PARAM2),
    ("jump repeat beyond the bound", _bad(command=mi.DO_JUMP, frame=2, param1=0.0, param2=5000.0),
     R.MAV_MISSION_INVALID_PARAM2),
    ("speed above the limit", _bad(command=mi.DO_CHANGE_SPEED, frame=2, param1=1.0, param2=25.0),
     R.MAV_MISSION_INVALID_PARAM2),
    ("speed zero", _bad(command=mi.DO_CHANGE_SPEED, frame=2, param1=1.0, param2=0.0), R.MAV_MISSION_INVALID_PARAM2),
    ("climb speed type", _bad(command=mi.DO_CHANGE_SPEED, frame=2, param1=2.0, param2=1.0),
     R.MAV_MISSION_INVALID_PARAM1),
    ("relative speed", _bad(command=mi.DO_CHANGE_SPEED, frame=2, param1=1.0, param2=1.0, param4=1.0),
     R.MAV_MISSION_INVALID_PARAM4),
]


@pytest.mark.parametrize("label,item,code", BAD_ITEMS, ids=[b[0] for b in BAD_ITEMS])
def test_each_invalid_item_gets_its_code_and_the_previous_mission_stays(label, item, code):
    w = MissionWire(max_speed_mps=20.0)
    w.upload(_mission())
    before = (w.svc.mission, w.svc.current_seq, w.svc.changed)
    items = [_wp(0, 0.0, 0.001), item, _wp(2, 0.0, 0.002)]
    ack = w.upload(items)
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", code)
    assert (w.svc.mission, w.svc.current_seq, w.svc.changed) == before
    assert not w.svc.uploading and w.poll(10.0) == []
    ok, got, text = mi.validate_mission(items)                # the same verdict off the wire
    assert (ok, got) == (False, code) and "item 1" in text


def test_legacy_float_item_with_nan_latitude_is_invalid_param5():
    w = MissionWire()
    w.send(w.count(1))
    out = w.send(w.item_float(_bad(seq=0, frame=mi.FRAME_GLOBAL_RELATIVE_ALT, x=math.nan)))
    assert out[0].type == R.MAV_MISSION_INVALID_PARAM5_X and w.svc.mission == ()


def test_a_mission_too_large_gets_no_space():
    w = MissionWire(max_items=3)
    w.upload(_mission()[:2])
    out = w.send(w.count(4))
    assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", R.MAV_MISSION_NO_SPACE)
    assert len(w.svc.mission) == 2 and not w.svc.uploading
    assert mi.validate_mission(_mission(), max_items=3)[1] == R.MAV_MISSION_NO_SPACE


def test_jump_expansion_beyond_the_bound_is_refused():
    items = [_wp(0, 0.0, 0.001), MissionItem(1, 2, mi.DO_JUMP, param1=0.0, param2=900.0),
             MissionItem(2, 2, mi.DO_JUMP, param1=0.0, param2=900.0)]
    w = MissionWire(max_steps=3000)   # 1 + 2 x 900 steps for the first loop, 3 x 900 more for the second
    assert w.upload(items).type == R.MAV_MISSION_INVALID_PARAM2
    assert w.svc.mission == ()


def test_items_out_of_sequence_in_validate_mission():
    items = _mission()[:3]
    items[1], items[2] = items[2], items[1]
    assert mi.validate_mission(items)[1] == R.MAV_MISSION_INVALID_SEQUENCE


def test_clear_all_and_count_zero_clear_the_mission():
    w = MissionWire()
    w.upload(_mission())
    out = w.send(w.gcs_mav.mission_clear_all_encode(*VEHICLE, 0))
    assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", R.MAV_MISSION_ACCEPTED)
    assert w.svc.mission == () and w.svc.changed == 2
    w.upload(_mission()[:1])
    assert w.upload([]).type == R.MAV_MISSION_ACCEPTED       # count 0 means clear
    assert w.svc.mission == () and w.svc.changed == 4
    got = w.send(w.gcs_mav.mission_request_list_encode(*VEHICLE, 0))
    assert got[0].count == 0


def test_set_current_broadcasts_mission_current_or_statustext():
    w = MissionWire()
    w.upload(_mission())
    out = w.send(w.gcs_mav.mission_set_current_encode(*VEHICLE, 3))
    assert [m.get_type() for m in out] == ["MISSION_CURRENT"]
    assert (out[0].seq, out[0].total) == (3, len(_mission()))
    assert w.svc.current_seq == 3 and w.svc.changed == 2
    currents = [m.current for m in w.download()]
    assert currents == [1 if i == 3 else 0 for i in range(len(_mission()))]
    out = w.send(w.gcs_mav.mission_set_current_encode(*VEHICLE, 99))
    assert [m.get_type() for m in out] == ["STATUSTEXT"] and "99" in out[0].text
    assert w.svc.current_seq == 3 and w.svc.changed == 2
    assert w.svc.note_progress(4)[0].seq == 4 and w.svc.changed == 2   # the autopilot's own progress


def test_legacy_upload_and_download():
    w = MissionWire()
    items = _mission()[:4]
    ack = w.upload(items, legacy=True)
    assert ack.type == R.MAV_MISSION_ACCEPTED
    assert w.svc.mission[2].lat_deg == pytest.approx(items[2].lat_deg, abs=1e-5)   # float32 degrees
    got = w.download(legacy=True)
    assert [m.get_type() for m in got] == ["MISSION_ITEM"] * 4      # answered in the form asked
    assert [m.command for m in got] == [it.command for it in items]
    assert got[2].x == pytest.approx(items[2].x, abs=1e-5)
    w2 = MissionWire(legacy_request_reply="item_int")
    w2.upload(items)
    assert {m.get_type() for m in w2.download(legacy=True)} == {"MISSION_ITEM_INT"}


def test_legacy_items_get_legacy_requests():
    w = MissionWire()
    items = _mission()[:2]
    assert w.send(w.count(2))[0].get_type() == "MISSION_REQUEST_INT"
    out = w.send(w.item_float(items[0]))
    assert (out[0].get_type(), out[0].seq) == ("MISSION_REQUEST", 1)
    assert w.poll(0.3)[0].get_type() == "MISSION_REQUEST"


def test_cancellation_by_the_gcs_keeps_the_old_mission():
    w = MissionWire()
    w.upload(_mission()[:1])
    before = (w.svc.mission, w.svc.changed)
    w.send(w.count(3))
    w.send(w.item_int(_mission()[0]))
    out = w.send(w.gcs_mav.mission_ack_encode(*VEHICLE, R.MAV_MISSION_OPERATION_CANCELLED, 0))
    assert out == [] and not w.svc.uploading
    assert w.poll(1.0) == [] and (w.svc.mission, w.svc.changed) == before


def test_lost_final_ack_is_repeated():
    w = MissionWire()
    items = _mission()[:2]
    w.upload(items)
    again = w.send(w.item_int(items[1]))          # the GCS did not hear the ACK and resends
    assert again[0].get_type() == "MISSION_ACK" and again[0].type == R.MAV_MISSION_ACCEPTED
    assert w.svc.changed == 1


def test_download_request_beyond_the_mission_is_invalid_sequence():
    w = MissionWire()
    w.upload(_mission()[:2])
    out = w.send(w.gcs_mav.mission_request_int_encode(*VEHICLE, 2, 0))
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == R.MAV_MISSION_INVALID_SEQUENCE


def test_download_during_an_upload_serves_the_active_mission():
    w = MissionWire()
    w.upload(_mission()[:2])
    w.send(w.count(3))
    out = w.send(w.gcs_mav.mission_request_list_encode(*VEHICLE, 0), sender=w.other_gcs_mav)
    assert out[0].count == 2 and (out[0].target_system, out[0].target_component) == (254, 190)
    assert w.svc.uploading                         # the upload of the first GCS is untouched


def test_messages_for_other_targets_are_ignored_broadcast_accepted():
    w = MissionWire()
    assert w.send(w.gcs_mav.mission_request_list_encode(2, 1, 0)) == []
    assert w.send(w.gcs_mav.mission_request_list_encode(1, 5, 0)) == []
    assert w.send(w.gcs_mav.mission_request_list_encode(0, 0, 0))[0].get_type() == "MISSION_COUNT"
    assert w.send(w.gcs_mav.mission_count_encode(3, 1, 2, 0)) == [] and not w.svc.uploading
    assert w.send(w.gcs_mav.heartbeat_encode(6, 8, 0, 0, 0)) == []


def test_other_mission_types_are_unsupported_and_change_nothing():
    """Fence and rally plans are stored (test_fence_protocol.py); an unknown type, or ALL
    anywhere but MISSION_CLEAR_ALL, is refused."""
    w = MissionWire()
    w.upload(_mission()[:2])
    before = (w.svc.mission, w.svc.changed)
    for msg in (w.count(3, mission_type=3),
                w.count(3, mission_type=mavlink2.MAV_MISSION_TYPE_ALL),
                w.gcs_mav.mission_request_list_encode(*VEHICLE, mavlink2.MAV_MISSION_TYPE_ALL),
                w.gcs_mav.mission_clear_all_encode(*VEHICLE, 7)):
        out = w.send(msg)
        assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", R.MAV_MISSION_UNSUPPORTED)
        assert out[0].mission_type == msg.mission_type
    assert (w.svc.mission, w.svc.changed) == before and not w.svc.uploading


def test_partial_lists_are_unsupported():
    w = MissionWire()
    w.upload(_mission()[:3])
    for msg in (w.gcs_mav.mission_write_partial_list_encode(*VEHICLE, 1, 1, 0),
                w.gcs_mav.mission_request_partial_list_encode(*VEHICLE, 0, 2, 0)):
        out = w.send(msg)
        assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", R.MAV_MISSION_UNSUPPORTED)
    assert len(w.svc.mission) == 3 and w.svc.changed == 1


def test_initial_mission_is_validated():
    mav = encoder(VEHICLE)
    got = MissionService(mav, mission=_mission()).mission
    assert all(_same(_fields(a), _fields(b)) for a, b in zip(got, _mission())) and len(got) == len(_mission())
    with pytest.raises(ValueError, match="item 1"):
        MissionService(mav, mission=[_wp(0, 0, 0), _bad(command=21)])


def test_download_carries_each_items_altitude():
    w = MissionWire()
    items = [_wp(0, 0.001, 0.0, z=5.0), _wp(1, 0.002, 0.0, z=-2.5)]
    assert w.upload(items).type == R.MAV_MISSION_ACCEPTED
    assert [(m.z, m.mission_type) for m in w.download()] == [(5.0, 0), (-2.5, 0)]


def test_an_upload_started_late_in_the_run_times_out_from_its_start():
    w = MissionWire()
    w.now = 1000.0
    assert w.send(w.count(2))[0].seq == 0
    assert [(m.get_type(), m.seq) for m in w.poll(1000.25)] == [("MISSION_REQUEST_INT", 0)]   # a retry, not a cancel
    assert w.svc.uploading


@pytest.mark.parametrize("kw,ok", [
    (dict(item_timeout_s=1e-3), True), (dict(item_timeout_s=0.0), False),
    (dict(default_timeout_s=1e-3), True), (dict(default_timeout_s=0.0), False),
    (dict(max_retries=0), True), (dict(max_retries=-1), False),
    (dict(max_items=0), True), (dict(max_items=-1), False),
])
def test_service_settings_at_their_bounds(kw, ok):
    if ok:
        MissionWire(**kw)
    else:
        with pytest.raises(ValueError, match=r"^timeouts must be > 0, max_retries and max_items >= 0$"):
            MissionWire(**kw)


def test_legacy_reply_setting_is_checked_and_ids_can_be_given():
    with pytest.raises(ValueError, match=r"^legacy_request_reply must be 'item' or 'item_int'$"):
        MissionWire(legacy_request_reply="int")
    w = MissionWire(system_id=7, component_id=9)
    assert (w.svc.system_id, w.svc.component_id) == (7, 9)


def test_the_default_is_five_retries():
    w = MissionWire(default_timeout_s=100.0)
    w.send(w.count(2))
    replies = [w.poll(0.25 * k) for k in range(1, 7)]
    assert [len(r) for r in replies[:5]] == [1] * 5 and all(r[0].get_type() == "MISSION_REQUEST_INT"
                                                            for r in replies[:5])
    assert replies[5][0].type == R.MAV_MISSION_OPERATION_CANCELLED


def test_the_item_limit_reaches_the_initial_mission_and_uploads():
    with pytest.raises(ValueError, match=r"^initial mission: "):
        MissionWire(max_items=1, mission=_mission()[:2])
    w = MissionWire(max_items=2)
    assert w.upload(_mission()[:2]).type == R.MAV_MISSION_ACCEPTED
    assert w.send(w.count(3))[0].type == R.MAV_MISSION_NO_SPACE
