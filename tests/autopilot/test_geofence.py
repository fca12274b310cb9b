"""The geofence in the vehicle (autopilot/geofence.py): breach -> the FENCE_ACTION once per breach
(HOLD, RTL to the nearest rally point), a mission whose planned reference leaves the fence
refused naming the item, SYS_STATUS bits. Real MAVLink 2 wire round trips to VehicleModes."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.geofence import FenceSettings, Geofence, fence_response
from autopilot.gcs import fence_items as fi
from autopilot.mavlink import mission_items as mi
from autopilot.mavlink.enums import ROVER_MODES, mavlink
from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.mission_protocol import MissionService
from autopilot.gcs.pilot import Pilot
from autopilot.gcs.telemetry import Telemetry, VehicleState
from autopilot.gcs.vehicle import MavResult as R
from autopilot.gcs.vehicle import VehicleContext, VehicleModes
from autopilot.guidance.trajectory import StraightLine
from autopilot.modes import mode as find_mode
from core.geodesy import Home, geodetic_from_ned
from mavlink_wire import VEHICLE, Wire

HOME = Home(59.9, 10.7, 0.0)
FENCE, RALLY = mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY
ON = FenceSettings(enable=True)


def ll(n, e):
    lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
    return lat, lon


def square(half_m=100.0):
    corners = [(-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m)]
    return [MissionItem(i, 6, fi.POLYGON_INCLUSION, param1=4.0, x=ll(n, e)[0], y=ll(n, e)[1], mission_type=FENCE)
            for i, (n, e) in enumerate(corners)]


def rally(*points):
    return [MissionItem(i, 6, fi.RALLY_POINT, x=ll(n, e)[0], y=ll(n, e)[1], mission_type=RALLY)
            for i, (n, e) in enumerate(points)]


def waypoint(seq, n, e, cmd=mi.NAV_WAYPOINT, **kw):
    lat, lon = ll(n, e)
    return MissionItem(seq, 6, cmd, x=lat, y=lon, **kw)


def geofence(settings=ON, fence=None, points=()):
    svc = MissionService(mavlink2.MAVLink(None, 1, 1))
    svc.install(square() if fence is None else fence, FENCE)
    svc.install(rally(*points), RALLY)
    g = Geofence(HOME, settings)
    g.sync(svc)
    return g


# --- the geofence -------------------------------------------------------------------------------


def test_breach_only_when_enabled_and_outside():
    g = geofence()
    assert g.active and [len(z.vertices) for z in g.fence.zones] == [4]
    assert g.breach(99.0, 0.0) is None and g.breach(math.nan, math.nan) is None
    why = g.breach(0.0, 103.0)
    assert why.startswith("fence breach: 3.0 m outside the inclusion polygon of fence item 0")
    off = geofence(FenceSettings(enable=False))
    assert not off.active and off.breach(0.0, 500.0) is None
    assert geofence(fence=[]).breach(0.0, 500.0) is None        # enabled, but no fence


def test_sync_follows_the_plans_and_reports_changes():
    svc = MissionService(mavlink2.MAVLink(None, 1, 1))
    g = Geofence(HOME, ON)
    assert g.sync(svc) == [] and not g.active
    svc.install(square(), FENCE)
    assert g.sync(svc) == ["fence of 4 items accepted (1 zones)"] and g.active
    svc.install(rally((10.0, 0.0), (0.0, 20.0)), RALLY)
    assert g.sync(svc) == ["2 rally points accepted"] and g.sync(svc) == []
    assert g.rally_xy == (pytest.approx((10.0, 0.0), abs=1e-6), pytest.approx((0.0, 20.0), abs=1e-6))


def test_rtl_target_with_rally_incl_home():
    """ArduPilot's calc_best_rally_or_home_location: with RALLY_INCL_HOME the rally point only
    when strictly nearer than home (a tie: home); without rally points RTL goes home; home is
    wherever the vehicle has it (DO_SET_HOME moves it)."""
    from autopilot.geofence import RallySettings
    from autopilot.modes.rtl import rtl_target

    rally_xy, home = ((10.0, 0.0),), (0.0, 0.0)
    assert rtl_target((5.0, 0.0), (), home, True) == home
    assert rtl_target((5.0, 0.0), rally_xy, home, True) == home                 # a tie: home
    assert rtl_target((5.1, 0.0), rally_xy, home, True) == (10.0, 0.0)
    assert rtl_target((1.0, 0.0), rally_xy, home, False) == (10.0, 0.0)        # RALLY_INCL_HOME 0
    assert rtl_target((1.0, 0.0), rally_xy, (30.0, 0.0), True) == (10.0, 0.0)  # a home moved away
    assert RallySettings().include_home is True                                  # Rover's default
    with pytest.raises(ValueError, match="include_home"):
        RallySettings(include_home=2)


def test_sys_status_geofence_bits():
    bit = mavlink.MAV_SYS_STATUS_GEOFENCE
    assert geofence().sys_status_bits(False) == (bit, bit, bit)
    assert geofence().sys_status_bits(True) == (bit, bit, 0)
    assert geofence(FenceSettings(enable=False)).sys_status_bits(True) == (bit, 0, bit)
    assert Geofence(HOME, ON).sys_status_bits(False) == (0, 0, 0)
    tel = Telemetry(mavlink2.MAVLink(None, 1, 1), HOME)
    msg = tel.build("SYS_STATUS", 0.0, VehicleState(failsafe=False, geofence_bits=(bit, bit, 0)))
    assert msg.onboard_control_sensors_present & bit and msg.onboard_control_sensors_enabled & bit
    assert not msg.onboard_control_sensors_health & bit
    plain = tel.build("SYS_STATUS", 0.0, VehicleState(failsafe=False))
    assert not plain.onboard_control_sensors_present & bit


# --- a mission that leaves the fence ---------------------------------------------------------------


def pilot(mission):
    p = Pilot(StraightLine(0.0, 0.0, 0.0, 0.0), HOME, speed_mps=2.0, turn_radius_m=10.0, accel_mps2=0.5)
    p.set_mission(mission)
    return p


def test_a_mission_leg_that_leaves_the_fence_is_named():
    g = geofence()
    inside = [waypoint(0, 50.0, 0.0), waypoint(1, 50.0, 50.0), waypoint(2, 0.0, 0.0)]
    assert g.mission_refusal(pilot(inside).plan_mission((0.0, 0.0))) is None
    out = inside[:2] + [waypoint(2, 120.0, 50.0), waypoint(3, 0.0, 0.0)]
    why = g.mission_refusal(pilot(out).plan_mission((0.0, 0.0)))
    # the leg to item 2 crosses the northern edge at N 100: within the 2 m margin from N 98 on
    assert why.startswith("mission item 2 (NAV_WAYPOINT): its leg passes ") and "(FENCE_MARGIN 2 m) at N 98.0" in why
    tight = geofence(FenceSettings(enable=True, margin_m=0.0))
    why = tight.mission_refusal(pilot(out).plan_mission((0.0, 0.0)))
    assert why.startswith("mission item 2 (NAV_WAYPOINT): its leg leaves the fence (0.")
    # started from item 3 (MISSION_START 3), the path home stays inside
    assert g.mission_refusal(pilot(out).plan_mission((0.0, 0.0), 3)) is None


def test_the_planned_path_is_sampled_not_just_the_waypoints():
    """Every waypoint inside, but the loiter circle (radius 20 m round a point 90 m north)
    crosses the northern edge: refused, naming the loiter."""
    g = geofence()
    mission = [waypoint(0, 50.0, 0.0), waypoint(1, 90.0, 0.0, mi.NAV_LOITER_TURNS, param1=1.0, param3=20.0),
               waypoint(2, 0.0, 0.0)]
    ref = pilot(mission).plan_mission((0.0, 0.0))
    assert all(g.fence.contains(*ll_to_ned(it)) for it in mission)
    why = g.mission_refusal(ref)
    assert why is not None and why.startswith("mission item 1 (NAV_LOITER_TURNS)")
    # a 5 m loiter radius (10 m: the turn radius) round a point 70 m north stays inside: accepted
    small = [mission[0], waypoint(1, 70.0, 0.0, mi.NAV_LOITER_TURNS, param1=1.0, param3=5.0), mission[2]]
    assert g.mission_refusal(pilot(small).plan_mission((0.0, 0.0))) is None


def ll_to_ned(item):
    from core.geodesy import ned_from_geodetic
    n, e, _ = ned_from_geodetic(item.x, item.y, 0.0, HOME)
    return n, e


# --- the vehicle: refusals and the failsafe action ---------------------------------------------------


class FenceWire(Wire):
    def __init__(self, **kw):
        super().__init__()
        self.vm = VehicleModes(self.vehicle_mav, home=HOME, **kw)

    def command(self, cmd, *params, ctx):
        p = list(params) + [0.0] * (7 - len(params))
        out = self.to_gcs(self.vm.handle(self.to_vehicle(self.gcs_mav.command_long_encode(*VEHICLE, cmd, 0, *p)),
                                         self.now, ctx))
        acks = [m for m in out if m.get_type() == "COMMAND_ACK"]
        return acks[0], "".join(m.text for m in out if m.get_type() == "STATUSTEXT")

    def poll(self, now, ctx):
        self.now = now
        return "".join(m.text for m in self.to_gcs(self.vm.poll(now, ctx)) if m.get_type() == "STATUSTEXT")


def ctx(**kw):
    base = dict(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=10.0, y_m=-5.0, psi_rad=0.0,
                mission_count=4)
    return VehicleContext(**{**base, **kw})


def test_mission_start_and_auto_are_denied_naming_the_item():
    g = geofence()
    p = pilot([waypoint(0, 50.0, 0.0), waypoint(1, 50.0, 150.0), waypoint(2, 0.0, 0.0)])
    seen = []

    def refusal(seq):
        seen.append(seq)
        return g.mission_refusal(p.plan_mission((10.0, -5.0), seq))

    c = ctx(mission_refusal=refusal, mission_count=3)
    w = FenceWire()
    ack, text = w.command(mavlink.MAV_CMD_MISSION_START, 0.0, ctx=c)
    assert (ack.command, ack.result) == (mavlink.MAV_CMD_MISSION_START, R.DENIED)
    assert text.startswith("Mission start: mission item 1 (NAV_WAYPOINT): its leg passes") and w.vm.mode == "HOLD"
    assert seen == [0]
    ack, text = w.command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(ROVER_MODES["AUTO"]), ctx=c)
    assert ack.result == R.DENIED and text.startswith("Mode AUTO: mission item 1 (NAV_WAYPOINT)")
    assert seen[-1] is None                                   # a mode change: from the current item
    # from item 2 (the way home) the mission stays inside: started
    ack, text = w.command(mavlink.MAV_CMD_MISSION_START, 2.0, ctx=c)
    assert ack.result == R.ACCEPTED and w.vm.mode == "AUTO" and w.vm.take_mission_start() == 2 and seen[-1] == 2
    # no check (fence off): AUTO as before
    w2 = FenceWire()
    assert w2.command(mavlink.MAV_CMD_MISSION_START, 0.0, ctx=ctx(mission_count=3))[0].result == R.ACCEPTED


def _armed_in(mode, **kw):
    w = FenceWire(**kw)
    assert w.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, ctx=ctx())[0].result == R.ACCEPTED
    assert w.command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(ROVER_MODES[mode]), ctx=ctx())[0].result == R.ACCEPTED
    return w


def test_breach_holds_once_per_breach():
    w = _armed_in("GUIDED", fence_action="HOLD")
    breach = "fence breach: 3.0 m outside the inclusion polygon of fence item 0"
    text = w.poll(1.0, ctx(fence_breach=breach, x_m=103.0, y_m=0.0))
    assert text == f"Fence: {breach}: HOLD" and w.vm.mode == "HOLD" and w.vm.hold_xy == (103.0, 0.0)
    assert w.poll(1.1, ctx(fence_breach=breach, x_m=104.0)) == ""        # once per breach
    w.command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(ROVER_MODES["GUIDED"]), ctx=ctx())
    assert w.poll(1.5, ctx(fence_breach=breach)) == "" and w.vm.mode == "GUIDED"   # still the same breach
    assert w.poll(4.0, ctx()) == "Fence: back inside after 3.0 s"
    assert w.poll(5.0, ctx(fence_breach=breach)).endswith(": HOLD") and w.vm.mode == "HOLD"   # a new breach
    counts = w.vm.failsafe_counts.summary(6.0)["fence_breach"]
    assert counts["entries"] == 2 and counts["total_s"] == pytest.approx(3.0 + 1.0)


def test_breach_rtl_goes_to_the_nearest_rally_point():
    w = _armed_in("AUTO", fence_action="RTL")
    rally_xy = ((50.0, 0.0), (-20.0, 5.0), (200.0, 200.0))
    # from (10, -5): 40.3 m to the first, 31.6 m to the second
    text = w.poll(2.0, ctx(fence_breach="fence breach: x", rally_xy=rally_xy))
    assert text == "Fence: fence breach: x: RTL" and w.vm.mode == "RTL" and w.vm.rtl_goal == (-20.0, 5.0)
    # the pilot flies there: the reference ends at the rally point
    p = pilot([])
    d = p.decide(2.0, (10.0, -5.0), "RTL", True, rtl_xy=w.vm.rtl_goal)
    assert d.kind == "track"
    end = p.reference.sample(1000.0)
    assert (end.x_m, end.y_m) == pytest.approx((-20.0, 5.0))
    # without rally points RTL goes home
    w2 = _armed_in("AUTO", fence_action="RTL")
    w2.poll(2.0, ctx(fence_breach="fence breach: x"))
    assert w2.vm.mode == "RTL" and w2.vm.rtl_goal == (0.0, 0.0)


def test_fence_responses():
    hold, rtl = find_mode("HOLD"), find_mode("RTL")
    assert fence_response("RTL", False, hold, "b")[2] is None                       # disarmed: report
    assert fence_response("report", True, hold, "b")[0] == "Fence: b: report only"
    assert fence_response("RTL", True, rtl, "b") [2] is None                        # already there
    assert fence_response("HOLD", True, rtl, "b")[2] == "HOLD"
    with pytest.raises(ValueError, match="fence_action"):
        VehicleModes(mavlink2.MAVLink(None, 1, 1), fence_action="land")
