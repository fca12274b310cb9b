"""HOLD as station keeping an underactuated boat can do (issue 10 item 1d): the virtual
mooring (autopilot/guidance/station_keeping.py), the reversal guard, and the closed loop in
process through the pilot's HOLD on the Otter hull in a steady 0.5 m/s current."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.allocation import TwinThrusterAllocator
from autopilot.gcs.pilot import Pilot
from autopilot.guidance.station_keeping import MooringParams, VirtualMooring
from autopilot.reversal_guard import ReversalGuard
from core.interface import Measurement
from core.metrics import station_keeping_figures, thrust_reversals
from core.thrusters import generalised_forces
from sitl.dynamics import Hull
from sitl.environment import Sum
from sitl.environment.current import GaussMarkovCurrent
from sitl.environment.wind import Wind
from tools.compose import load_composed
from tools.truth import weathervane_rad

DT = 0.02


def test_the_reference_is_the_hold_point_with_the_bow_pointed_at_the_anchor():
    m = VirtualMooring((10.0, 20.0), 0.0)                  # first guess: the flow comes from ahead
    assert m.anchor_xy == pytest.approx((13.0, 20.0))
    ref = m.step(DT, 10.0, 20.0, 0.0)
    assert (ref.x_m, ref.y_m) == (10.0, 20.0)
    assert math.atan2(ref.vy_mps, ref.vx_mps) == pytest.approx(0.0)
    assert math.hypot(ref.vx_mps, ref.vy_mps) == pytest.approx(MooringParams().hint_mps)
    # pushed 1 m to starboard (east) of the rope: the bow points back at the anchor ...
    ref = m.step(DT, 10.0, 21.0, 0.0)
    assert math.atan2(ref.vy_mps, ref.vx_mps) == pytest.approx(math.atan2(-1.0, 3.0), abs=1e-3)
    # ... and the rope turns away from that side (the flow comes from the west of north)
    for _ in range(500):
        m.step(DT, 10.0, 21.0, 0.0)
    assert math.atan2(m.upstream[1], m.upstream[0]) < -0.1


def test_a_fixed_heading_points_the_rope_and_rides_on_the_reference():
    m = VirtualMooring((0.0, 0.0), 0.0)
    ref = m.step(DT, 0.0, 1.0, 0.0, heading_rad=math.pi / 2)          # the ground station's east
    assert m.upstream == pytest.approx((0.0, 1.0)) and ref.psi_rad == math.pi / 2
    for _ in range(100):                                              # no anchor law, no turn
        m.step(DT, 0.0, 1.0, 0.0, speed_mps=0.0, surge_N=-50.0, heading_rad=math.pi / 2)
    assert m.upstream == pytest.approx((0.0, 1.0)) and m.flips == 0
    assert math.isnan(m.step(DT, 0.0, 0.0, 0.0).psi_rad)              # weathervane: no heading
    p = Pilot(None, None, speed_mps=1.0, turn_radius_m=5.0, hold_heading_deg=270.0)
    from autopilot.modes import ModeInputs
    assert p.station_heading(ModeInputs((0.0, 0.0))) == pytest.approx(-math.pi / 2)
    assert p.station_heading(ModeInputs((0.0, 0.0), station_heading_rad=0.25)) == 0.25   # CONDITION_YAW first
    p.hold_heading_deg = -1.0
    assert math.isnan(p.station_heading(ModeInputs((0.0, 0.0))))


def test_a_steady_astern_force_turns_the_rope_round_once_held_and_not_while_braking():
    p = MooringParams()
    m = VirtualMooring((0.0, 0.0), 0.0, p)
    for _ in range(int(5.0 / DT)):                           # braking from speed: not the flow
        m.step(DT, 0.0, 0.0, 0.0, speed_mps=1.0, surge_N=-50.0)
    assert m.flips == 0
    steps = 0
    while m.flips == 0:                                     # holding at rest with thrust astern
        m.step(DT, 0.0, 0.0, 0.0, speed_mps=0.0, surge_N=-50.0)
        steps += 1
    # the mean force passes -flip_N after ~0.1 s, then is held flip_hold_s
    assert p.flip_hold_s <= steps * DT <= p.flip_hold_s + 0.5
    assert m.upstream == pytest.approx((-1.0, 0.0))
    for _ in range(int((p.flip_lockout_s - 1.0) / DT)):     # no second turn within the lockout
        m.step(DT, 0.0, 0.0, math.pi, speed_mps=0.0, surge_N=-50.0)
    assert m.flips == 1


def test_a_large_turn_keeps_its_side_through_dead_astern():
    m = VirtualMooring((0.0, 0.0), 0.0)
    m.upstream = (-1.0, 0.0)                                # anchor dead astern
    first = m.step(DT, 0.0, 0.0, 0.0)
    side = m.turn_side
    assert side != 0
    # the bow is asked 90 degrees to that side, also once past dead astern
    assert math.atan2(first.vy_mps, first.vx_mps) == pytest.approx(side * math.pi / 2)
    ref = m.step(DT, 0.0, 0.0, -side * 0.1)                 # the error wrapped to the other sign
    assert m.turn_side == side
    assert math.atan2(ref.vy_mps, ref.vx_mps) == pytest.approx(-side * 0.1 + side * math.pi / 2)
    m.step(DT, 0.0, 0.0, side * 2.0)                        # within 90 degrees: released
    assert m.turn_side == 0


def test_the_reversal_guard_lets_a_thruster_reverse_at_most_once_per_interval():
    g = ReversalGuard(2)
    seq = [(3000, 3000), (-3000, 3000), (3000, -3000), (3000, -3000), (-3000, 0)]
    out = [g.apply(c, 0.1 * k, 1.0) for k, c in enumerate(seq)]
    assert out == [(3000, 3000), (-3000, 3000), (0, -3000), (0, -3000), (-3000, 0)]
    assert g.held == 2
    assert g.apply((4000, 2000), 1.2, 1.0) == (4000, 2000)  # 1.1 s after its reversal: allowed
    # the deadband: within 15 % of full scale is 0, and does not count as a sign
    assert g.apply((-1228, 1228), 1.3, 1.0) == (0, 0)
    assert ReversalGuard(1).apply((-1228,), 0.0, 0.0) == (-1228,)
    # interval 0: commands pass unchanged (the other modes)
    assert ReversalGuard(1).apply((-5,), 0.0) == (-5,) and thrust_reversals([0, 1, 2], [[1], [0], [-1]]) == (1, math.inf)


# -- the closed loop: the pilot's HOLD, the scenario's controller, allocation, the Otter --------

def hold_run(flow_rel_deg: float, controller: str | None = None, t_final_s: float = 120.0,
             current_mps: float = 0.5, mode: str = "HOLD", start_xy: tuple[float, float] = (0.0, 0.0),
             start_psi_rad: float = 0.0,
             wind_mps: float = 0.0, wind_from_rad: float = math.pi / 4, upstream_rad: float | None = None,
             heading_rad: float = math.nan):
    """``mode`` (HOLD, or RTL home to the origin) entered at rest at ``start_xy`` heading
    north, a steady current (0.5 m/s) flowing ``flow_rel_deg`` clockwise of the bow; the
    thrust the hull gets is the commands' steady thrust (the ESC lag and navigation sampling
    are the processes' test). The figures are those of the station keeping at the origin:
    from the step it began (HOLD: the first), position and heading from 60 s after it."""
    both = load_composed("otter_hold_current")
    ap, sim = both.autopilot, both.sitl
    ctrl = ap.make_controller(controller)
    flow_to = math.radians(flow_rel_deg)
    env = GaussMarkovCurrent(mean_speed_mps=current_mps, mean_direction_rad=flow_to)
    if wind_mps > 0.0:
        env = Sum([env, Wind(wind_mps, wind_from_rad)])
    hull = Hull(sim.view.vessel, env)
    specs = ap.view.thrusters
    alloc, guard = TwinThrusterAllocator(specs), ReversalGuard(len(specs))
    pilot = Pilot(ap.make_trajectory(), ap.view.home, speed_mps=1.0, turn_radius_m=5.0)
    x, tu, tr, surge = [start_xy[0], start_xy[1], start_psi_rad, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0
    t_s, states, cmds, moored_at = [], [], [], None
    for k in range(int(round(t_final_s / DT)) + 1):
        t = k * DT
        loads = hull.loads(t, x)
        v_dot = hull.rates(x, loads, tu, tr)[4]
        d = pilot.decide(t, (x[0], x[1]), mode, True, hold_xy=(0.0, 0.0), rtl_xy=(0.0, 0.0), psi_rad=x[2],
                         speed_mps=math.hypot(x[3], x[4]), surge_N=surge, station_heading_rad=heading_rad)
        if moored_at is None and pilot.mooring is not None:
            moored_at = t
        out = ctrl.step(Measurement(*x, v_dot), d.reference)
        a = alloc.allocate(out.tau_u_N, out.tau_r_Nm)
        surge = a.achieved_tau_u_N
        raw = guard.apply(a.raw, t, d.reversal_interval_s)
        t_s.append(t), states.append(x), cmds.append(raw)
        tu, tr = generalised_forces([s.steady_thrust_from_raw(c) for s, c in zip(specs, raw)], specs)
        x = hull.step(t, x, tu, tr, DT, 1, loads)
    assert moored_at is not None, f"{mode} never began keeping station"
    t_arr, st, cm = np.array(t_s), np.array(states), np.array(cmds)
    sel = t_arr >= moored_at
    f = station_keeping_figures(t_arr[sel], st[sel, 0], st[sel, 1], st[sel, 2], cm[sel], (0.0, 0.0),
                                flow_to + math.pi if upstream_rad is None else upstream_rad, moored_at + 60.0)
    return {**f, "moored_at_s": moored_at}


@pytest.mark.parametrize("flow_rel_deg", [0, 90, 180, 270])
def test_hold_in_a_steady_current_weathervanes_and_stays(flow_rel_deg):
    """Issue 10 item 1d with los_pid (the Otter scenarios' controller), in process."""
    f = hold_run(flow_rel_deg)
    print(f"flow {flow_rel_deg} deg rel. bow: {f}")
    assert f["max_distance_m"] <= 2.0
    assert f["max_heading_error_deg"] <= 20.0
    assert f["shortest_reversal_interval_s"] >= 1.0


def test_a_hold_without_a_point_holds_where_the_boat_was_at_its_first_step():
    p = Pilot(None, None, speed_mps=1.0, turn_radius_m=5.0)
    first = p.decide(0.0, (5.0, 6.0), "HOLD", True, psi_rad=0.3)
    later = p.decide(0.02, (5.5, 6.5), "HOLD", True, psi_rad=0.3)
    assert (first.reference.x_m, first.reference.y_m) == (later.reference.x_m, later.reference.y_m) == (5.0, 6.0)
    assert first.reversal_interval_s == 1.0


def test_hold_in_calm_water_stays_without_reversing_a_thruster():
    """No current: the heading is free; the deadband keeps the propellers from flickering."""
    f = hold_run(0, current_mps=0.0, t_final_s=60.0)
    assert f["max_distance_m"] <= 0.1 and f["thrust_reversals"] == 0


@pytest.mark.parametrize("flow_rel_deg", [0, 90, 180])
def test_rtl_keeps_station_at_home_as_hold_does(flow_rel_deg):
    """RTL (and GUIDED: the same ``GoToMode``) ends in the mooring, not on a point at rest
    that the boat hunts round in a current: 40 m out, home in a 0.5 m/s current flowing
    towards the bow at entry (0: head on all the way home), across the path (90) or along
    it (180: the boat arrives bow downstream and turns first)."""
    f = hold_run(flow_rel_deg, t_final_s=170.0, mode="RTL", start_xy=(40.0, 0.0))
    print(f"RTL, flow {flow_rel_deg} deg rel. the bow at entry: {f}")
    assert f["moored_at_s"] < 100.0
    assert f["max_distance_m"] <= 2.0
    assert f["max_heading_error_deg"] <= 20.0
    assert f["shortest_reversal_interval_s"] >= 1.0


# -- asmc_extended at rest: its own heading channel (issue 18 item 1) ---------------------------

@pytest.mark.parametrize("current_mps, flow_rel_deg", [(0.75, 0), (0.25, 90), (0.5, 180)])
def test_asmc_extended_weathervanes_into_current_and_wind(current_mps, flow_rel_deg):
    """In process (the processes' version: tests/system/test_hold_weathervane.py): the bow into
    the resultant of current and a 6 m/s wind from the north-east, as the controller's own
    observer sees it. Measured: 0.18 m / 1.5 deg (0.75 m/s from astern, which turns first),
    0.38 m / 2.9 deg (0.25 abeam), 0.05 m / 0.1 deg (0.5 head on); bound 1 m and 10 deg."""
    flow_to = math.radians(flow_rel_deg)
    env = Sum([GaussMarkovCurrent(mean_speed_mps=current_mps, mean_direction_rad=flow_to),
               Wind(6.0, math.pi / 4)])
    vane = weathervane_rad(load_composed("otter_hold_current").sitl.view.vessel, env)
    f = hold_run(flow_rel_deg, "asmc_extended", current_mps=current_mps, wind_mps=6.0, upstream_rad=vane)
    print(f"asmc_extended, {current_mps} m/s {flow_rel_deg} deg: {f}")
    assert f["max_distance_m"] <= 1.0
    assert f["max_heading_error_deg"] <= 10.0
    assert f["shortest_reversal_interval_s"] >= 1.0


def test_asmc_extended_holds_the_ground_stations_heading():
    """A fixed heading (CONDITION_YAW / NAV_HOLD_HDG: ``Reference.psi_rad``) 5 deg off a
    0.25 m/s head current: the point held, the heading within its 10 deg tolerance (measured
    0.68 m, 4.6 deg); 30 deg off the flow, the heading is kept within the tolerance and the boat
    drifts across its bow (no sway force: it cannot hold the point there)."""
    near = hold_run(180, "asmc_extended", current_mps=0.25, heading_rad=math.radians(5.0),
                    upstream_rad=math.radians(5.0))
    far = hold_run(180, "asmc_extended", current_mps=0.25, heading_rad=math.radians(30.0),
                   upstream_rad=math.radians(30.0), t_final_s=90.0)
    print(f"asmc_extended, fixed heading 5 deg off the flow: {near}; 30 deg off: {far}")
    assert near["max_heading_error_deg"] <= 10.0 and near["max_distance_m"] <= 1.0
    assert far["max_heading_error_deg"] <= 10.5 and far["max_distance_m"] > 2.0


@pytest.mark.parametrize("flow_deg", [0, 90, 180])
def test_asmc_extended_ends_rtl_on_station_into_current_and_wind(flow_deg):
    """RTL home from 40 m north, heading home (south), a 0.5 m/s current towards ``flow_deg``
    and the 6 m/s wind from the north-east: the path brakes to rest at home, the rest channel
    blends in (on station at 42 s). Measured: 0.09 m / 0.2 deg (0), 0.30 m / 3.3 deg (90),
    0.17 m / 2.0 deg (180); the issue's bounds 1 m and 10 deg."""
    env = Sum([GaussMarkovCurrent(mean_speed_mps=0.5, mean_direction_rad=math.radians(flow_deg)),
               Wind(6.0, math.pi / 4)])
    vane = weathervane_rad(load_composed("otter_hold_current").sitl.view.vessel, env)
    f = hold_run(flow_deg, "asmc_extended", t_final_s=160.0, mode="RTL", start_xy=(40.0, 0.0),
                 start_psi_rad=math.pi, wind_mps=6.0, upstream_rad=vane)
    print(f"asmc_extended RTL, flow {flow_deg} deg: {f}")
    assert f["moored_at_s"] < 60.0
    assert f["max_distance_m"] <= 1.0 and f["max_heading_error_deg"] <= 10.0
    assert f["shortest_reversal_interval_s"] >= 1.0
