"""Fence and rally plans over the mission protocol (MAV_MISSION_TYPE_FENCE / RALLY): real MAVLink 2
wire round trips to MissionService, their checks (fence_items), and .plan files."""

import json

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.gcs import fence_items as fi
from autopilot.mavlink import mission_items as mi
from autopilot.gcs.mission_files import load_plan, save_plan
from autopilot.mavlink.mission_items import MavMissionResult as R
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.mission_protocol import MissionService
from core.geodesy import Home, geodetic_from_ned
from mavlink_wire import GCS, VEHICLE, Wire

HOME = Home(59.4321098, 10.6543210, 0.0)
MISSION, FENCE, RALLY = 0, mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY


def ll(n, e):
    lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
    return lat, lon


def vertex(seq, n_m, e_m, count, command=fi.POLYGON_INCLUSION, frame=mi.FRAME_GLOBAL_INT):
    lat, lon = ll(n_m, e_m)
    return MissionItem(seq, frame, command, param1=float(count), x=lat, y=lon, mission_type=FENCE)


def square(first_seq=0, half_m=50.0, command=fi.POLYGON_INCLUSION):
    corners = [(-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m)]
    return [vertex(first_seq + i, n, e, 4, command) for i, (n, e) in enumerate(corners)]


def circle(seq, n_m, e_m, radius_m, command=fi.CIRCLE_EXCLUSION):
    lat, lon = ll(n_m, e_m)
    return MissionItem(seq, mi.FRAME_GLOBAL_INT, command, param1=radius_m, x=lat, y=lon, mission_type=FENCE)


def rally(seq, n_m, e_m):
    lat, lon = ll(n_m, e_m)
    return MissionItem(seq, mi.FRAME_GLOBAL_RELATIVE_ALT_INT, fi.RALLY_POINT, x=lat, y=lon, z=5.0, mission_type=RALLY)


def waypoints(n):
    return [MissionItem(i, mi.FRAME_GLOBAL_RELATIVE_ALT_INT, mi.NAV_WAYPOINT, x=ll(10.0 * i, 0.0)[0],
                        y=ll(10.0 * i, 0.0)[1]) for i in range(n)]


class PlanWire(Wire):
    def __init__(self, **kw):
        super().__init__()
        self.svc = MissionService(self.vehicle_mav, **kw)

    def send(self, msg, sender=None):
        return self.to_gcs(self.svc.handle(self.to_vehicle(msg, sender), self.now))

    def item_int(self, it):
        x, y = mi.int_xy(it)
        return self.gcs_mav.mission_item_int_encode(*VEHICLE, it.seq, it.frame, it.command, it.current,
                                                    it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                    x, y, it.z, it.mission_type)

    def upload(self, items, mission_type):
        """A well-behaved GCS; returns (the final ACK, the requests' mission types)."""
        out = self.send(self.gcs_mav.mission_count_encode(*VEHICLE, len(items), mission_type))
        types = []
        for _ in range(2 * len(items) + 2):
            assert len(out) == 1
            msg = out[0]
            if msg.get_type() == "MISSION_ACK":
                return msg, types
            assert msg.get_type() == "MISSION_REQUEST_INT" and (msg.target_system, msg.target_component) == GCS
            types.append(msg.mission_type)
            out = self.send(self.item_int(items[msg.seq]))
        raise AssertionError("upload did not finish")

    def download(self, mission_type):
        out = self.send(self.gcs_mav.mission_request_list_encode(*VEHICLE, mission_type))
        assert [m.get_type() for m in out] == ["MISSION_COUNT"] and out[0].mission_type == mission_type
        got = []
        for seq in range(out[0].count):
            reply = self.send(self.gcs_mav.mission_request_int_encode(*VEHICLE, seq, mission_type))
            assert len(reply) == 1 and reply[0].mission_type == mission_type
            got.append(MissionItem.from_message(reply[0]))
        return got


def _same(a, b):
    assert [(x.seq, x.frame, x.command, x.param1, x.mission_type) for x in a] == \
        [(y.seq, y.frame, y.command, y.param1, y.mission_type) for y in b]
    for x, y in zip(a, b):
        assert x.x == pytest.approx(y.x, abs=1e-7) and x.y == pytest.approx(y.y, abs=1e-7)


def test_each_type_is_uploaded_downloaded_and_stored_separately():
    w = PlanWire()
    mission = waypoints(3)
    fence = square() + [circle(4, 0.0, 0.0, 10.0)]
    points = [rally(0, 20.0, 20.0), rally(1, -30.0, 0.0)]
    for items, mt in ((mission, MISSION), (fence, FENCE), (points, RALLY)):
        ack, types = w.upload(items, mt)
        assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, mt) and types == [mt] * len(items)
    assert w.svc.revisions == {MISSION: 1, FENCE: 1, RALLY: 1}
    assert w.svc.changed == 1 and w.svc.installs == 1           # the pilot hears of the mission only
    assert len(w.svc.mission) == 3 and len(w.svc.plan(FENCE)) == 5 and len(w.svc.plan(RALLY)) == 2
    _same(w.download(FENCE), fence)
    _same(w.download(RALLY), points)
    _same(w.download(MISSION), mission)
    # a new fence replaces the fence only
    ack, _ = w.upload(square(half_m=30.0), FENCE)
    assert ack.type == R.MAV_MISSION_ACCEPTED and len(w.svc.plan(FENCE)) == 4
    assert len(w.svc.mission) == 3 and len(w.svc.plan(RALLY)) == 2 and w.svc.changed == 1


def test_clear_and_count_per_type_and_clear_all_types():
    w = PlanWire()
    w.upload(waypoints(2), MISSION)
    w.upload(square(), FENCE)
    w.upload([rally(0, 1.0, 1.0)], RALLY)
    out = w.send(w.gcs_mav.mission_clear_all_encode(*VEHICLE, FENCE))
    assert (out[0].type, out[0].mission_type) == (R.MAV_MISSION_ACCEPTED, FENCE)
    assert w.svc.plan(FENCE) == () and len(w.svc.mission) == 2 and len(w.svc.plan(RALLY)) == 1
    assert w.send(w.gcs_mav.mission_request_list_encode(*VEHICLE, FENCE))[0].count == 0
    ack, _ = w.upload([], RALLY)                               # count 0 clears (the standard)
    assert ack.type == R.MAV_MISSION_ACCEPTED and w.svc.plan(RALLY) == () and len(w.svc.mission) == 2
    w.upload(square(), FENCE)
    out = w.send(w.gcs_mav.mission_clear_all_encode(*VEHICLE, mavlink2.MAV_MISSION_TYPE_ALL))
    assert (out[0].type, out[0].mission_type) == (R.MAV_MISSION_ACCEPTED, mavlink2.MAV_MISSION_TYPE_ALL)
    assert w.svc.mission == () and w.svc.plan(FENCE) == () and w.svc.plan(RALLY) == ()
    out = w.send(w.gcs_mav.mission_request_int_encode(*VEHICLE, 0, FENCE))
    assert (out[0].get_type(), out[0].type, out[0].mission_type) == ("MISSION_ACK", R.MAV_MISSION_INVALID_SEQUENCE,
                                                                     FENCE)


def _bad_fences():
    sq = square()
    bowtie = [vertex(i, n, e, 4) for i, (n, e) in enumerate([(0, 0), (20, 20), (20, 0), (0, 20)])]
    return [
        ("two vertices", [vertex(0, 0, 0, 2), vertex(1, 10, 0, 2)], R.MAV_MISSION_INVALID_PARAM1, 0),
        ("count beyond the upload", [vertex(i, 10 * i, 0, 5) for i in range(4)], R.MAV_MISSION_INVALID_PARAM1, 0),
        ("inconsistent counts", sq[:2] + [vertex(2, 50, 50, 3)] + sq[3:], R.MAV_MISSION_INVALID_PARAM1, 3),
        ("polygon cut short", sq[:3] + [circle(3, 0, 0, 5.0)], R.MAV_MISSION_INVALID_PARAM1, 3),
        ("zero radius", sq + [circle(4, 0, 0, 0.0)], R.MAV_MISSION_INVALID_PARAM1, 4),
        ("negative radius", [circle(0, 0, 0, -3.0, fi.CIRCLE_INCLUSION)], R.MAV_MISSION_INVALID_PARAM1, 0),
        ("self-intersecting", bowtie, R.MAV_MISSION_INVALID, 3),
        ("a waypoint in a fence", sq + [MissionItem(4, 6, mi.NAV_WAYPOINT, x=59.4, y=10.6, mission_type=FENCE)],
         R.MAV_MISSION_UNSUPPORTED, 4),
        ("a local frame", [MissionItem(0, 1, fi.CIRCLE_EXCLUSION, param1=5.0, x=1.0, y=1.0, mission_type=FENCE)],
         R.MAV_MISSION_UNSUPPORTED_FRAME, 0),
    ]


@pytest.mark.parametrize("why, items, code, last_seq", _bad_fences(), ids=[b[0] for b in _bad_fences()])
def test_malformed_fences_are_nacked_and_keep_the_old_one(why, items, code, last_seq):
    w = PlanWire()
    w.upload(square(half_m=80.0), FENCE)
    before = w.svc.plan(FENCE)
    ack, _ = w.upload(items, FENCE)
    assert (ack.type, ack.mission_type) == (code, FENCE), why
    assert w.svc.plan(FENCE) == before and w.svc.revisions[FENCE] == 1 and not w.svc.uploading
    assert w.svc.stats["uploads_failed"] == 1


def test_whole_fence_checks_name_the_item():
    sq = square()
    ok, code, text = fi.validate_fence(sq[:2] + [vertex(2, 50, 50, 3)] + sq[3:])
    assert (ok, code) == (False, R.MAV_MISSION_INVALID_PARAM1)
    assert text.startswith("item 2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): vertex 2 of the polygon starting at item 0")
    bowtie = [vertex(i, n, e, 4) for i, (n, e) in enumerate([(0, 0), (20, 20), (20, 0), (0, 20)])]
    ok, code, text = fi.validate_fence(bowtie)
    assert (ok, code) == (False, R.MAV_MISSION_INVALID) and "self-intersecting" in text and text.startswith("item 0")
    ret = [MissionItem(i, 6, fi.FENCE_RETURN_POINT, x=59.4, y=10.6, mission_type=FENCE) for i in range(2)]
    assert fi.validate_fence(ret)[:2] == (False, R.MAV_MISSION_INVALID)
    assert fi.validate_fence(sq + [circle(4, 0, 0, 5.0)] + square(5, 10.0, fi.POLYGON_EXCLUSION))[0]
    assert fi.validate_rally([rally(0, 1, 1), MissionItem(1, 6, mi.NAV_WAYPOINT, x=1, y=1, mission_type=RALLY)])[:2] \
        == (False, R.MAV_MISSION_UNSUPPORTED)


def test_rally_nacks():
    w = PlanWire()
    bad_lat = MissionItem(0, 6, fi.RALLY_POINT, x=95.0, y=10.0, mission_type=RALLY)
    ack, _ = w.upload([bad_lat], RALLY)
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_INVALID_PARAM5_X, RALLY)
    ack, _ = w.upload([rally(0, 1, 1), MissionItem(1, 6, fi.CIRCLE_INCLUSION, param1=5, x=59.4, y=10.6,
                                                   mission_type=RALLY)], RALLY)
    assert ack.type == R.MAV_MISSION_UNSUPPORTED and w.svc.plan(RALLY) == ()


def test_the_mission_type_is_unaffected_by_fence_transfers():
    w = PlanWire()
    w.upload(waypoints(4), MISSION)
    w.svc.set_current(2)
    before = (w.svc.mission, w.svc.current_seq, w.svc.changed, w.svc.installs)
    w.upload(square(), FENCE)
    w.upload(square()[:2], FENCE)                               # refused
    w.send(w.gcs_mav.mission_clear_all_encode(*VEHICLE, RALLY))
    assert (w.svc.mission, w.svc.current_seq, w.svc.changed, w.svc.installs) == before
    # a fence item served never carries the mission's current flag
    assert all(m.current == 0 for m in [w.to_gcs(w.svc.handle(w.to_vehicle(
        w.gcs_mav.mission_request_int_encode(*VEHICLE, s, FENCE)), 0.0))[0] for s in range(4)])


def test_one_upload_at_a_time_whatever_the_type():
    w = PlanWire()
    out = w.send(w.gcs_mav.mission_count_encode(*VEHICLE, 4, FENCE))
    assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].mission_type == FENCE
    other = w.send(w.other_gcs_mav.mission_count_encode(*VEHICLE, 1, RALLY), sender=w.other_gcs_mav)
    assert (other[0].type, other[0].mission_type) == (R.MAV_MISSION_DENIED, RALLY)


def test_install_from_inside_checks_as_an_upload():
    svc = MissionService(mavlink2.MAVLink(None, 1, 1))
    svc.install(square(), FENCE)
    assert len(svc.plan(FENCE)) == 4 and svc.revisions[FENCE] == 1
    with pytest.raises(ValueError, match="vertex count"):
        svc.install([vertex(0, 0, 0, 2), vertex(1, 1, 1, 2)], FENCE)


def test_plan_file_round_trip_of_fence_and_rally(tmp_path):
    fence = square() + [circle(4, 0.0, 0.0, 10.0)] + square(5, 10.0, fi.POLYGON_EXCLUSION)
    points = [rally(0, 20.0, 20.0)]
    path = tmp_path / "f.plan"
    save_plan(path, waypoints(2), fence=fence, rally=points)
    doc = json.loads(path.read_text())
    assert len(doc["geoFence"]["polygons"]) == 2 and doc["geoFence"]["polygons"][1]["inclusion"] is False
    assert doc["geoFence"]["circles"][0]["circle"]["radius"] == 10.0 and doc["geoFence"]["circles"][0]["inclusion"] is False
    f = load_plan(path)
    # QGC's upload order: polygons, then circles
    assert [it.command for it in f.fence] == [fi.POLYGON_INCLUSION] * 4 + [fi.POLYGON_EXCLUSION] * 4 + \
        [fi.CIRCLE_EXCLUSION]
    assert fi.validate_fence(f.fence)[0] and fi.validate_rally(f.rally)[0]
    assert [(p.x, p.y) for p in f.rally] == [(points[0].x, points[0].y)] and len(f.items) == 2
