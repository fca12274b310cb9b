"""Missions as references: continuity and bounds, speeds, loiters, RTL, DO_JUMP, item_at."""

import math

import numpy as np
import pytest
from reference_checks import check_derivatives

from autopilot.mavlink import mission_items as mi
from autopilot.guidance.mission import MissionReference
from autopilot.mavlink.mission_items import MissionItem, execution_order, validate_mission
from autopilot.guidance.path import WaypointPath
from autopilot.guidance.trajectory import paper_circle
from core.geodesy import Home, geodetic_from_ned, ned_from_geodetic

HOME = Home(63.4305, 10.3951, 0.0)


def nav(seq, n_m, e_m, cmd=mi.NAV_WAYPOINT, **kw):
    lat, lon, _ = geodetic_from_ned(n_m, e_m, 0.0, HOME)
    return MissionItem(seq, mi.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=lat, y=lon, **kw)


def do(seq, cmd, p1=0.0, p2=0.0):
    return MissionItem(seq, mi.FRAME_MISSION, cmd, param1=p1, param2=p2)


def build(items, **kw):
    assert validate_mission(items)[0], validate_mission(items)
    args = dict(speed_mps=3.0, min_turn_radius_m=8.0, accel_mps2=0.5)
    args.update(kw)
    return MissionReference(items, HOME, **args)


def samples(ref, t0, t1, dt=0.02):
    ts = np.arange(t0, t1, dt)
    rs = [ref.sample(float(t)) for t in ts]
    return ts, np.array([(r.x_m, r.y_m, r.vx_mps, r.vy_mps, r.ax_mps2, r.ay_mps2) for r in rs])


def assert_smooth_and_bounded(ref, t1, v_max, dt=0.02):
    """Position and velocity continuous (no step larger than the bounds allow), speed and
    acceleration within v_max and sqrt((v_max^2/r_min)^2 + a^2)."""
    a_max = math.hypot(v_max**2 / ref.min_turn_radius_m, ref.accel_mps2)
    _, s = samples(ref, ref.start_time_s, t1, dt)
    assert np.max(np.linalg.norm(s[:, 2:4], axis=1)) <= v_max + 1e-9
    assert np.max(np.linalg.norm(s[:, 4:6], axis=1)) <= a_max + 1e-9
    assert np.max(np.linalg.norm(np.diff(s[:, 0:2], axis=0), axis=1)) <= v_max * dt + 1e-9
    assert np.max(np.linalg.norm(np.diff(s[:, 2:4], axis=0), axis=1)) <= a_max * dt + 1e-9


def xy(item):
    n, e, _ = ned_from_geodetic(item.x, item.y, 0.0, HOME)
    return n, e


def test_paper_circle_is_a_loiter_mission():
    circle = [MissionItem(0, mi.FRAME_GLOBAL_INT, mi.NAV_LOITER_UNLIM, param3=-300.0, x=HOME.lat0_deg,
                          y=HOME.lon0_deg)]
    on = MissionReference(circle, HOME, speed_mps=9.0, min_turn_radius_m=10.0, start_xy_m=(0.0, 300.0))
    paper = paper_circle()
    for t in (0.0, 3.3, 100.0, 599.0):
        a, b = on.sample(t), paper.sample(t)
        assert (a.x_m, a.y_m, a.vx_mps, a.vy_mps, a.ax_mps2, a.ay_mps2, a.jx_mps3, a.jy_mps3) == pytest.approx(
            (b.x_m, b.y_m, b.vx_mps, b.vy_mps, b.ax_mps2, b.ay_mps2, b.jx_mps3, b.jy_mps3), abs=1e-9)
    assert on.complete_time_s is None and on.item_at(1e6) == 0
    # from the centre (the paper's initial position): a 150 m half circle out onto the circle
    centre = MissionReference(circle, HOME, speed_mps=9.0, min_turn_radius_m=10.0)
    t_entry = math.pi * 150.0 / 9.0
    assert math.hypot(centre.sample(0.0).x_m, centre.sample(0.0).y_m) == pytest.approx(0.0, abs=1e-9)
    for t in np.arange(t_entry, 600.0, 7.0):
        r = centre.sample(float(t))
        assert math.hypot(r.x_m, r.y_m) == pytest.approx(300.0, abs=1e-6)
        assert math.hypot(r.vx_mps, r.vy_mps) == pytest.approx(9.0, abs=1e-9)
        assert r.x_m * r.vy_mps - r.y_m * r.vx_mps < 0.0          # anticlockwise (north -> west)
    assert_smooth_and_bounded(centre, 120.0, 9.0)


def test_mixed_mission_is_continuous_bounded_and_consistent():
    items = [nav(0, 100, 0), nav(1, 150, 80, cmd=mi.NAV_LOITER_TURNS, param1=1.0, param3=30.0),
             do(2, mi.DO_CHANGE_SPEED, 1.0, 1.5), nav(3, 0, 150, param1=5.0), nav(4, 0, 149.0),
             nav(5, 20, 20, cmd=mi.NAV_LOITER_TIME, param1=40.0, param3=-25.0),
             nav(6, 60, 60, cmd=mi.NAV_LOITER_TURNS, param1=0.5, param3=15.0), do(7, mi.NAV_RETURN_TO_LAUNCH)]
    ref = build(items)
    assert ref.complete_time_s is not None
    assert_smooth_and_bounded(ref, ref.complete_time_s + 20.0, 3.0)
    check_derivatives(ref, np.linspace(1.1, ref.complete_time_s - 1.3, 37))
    end = ref.sample(ref.complete_time_s + 50.0)
    assert (end.x_m, end.y_m, end.vx_mps, end.vy_mps) == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-6)
    times = [st.done_time_s for st in ref.steps]
    assert times == sorted(times) and [st.seq for st in ref.steps] == list(range(8))


def test_waypoint_legs_run_at_the_mission_speed_and_change_speed():
    items = [nav(0, 200, 0), do(1, mi.DO_CHANGE_SPEED, 1.0, 1.0), nav(2, 200, 200),
             do(3, mi.DO_CHANGE_SPEED, 0.0, 2.0), nav(4, 0, 200), do(5, mi.DO_CHANGE_SPEED, 1.0, -2.0),
             nav(6, 0, 0)]
    ref = build(items)

    def speed_at_leg_middle(a, b):
        for t in np.arange(0.0, ref.complete_time_s, 0.5):
            r = ref.sample(float(t))
            if math.hypot(r.x_m - (a[0] + b[0]) / 2, r.y_m - (a[1] + b[1]) / 2) < 1.0:
                return math.hypot(r.vx_mps, r.vy_mps)
        raise AssertionError("leg middle not passed")

    assert speed_at_leg_middle((0, 0), (200, 0)) == pytest.approx(3.0)
    assert speed_at_leg_middle((200, 0), (200, 200)) == pytest.approx(1.0)
    assert speed_at_leg_middle((200, 200), (0, 200)) == pytest.approx(2.0)
    assert speed_at_leg_middle((0, 200), (0, 0)) == pytest.approx(3.0)   # -2: back to the default
    assert ref.max_speed_mps == 3.0
    assert_smooth_and_bounded(ref, ref.complete_time_s + 5.0, 3.0)


def test_waypoints_are_reached_at_the_acceptance_radius_or_closest_approach():
    items = [nav(0, 100, 0, param2=6.0), nav(1, 100, 100), nav(2, 0, 100, param2=30.0), nav(3, 0, 0)]
    ref = build(items, default_acceptance_radius_m=1.0)
    dist = []
    for st in ref.steps:
        r = ref.sample(st.done_time_s)
        n, e = xy(items[st.seq])
        dist.append(math.hypot(r.x_m - n, r.y_m - e))
    # item 1 (1 m): a 90 degree fillet of radius 8 would miss it by 8 (sqrt 2 - 1) = 3.3 m, so
    # the boat stops on it and turns there; items 0 and 2 are reached at their radius
    assert dist == pytest.approx([6.0, 0.0, 30.0, 0.0], abs=1e-6)
    assert [ref.item_at(st.done_time_s - 0.1) for st in ref.steps] == [0, 1, 2, 3]
    assert ref.item_at(-5.0) == 0 and ref.item_at(ref.complete_time_s + 1.0) == 3
    # the unit-speed fillet geometry used for these events is WaypointPath's: two runs
    pts = [(0.0, 0.0)] + [xy(it) for it in items]
    runs = WaypointPath(pts[:3], 1.0, 8.0).duration_s + WaypointPath(pts[2:], 1.0, 8.0).duration_s
    assert ref.path_length_m == pytest.approx(runs, abs=1e-6)


@pytest.mark.parametrize("accept_m, stops", [(3.0, True), (4.2, False)])
def test_a_fillet_never_cuts_a_corner_by_more_than_its_acceptance_radius(accept_m, stops):
    # issue 11: a 3 m waypoint on a 90 degree corner of a 10 m fillet was passed 4.1 m away
    items = [nav(0, 100, 0, param2=accept_m), nav(1, 100, 100)]
    ref = build(items, min_turn_radius_m=10.0)
    closest = min(math.hypot(r.x_m - 100.0, r.y_m) for r in
                  (ref.sample(float(t)) for t in np.arange(0.0, ref.complete_time_s, 0.05)))
    miss = 10.0 * (math.sqrt(2.0) - 1.0)          # 4.14 m
    assert closest == pytest.approx(0.0 if stops else miss, abs=0.05)
    assert closest <= accept_m
    done = ref.sample(ref.steps[0].done_time_s)
    assert math.hypot(done.x_m - 100.0, done.y_m) <= accept_m + 1e-6


def test_hold_time_stops_at_the_waypoint():
    items = [nav(0, 50, 0, param1=12.0), nav(1, 50, 50)]
    ref = build(items)
    done = ref.steps[0].done_time_s
    for t in np.linspace(done - 11.9, done, 7):
        r = ref.sample(float(t))
        assert (r.x_m, r.y_m, r.vx_mps, r.vy_mps) == pytest.approx((50.0, 0.0, 0.0, 0.0), abs=1e-6)
    assert math.hypot(ref.sample(done + 1.0).vx_mps, ref.sample(done + 1.0).vy_mps) > 0.0


def test_a_u_turn_becomes_a_stop():
    items = [nav(0, 100, 0), nav(1, 0, 1.0)]
    ref = build(items)
    r = ref.sample(ref.steps[0].done_time_s)
    assert (r.x_m, r.y_m) == pytest.approx((100.0, 0.0), abs=1e-6)
    assert math.hypot(r.vx_mps, r.vy_mps) == pytest.approx(0.0, abs=1e-6)
    assert_smooth_and_bounded(ref, ref.complete_time_s, 3.0)


@pytest.mark.parametrize("radius", [25.0, -40.0])
def test_loiter_turns_radius_direction_and_count(radius):
    items = [nav(0, 100, 100, cmd=mi.NAV_LOITER_TURNS, param1=3.0, param3=radius), nav(1, 0, 0)]
    ref = build(items)
    entry = None
    ts, s = samples(ref, 0.0, ref.steps[0].done_time_s, 0.01)
    d = np.hypot(s[:, 0] - 100.0, s[:, 1] - 100.0)
    on = np.abs(d - abs(radius)) < 1e-6
    entry = ts[np.argmax(on)]
    assert np.all(on[ts >= entry + 0.01])
    cross = (s[:, 0] - 100.0) * s[:, 3] - (s[:, 1] - 100.0) * s[:, 2]
    assert np.all(np.sign(cross[on]) == math.copysign(1.0, radius))   # + clockwise seen from above (NED)
    travelled = 3.0 * (ref.steps[0].done_time_s - entry)               # on the circle at 3 m/s
    assert travelled == pytest.approx(3 * 2 * math.pi * abs(radius), abs=0.05)
    assert_smooth_and_bounded(ref, ref.complete_time_s, 3.0)


def test_loiter_time_and_small_radius():
    items = [nav(0, 60, 0, cmd=mi.NAV_LOITER_TIME, param1=50.0, param3=3.0)]   # below the turn radius
    ref = build(items)
    ts, s = samples(ref, 0.0, ref.complete_time_s, 0.01)
    d = np.hypot(s[:, 0] - 60.0, s[:, 1])
    entry = ts[np.argmax(np.abs(d - 8.0) < 1e-6)]                             # radius raised to 8 m
    assert ref.complete_time_s - entry == pytest.approx(50.0, abs=0.011)
    end = ref.sample(ref.complete_time_s + 30.0)                             # rests on the circle
    assert math.hypot(end.x_m - 60.0, end.y_m) == pytest.approx(8.0, abs=1e-6) and end.vx_mps == 0.0
    assert_smooth_and_bounded(ref, ref.complete_time_s + 10.0, 3.0)


def test_loiter_time_keeps_its_time_when_a_stop_follows_closely():
    # braking for the stop at (0, 90) would have to begin before the 15 s are over: one more turn
    items = [nav(0, 0, 60, cmd=mi.NAV_LOITER_TIME, param1=15.0, param3=-25.0), nav(1, 0, 90, param1=5.0)]
    ref = build(items, speed_mps=9.0, min_turn_radius_m=10.0)
    ts, s = samples(ref, 0.0, ref.steps[0].done_time_s, 0.001)
    entry = ts[np.argmax(np.abs(np.hypot(s[:, 0], s[:, 1] - 60.0) - 25.0) < 1e-6)]
    assert ref.steps[0].done_time_s - entry == pytest.approx(15.0, abs=0.002)
    assert_smooth_and_bounded(ref, ref.complete_time_s, 9.0)


def test_loiter_to_loiter_and_exits_to_inside_points():
    for items in ([nav(0, 0, 100, cmd=mi.NAV_LOITER_TURNS, param1=1, param3=20.0),
                   nav(1, 100, 100, cmd=mi.NAV_LOITER_TURNS, param1=1, param3=-40.0)],
                  [nav(0, 0, 100, cmd=mi.NAV_LOITER_TURNS, param1=1, param3=30.0),
                   nav(1, 20, 100, cmd=mi.NAV_LOITER_TURNS, param1=1, param3=-30.0)],   # overlapping
                  [nav(0, 0, 100, cmd=mi.NAV_LOITER_TURNS, param1=1.5, param3=50.0), nav(1, 0, 100),
                   nav(2, 100, 100)]):
        ref = build(items)
        assert_smooth_and_bounded(ref, ref.complete_time_s + 5.0, 3.0)
        last = items[-1]
        if last.command == mi.NAV_WAYPOINT:
            r = ref.sample(ref.complete_time_s)
            assert (r.x_m, r.y_m) == pytest.approx(xy(last), abs=1e-6)


def test_return_to_launch_goes_home_and_ends_the_mission():
    items = [nav(0, 120, 40), do(1, mi.NAV_RETURN_TO_LAUNCH), nav(2, 500, 500)]
    ref = build(items)
    assert [st.seq for st in ref.steps] == [0, 1]                 # nothing after RTL
    for t in (ref.complete_time_s, ref.complete_time_s + 100.0):
        r = ref.sample(t)
        assert (r.x_m, r.y_m, r.vx_mps, r.vy_mps) == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-6)
    assert ref.item_at(ref.complete_time_s + 1.0) == 1 and ref.done(ref.complete_time_s)
    loiter_rtl = build([nav(0, 0, 0, cmd=mi.NAV_LOITER_TIME, param1=10.0, param3=30.0), do(1, 20)])
    r = loiter_rtl.sample(loiter_rtl.complete_time_s)
    assert (r.x_m, r.y_m) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert_smooth_and_bounded(loiter_rtl, loiter_rtl.complete_time_s + 5.0, 3.0)


def test_do_jump_execution_order():
    items = [nav(0, 50, 0), nav(1, 50, 50), do(2, mi.DO_JUMP, 0, 2), nav(3, 0, 50)]
    assert execution_order(items) == [0, 1, 2] * 3 + [3]           # repeat 2: the body runs 3 times
    nested = [nav(0, 10, 0), nav(1, 20, 0), do(2, mi.DO_JUMP, 1, 1), nav(3, 30, 0), do(4, mi.DO_JUMP, 0, 1)]
    # counters are never reset: the inner loop repeats on the first outer pass only
    assert execution_order(nested) == [0, 1, 2, 1, 2, 3, 4, 0, 1, 2, 3, 4]
    assert execution_order([nav(0, 0, 0), do(1, mi.NAV_RETURN_TO_LAUNCH), nav(2, 1, 1)]) == [0, 1]
    with pytest.raises(mi.JumpExpansionError):
        execution_order([nav(0, 10, 0), do(1, mi.DO_JUMP, 0, 1000)], max_steps=100)
    ref = build(items)
    assert [st.seq for st in ref.steps] == [0, 1, 2] * 3 + [3]
    assert [ref.item_at(st.done_time_s - 0.5) for st in ref.steps if st.command == mi.NAV_WAYPOINT] == \
        [0, 1, 0, 1, 0, 1, 3]
    assert_smooth_and_bounded(ref, ref.complete_time_s + 5.0, 3.0)


def test_start_time_offset_and_start_from_rest():
    items = [nav(0, 100, 0), nav(1, 100, 100)]
    a = build(items)
    b = build(items, start_time_s=1000.0)
    for t in (0.0, 17.0, 60.0):
        ra, rb = a.sample(t), b.sample(1000.0 + t)
        assert (ra.x_m, ra.y_m, ra.vx_mps) == pytest.approx((rb.x_m, rb.y_m, rb.vx_mps), abs=1e-9)
    assert b.complete_time_s == pytest.approx(a.complete_time_s + 1000.0)
    rest = build(items, start_speed_mps=0.0)
    assert rest.sample(0.0).vx_mps == 0.0 and rest.sample(2.0).vx_mps == pytest.approx(1.0)
    assert_smooth_and_bounded(rest, rest.complete_time_s + 1.0, 3.0)


def test_empty_and_do_only_missions_hold_the_start():
    empty = build([], start_xy_m=(5.0, -3.0))
    r = empty.sample(10.0)
    assert (r.x_m, r.y_m, r.vx_mps) == (5.0, -3.0, 0.0) and empty.item_at(0.0) is None
    assert empty.complete_time_s == 0.0
    only_do = build([do(0, mi.DO_CHANGE_SPEED, 1.0, 2.0)])
    assert only_do.item_at(5.0) == 0 and only_do.complete_time_s == 0.0


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="min_turn_radius_m"):
        MissionReference([], HOME, speed_mps=1.0, min_turn_radius_m=0.0)
    with pytest.raises(ValueError, match="speed_mps"):
        MissionReference([], HOME, speed_mps=math.nan, min_turn_radius_m=1.0)
