"""Mission files: QGC WPL 110 and QGroundControl .plan round trips, interop, errors."""

import json
import math

import pytest

import drivers.mavlink_link  # noqa: F401  (sets MAVLINK20 before pymavlink is imported)
from pymavlink import mavutil, mavwp  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from autopilot.mavlink import mission_items as mi  # noqa: E402
from autopilot.gcs.mission_files import (  # noqa: E402
    MissionFileError,
    PlannedHome,
    load_mission,
    load_plan,
    load_wpl,
    save_plan,
    save_wpl,
)
from autopilot.mavlink.mission_items import MissionItem  # noqa: E402
from autopilot.gcs.mission_protocol import MissionService  # noqa: E402
from mavlink_wire import GCS, VEHICLE, encoder

HOME = PlannedHome(59.9138688, 10.7522454, 12.5)


def _items():
    """Full 1e-7 degree precision, a NaN, every supported command."""
    return [
        MissionItem(0, 6, mi.NAV_WAYPOINT, current=1, param2=3.0, x=59.9141234, y=10.7531987, z=0.0),
        MissionItem(1, 2, mi.DO_CHANGE_SPEED, param1=1.0, param2=2.5, param3=-1.0),
        MissionItem(2, 3, mi.NAV_LOITER_TURNS, param1=2.0, param3=-40.0, param4=math.nan, x=59.9152001,
                    y=10.7549999, z=5.0),
        MissionItem(3, 6, mi.NAV_LOITER_TIME, param1=45.0, param3=25.0, x=-33.8567844, y=-151.2152967),
        MissionItem(4, 2, mi.DO_JUMP, param1=2.0, param2=3.0),
        MissionItem(5, 6, mi.NAV_WAYPOINT, param1=10.0, x=59.9130000, y=10.7500001),
        MissionItem(6, 2, mi.NAV_RETURN_TO_LAUNCH),
    ]


def _tuple(it):
    return (it.seq, it.frame, it.command, it.current, it.autocontinue) + it.params + (it.mission_type,)


def _assert_same(got, want, abs_tol=0.0):
    assert len(got) == len(want)
    for a, b in zip(got, want):
        for x, y in zip(_tuple(a), _tuple(b)):
            assert (math.isnan(x) and math.isnan(y)) or x == pytest.approx(y, abs=abs_tol), (a, b)


def test_wpl_round_trip_with_home_as_item0(tmp_path):
    path = tmp_path / "m.waypoints"
    save_wpl(path, _items(), home=HOME)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110" and len(lines) == 2 + len(_items())
    assert all(len(line.split("\t")) == 12 for line in lines[1:])
    assert lines[1].split("\t")[:4] == ["0", "1", "0", "16"]        # home, as Mission Planner writes it
    got = load_wpl(path)
    assert got.home_is_item0 is True and got.home == HOME
    _assert_same(got.items, _items())                               # exact: 1e-7 degree survives


def test_wpl_round_trip_without_home(tmp_path):
    path = tmp_path / "m.waypoints"
    save_wpl(path, _items())
    got = load_wpl(path)
    assert got.home_is_item0 is False and got.home is None           # item 0 does not look like home
    _assert_same(got.items, _items())
    forced = load_wpl(path, home_is_item0=True)
    assert forced.home == PlannedHome(59.9141234, 10.7531987, 0.0) and len(forced.items) == len(_items()) - 1
    assert forced.items[0].seq == 0 and forced.items[0].command == mi.DO_CHANGE_SPEED


def test_mission_planner_file_home_is_detected(tmp_path):
    path = tmp_path / "mp.waypoints"
    path.write_text("QGC WPL 110\n"
                    "0\t1\t0\t16\t0.000000\t0.000000\t0.000000\t0.000000\t-35.363262\t149.165237\t584.090000\t1\n"
                    "1\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t-35.362000\t149.166000\t20.000000\t1\n"
                    "# a comment, as MAVProxy writes them\n"
                    "\n"
                    "2\t0\t3\t20\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1\n")
    got = load_wpl(path)
    assert got.home_is_item0 and got.home == PlannedHome(-35.363262, 149.165237, 584.09)
    assert [(it.seq, it.command) for it in got.items] == [(0, 16), (1, 20)]
    assert got.items[0].x == -35.362
    assert mi.validate_mission(got.items)[0]
    assert len(load_wpl(path, home_is_item0=False).items) == 3


def test_wpl_files_interoperate_with_pymavlink_mavwp(tmp_path):
    mavutil.set_dialect("ardupilotmega")
    ours = tmp_path / "ours.waypoints"
    save_wpl(ours, _items(), home=HOME)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(ours)) == len(_items()) + 1
    for it, w in zip(_items(), [loader.wp(i) for i in range(1, loader.count())]):
        assert (w.frame, w.command, w.current, w.autocontinue) == (it.frame, it.command, it.current, it.autocontinue)
        for a, b in zip((w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z), it.params):
            assert (math.isnan(a) and math.isnan(b)) or a == b
    theirs = tmp_path / "theirs.waypoints"
    loader.save(str(theirs))                       # pymavlink writes 6 decimals
    got = load_wpl(theirs)
    assert got.home_is_item0 and got.home.lat_deg == pytest.approx(HOME.lat_deg, abs=1e-6)
    _assert_same(got.items, _items(), abs_tol=1e-6)


@pytest.mark.parametrize("text,where,what", [
    ("QGC WPL 100\n", ":1:", "not a QGC WPL 110 file"),
    ("", ":1:", "not a QGC WPL 110 file"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\n", ":2:", "expected 12 fields"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n\n1\t0\t3\t16\t0\t0\tx\t0\t1\t2\t3\t1\n", ":4:",
     "param3 'x' is not a number"),
    ("QGC WPL 110\n0\t0\t0\t16.5\t0\t0\t0\t0\t1\t2\t3\t1\n", ":2:", "command '16.5' is not an integer"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n2\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", ":3:",
     "seq 2, expected 1"),
])
def test_wpl_errors_name_the_file_and_line(tmp_path, text, where, what):
    path = tmp_path / "bad.waypoints"
    path.write_text(text)
    with pytest.raises(MissionFileError) as exc:
        load_wpl(path)
    assert str(exc.value).startswith(str(path) + where) and what in str(exc.value)


def test_missing_file_is_a_mission_file_error(tmp_path):
    with pytest.raises(MissionFileError, match="cannot read"):
        load_wpl(tmp_path / "nope.waypoints")
    with pytest.raises(MissionFileError, match="cannot read"):
        load_plan(tmp_path / "nope.plan")


def test_plan_round_trip(tmp_path):
    path = tmp_path / "m.plan"
    save_plan(path, _items(), home=HOME, cruise_speed_mps=2.0)
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["plannedHomePosition"] == [HOME.lat_deg, HOME.lon_deg,
                                                                                     HOME.alt_m]
    items = doc["mission"]["items"]
    assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
    assert items[4]["command"] == mi.DO_JUMP and items[4]["params"][0] == 3     # the doJumpId of item 2
    assert items[2]["params"][3] is None                                        # NaN is null in JSON
    got = load_mission(path)
    assert got.home == HOME and got.cruise_speed_mps == 2.0 and got.home_is_item0 is None
    _assert_same(got.items, _items())


def _qgc_plan(items):
    return {"fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
            "mission": {"cruiseSpeed": 15, "firmwareType": 3, "hoverSpeed": 5, "vehicleType": 10, "version": 2,
                        "globalPlanAltitudeMode": 1, "plannedHomePosition": [47.3977419, 8.545594, 487.989],
                        "items": items}}


def _simple(command, params, jump_id, frame=3):
    return {"AMSLAltAboveTerrain": None, "Altitude": 50, "AltitudeMode": 1, "autoContinue": True,
            "command": command, "doJumpId": jump_id, "frame": frame, "params": params, "type": "SimpleItem"}


def test_qgc_plan_with_do_jump_by_id_and_nulls(tmp_path):
    path = tmp_path / "qgc.plan"
    path.write_text(json.dumps(_qgc_plan([
        _simple(16, [0, 0, 0, None, 47.3985099, 8.5451002, 50], 1),
        _simple(16, [0, 2, 0, None, 47.3990001, 8.5461002, 50], 2),
        _simple(178, [1, 3, -1, 0, 0, 0, 0], 3, frame=2),
        _simple(177, [2, 1, 0, 0, 0, 0, 0], 4, frame=2),
        _simple(20, [0, 0, 0, 0, 0, 0, 0], 5, frame=2),
    ]), indent=2))
    got = load_plan(path)
    assert got.home == PlannedHome(47.3977419, 8.545594, 487.989) and got.cruise_speed_mps == 15
    assert [it.seq for it in got.items] == [0, 1, 2, 3, 4] and got.items[0].current == 1
    assert got.items[3].param1 == 1.0                        # doJumpId 2 is the item at index 1
    assert math.isnan(got.items[0].param4) and got.items[1].x == 47.3990001
    assert mi.validate_mission(got.items)[0]


def test_plan_complex_item_is_refused_with_its_type_and_index(tmp_path):
    path = tmp_path / "survey.plan"
    path.write_text(json.dumps(_qgc_plan([
        _simple(16, [0, 0, 0, None, 47.3985099, 8.5451002, 50], 1),
        {"type": "ComplexItem", "complexItemType": "survey", "version": 4, "polygon": [[47.39, 8.54]]},
    ])))
    with pytest.raises(MissionFileError) as exc:
        load_plan(path)
    assert str(exc.value) == f"{path}: unsupported item type ComplexItem (survey) at index 1"


@pytest.mark.parametrize("content,what", [
    ('{"fileType": "Plan",\n "mission": {"items": [}\n}', "invalid JSON at line 2 column"),
    ('{"fileType": "Mission", "mission": {"items": []}}', 'fileType must be "Plan"'),
    ('{"fileType": "Plan", "mission": {}}', "mission.items must be a list"),
    (json.dumps(_qgc_plan([_simple(16, [0, 0, 0, 0, 1, 2], 1)])), "mission.items[0]: params must be a list of 7"),
    (json.dumps(_qgc_plan([_simple(16, [0, 0, 0, 0, 1, 2, "x"], 1)])), "mission.items[0]: params[6] must be a number"),
    (json.dumps(_qgc_plan([{"type": "SimpleItem", "frame": 3, "params": [0] * 7}])),
     "mission.items[0]: missing 'command'"),
    (json.dumps(_qgc_plan([_simple(16, [0] * 7, 1), _simple(177, [9, 1, 0, 0, 0, 0, 0], 2)])),
     "mission.items[1]: DO_JUMP target doJumpId 9.0 is not the doJumpId of any item"),
    (json.dumps(_qgc_plan([{"type": "Fancy"}])), "unsupported item type 'Fancy' at index 0"),
])
def test_plan_errors_name_the_file_and_item(tmp_path, content, what):
    path = tmp_path / "bad.plan"
    path.write_text(content)
    with pytest.raises(MissionFileError) as exc:
        load_plan(path)
    assert str(exc.value).startswith(str(path)) and what in str(exc.value)


def test_a_loaded_file_uploads_and_downloads_unchanged(tmp_path):
    """File -> GCS -> wire -> vehicle -> wire -> file: the same items."""
    path = tmp_path / "m.plan"
    save_plan(path, _items(), home=HOME)
    items = load_plan(path).items
    vehicle = encoder(VEHICLE)
    gcs = encoder(GCS)
    rx_v, rx_g = mavlink2.MAVLink(None), mavlink2.MAVLink(None)
    svc = MissionService(vehicle)

    def send(msg):
        return [rx_g.parse_buffer(out.pack(vehicle))[0] for out in svc.handle(rx_v.parse_buffer(msg.pack(gcs))[0], 0.0)]

    out = send(gcs.mission_count_encode(1, 1, len(items), 0))
    while out[0].get_type() == "MISSION_REQUEST_INT":
        it = items[out[0].seq]
        x, y = mi.int_xy(it)
        out = send(gcs.mission_item_int_encode(1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                               it.param1, it.param2, it.param3, it.param4, x, y, it.z, 0))
    assert out[0].type == mi.MavMissionResult.MAV_MISSION_ACCEPTED
    back = tmp_path / "back.waypoints"
    save_wpl(back, svc.mission, home=HOME)
    _assert_same(load_wpl(back).items, _items(), abs_tol=1e-9)


def test_a_mission_file_too_big_for_the_vehicle_is_refused_naming_the_file(tmp_path):
    """The autopilot stores MAX_MISSION_ITEMS items; a longer file is refused at start, with its
    name (not later, by the ground-station service, without it)."""
    from autopilot.gcs.station import MAX_MISSION_ITEMS
    from autopilot.runner import load_mission_file

    lines = ["QGC WPL 110"]
    for i in range(MAX_MISSION_ITEMS + 1):
        lines.append(f"{i}\t0\t3\t16\t0\t2\t0\t0\t{63.43 + 1e-5 * i:.8f}\t10.39\t0.000000\t1")
    path = tmp_path / "long.txt"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"long\.txt.*" + str(MAX_MISSION_ITEMS)):
        load_mission_file(path)
    path.write_text("\n".join(lines[:-1]) + "\n")
    assert len(load_mission_file(path)) == MAX_MISSION_ITEMS
