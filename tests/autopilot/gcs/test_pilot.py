"""What the boat tracks in each mode (autopilot/gcs/pilot.py)."""

import math

import pytest

from autopilot.mavlink.mission_items import MissionItem
from autopilot.gcs.pilot import Pilot
from autopilot.guidance.trajectory import paper_circle
from core.geodesy import Home, geodetic_from_ned

HOME = Home(63.4305, 10.3951, 0.0)


def pilot():
    return Pilot(paper_circle(), HOME, speed_mps=2.0, turn_radius_m=5.0, manual_thrust_N=100.0, manual_yaw_Nm=40.0)


def test_disarmed_is_idle_and_manual_scales_the_sticks():
    p = pilot()
    assert p.decide(0.0, (0, 0), "AUTO", False).kind == "idle"
    d = p.decide(0.0, (0, 0), "MANUAL", True, manual=(0.5, -0.25))
    assert (d.kind, d.tau_u_N, d.tau_r_Nm) == ("manual", 50.0, -10.0)


def test_auto_without_mission_runs_the_scenario_trajectory_from_first_entry():
    p = pilot()
    r = p.decide(10.0, (0, 0), "AUTO", True).reference
    assert (r.x_m, r.y_m) == pytest.approx((0.0, 300.0), abs=1e-9)         # paper circle at t = 0
    r = p.decide(20.0, (0, 0), "AUTO", True).reference
    assert (r.x_m, r.y_m) == pytest.approx((300 * math.sin(0.3), 300 * math.cos(0.3)))


def test_hold_guided_rtl_references():
    p = pilot()
    d = p.decide(0.0, (3.0, 4.0), "HOLD", True, hold_xy=(1.0, 2.0))
    # HOLD: the hold point, at rest but for the mooring's pointing speed (docs/station_keeping.md)
    assert (d.reference.x_m, d.reference.y_m) == (1.0, 2.0)
    assert math.hypot(d.reference.vx_mps, d.reference.vy_mps) <= 0.01 + 1e-12
    d0 = p.decide(0.0, (0.0, 0.0), "GUIDED", True, guided_xy=(10.0, 0.0))
    # from the boat's speed (at rest here) at the pilot's acceleration towards 2 m/s, braking
    # to rest at the goal: no step in the reference velocity at either end
    assert math.hypot(d0.reference.vx_mps, d0.reference.vy_mps) == pytest.approx(0.0)
    assert d0.reference.ax_mps2 == pytest.approx(p.accel_mps2) and d0.reversal_interval_s == 0.0
    cruise = p.decide(4.0, (0.0, 0.0), "GUIDED", True, guided_xy=(10.0, 0.0)).reference
    assert math.hypot(cruise.vx_mps, cruise.vy_mps) == pytest.approx(2.0)
    braking = p.decide(8.5, (0.0, 0.0), "GUIDED", True, guided_xy=(10.0, 0.0)).reference
    assert 0.0 < braking.vx_mps < 2.0 and braking.ax_mps2 == pytest.approx(-p.accel_mps2)
    # at the goal (the path at rest, the boat within the acceptance radius): station keeping
    # there as HOLD does, the bow's first guess of upstream the heading on arrival (east)
    d1 = p.decide(100.0, (9.0, 0.0), "GUIDED", True, guided_xy=(10.0, 0.0), psi_rad=math.pi / 2)
    assert (d1.reference.x_m, d1.reference.y_m) == (10.0, 0.0) and d1.reversal_interval_s == 1.0
    assert math.hypot(d1.reference.vx_mps, d1.reference.vy_mps) == pytest.approx(0.01)
    assert p.mooring is not None and p.mooring.hold_xy == (10.0, 0.0)
    # a new target leaves the mooring for the path to it
    d2 = p.decide(101.0, (9.0, 0.0), "GUIDED", True, guided_xy=(30.0, 0.0))
    assert p.mooring is None and d2.reference.vx_mps == pytest.approx(0.0) and d2.reversal_interval_s == 0.0
    assert d2.reference.ax_mps2 == pytest.approx(p.accel_mps2)          # from rest, the boat's speed
    # not there yet (3 m off when the path is at rest): still tracking the path's end point
    d3 = p.decide(200.0, (27.0, 0.0), "GUIDED", True, guided_xy=(30.0, 0.0))
    assert p.mooring is None and (d3.reference.x_m, d3.reference.vx_mps) == (30.0, 0.0)
    d = p.decide(200.0, (10.0, 0.0), "RTL", True)
    assert d.reference.ax_mps2 == pytest.approx(-p.accel_mps2)                # heading home, from rest


def test_mission_complete_once():
    p = pilot()
    lat, lon, _ = geodetic_from_ned(10.0, 0.0, 0.0, HOME)
    p.set_mission([MissionItem(seq=0, frame=6, command=16, current=0, autocontinue=1, param1=0, param2=1.0,
                               param3=0, param4=0, x=lat, y=lon, z=0.0)])
    p.decide(0.0, (0.0, 0.0), "AUTO", True)
    assert p.current_item(0.0) == 0
    for k in range(1, 400):
        p.decide(0.1 * k, (0.0, 0.0), "AUTO", True)
    events = p.drain_events()
    assert [text for _, text in events] == ["Mission Complete"] and p.mission_complete
    assert p.take_mode_request() == ("HOLD", "mission complete") and p.take_mode_request() is None
    assert 0.0 < events[0][0] < 39.9                                          # ~10 m at 2 m/s


def test_mission_restarted_at_an_item_goes_there_first():
    """set current / mission start: the mission is re-planned from the boat, from that item."""
    p = pilot()
    items = []
    for seq, (n, e) in enumerate(((10.0, 0.0), (10.0, 10.0), (0.0, 10.0))):
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
        items.append(MissionItem(seq=seq, frame=6, command=16, param2=1.0, x=lat, y=lon))
    p.set_mission(items, start_seq=2)
    d = p.decide(0.0, (0.0, 0.0), "AUTO", True)
    assert p.current_item(0.0) == 2
    assert d.reference.vx_mps == pytest.approx(0.0, abs=1e-9) and d.reference.vy_mps >= 0.0   # due east, to (0, 10)
    for k in range(1, 400):
        p.decide(0.1 * k, (0.0, 0.0), "AUTO", True)
    assert [text for _, text in p.drain_events()] == ["Mission Complete"]
