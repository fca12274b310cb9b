"""The modes stage of a control step: what the vehicle is to do now. A pure core, over the
vehicle's mode state machine (``gcs/vehicle.py``, inside the ground-station services), the
pilot (``gcs/pilot.py``: the modes' references, missions) and the geofence.

* ``context(meas, ...)``: the ``VehicleContext`` the mode and arming checks read (fresh
  navigation, ESCs reporting, position, the battery and fence states);
* ``decide(now_s, meas, ctx, ...)``: a scenario that starts armed is armed at the first step
  without a STOP failsafe (an operator who armed it: navigation is checked, the ESC
  feedback check is the ground station's); the mode's ``Demand`` (idle, manual forces or a
  reference to track); mission progress to the ground station; the pilot's events and the
  mode change a mode asks for (AUTO's mission complete: HOLD);
* ``check_start_in_auto``: a run that starts in AUTO with a mission or trajectory leaving
  the fence holds instead; ``upload_refusal``: a mission uploaded in AUTO that leaves it is
  refused (the mission service's ``acceptance``);
* ``conflict_action``: a CAN conflict's configured action (HOLD or disarm);
* ``configure(configs)``: the guidance, manual, failsafe, arming and RC settings of the
  parameters (``gcs.vehicle.vehicle_settings``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

from core.stage_times import AP_GUIDANCE, AP_MODES, StageTimes

from autopilot.mavlink.mission_items import MISSION_TYPE_MISSION
from .gcs.vehicle import VehicleContext, vehicle_settings


def pilot_settings(configs) -> dict:
    """The pilot's guidance and manual limits from the parameters (its attribute names)."""
    g, man = configs.guidance, configs.manual
    return dict(speed_mps=g.speed_mps, turn_radius_m=g.turn_radius_m, accel_mps2=g.accel_mps2,
                acceptance_radius_m=g.acceptance_radius_m, loiter_radius_m=g.loiter_radius_m,
                hold_heading_deg=g.hold_heading_deg,
                manual_thrust_N=man.thrust_max_N, manual_yaw_Nm=man.yaw_max_Nm)


class ModeStage:
    def __init__(self, station, pilot, geofence, start_armed: bool, event: Callable[..., None],
                 send: Callable[[list], None], times: StageTimes | None = None) -> None:
        self.station = station
        self.times = times if times is not None else StageTimes(())   # modes' and guidance's cost (laps)
        self.pilot = pilot
        self.geofence = geofence
        self.event = event      # (t_s, text): the step's event log
        self.send = send        # messages to the ground station
        self._auto_armed = not start_armed
        self.xy: tuple[float, float] | None = None      # the boat's last estimated position (NED)

    def configure(self, configs) -> None:
        for obj, settings in ((self.pilot, pilot_settings), (self.station.vehicle, vehicle_settings)):
            for key, value in settings(configs).items():
                setattr(obj, key, value)
        self.geofence.settings, self.geofence.rally = configs.fence, configs.rally

    def context(self, meas, nav_ok: bool, escs_reporting: bool, battery_low: str | None,
                battery_critical: str | None = None) -> VehicleContext:
        fresh = meas is not None and nav_ok
        x, y, psi = (meas.x_m, meas.y_m, meas.psi_rad) if meas is not None else (math.nan, math.nan, math.nan)
        if meas is not None:
            self.xy = (x, y)
        fence = self.geofence
        return VehicleContext(nav_fresh=fresh, mission_valid=True, escs_reporting=escs_reporting,
                              x_m=x, y_m=y, psi_rad=psi, mission_count=len(self.pilot.mission) or None,
                              battery_low=battery_low, battery_critical=battery_critical,
                              fence_breach=fence.breach(x, y) if fence.active else None, rally_xy=fence.rally_xy,
                              rally_include_home=fence.rally.include_home,
                              mission_refusal=functools.partial(self._mission_fence_refusal, (x, y))
                              if fence.active and meas is not None else None,
                              goal_refusal=functools.partial(fence.goal_refusal, (x, y))
                              if fence.active and meas is not None else None)

    def _mission_fence_refusal(self, start_xy: tuple[float, float], start_seq: int | None) -> str | None:
        """Why the active mission (the station's: an upload in this step counts), planned from
        ``start_xy`` and item ``start_seq`` (None: its current one), may not start."""
        missions = self.station.missions
        if not missions.mission:
            return None
        seq = missions.current_seq if start_seq is None else start_seq
        return self.geofence.mission_refusal(self.pilot.plan_mission(start_xy, seq, items=missions.mission),
                                             missions.numbering.offset)

    def check_start_in_auto(self, now_s: float, meas, ctx: VehicleContext | None, trajectory,
                            t_final_s: float) -> None:
        """A scenario that starts in AUTO flies what AUTO's entry would have checked: with the
        fence on, a mission (or the scenario's trajectory) that leaves it is not flown: HOLD."""
        vm = self.station.vehicle
        for text in self.geofence.sync(self.station.missions):
            self.event(now_s, text, False)
        if vm.mode != "AUTO" or not self.geofence.active or meas is None or ctx is None:
            return
        if self.pilot.mission:
            why = self._mission_fence_refusal((meas.x_m, meas.y_m), None)
        else:
            why = self.geofence.trajectory_refusal(trajectory, t_final_s)
        if why is not None:
            vm.set_mode("HOLD", now_s, ctx, reason=f"AUTO refused at the start: {why}", force=True)
            self.event(now_s, f"Fence: AUTO refused at the start: {why}")

    def upload_refusal(self, items, mission_type: int) -> str | None:
        """A mission uploaded while AUTO flies would replace the one flown at once: refused
        (MAV_MISSION_DENIED) when its planned reference from where the boat is leaves the fence."""
        if mission_type != MISSION_TYPE_MISSION or not items or self.station.vehicle.mode != "AUTO" \
                or not self.geofence.active or self.xy is None:
            return None
        why = self.geofence.mission_refusal(self.pilot.plan_mission(self.xy, 0, items=items),
                                            self.station.missions.numbering.offset)
        return None if why is None else f"Mission refused in AUTO: {why}"

    def decide(self, now_s: float, meas, ctx: VehicleContext, stopped: bool, surge_N: float):
        """The demand of this step (module doc); ``stopped``: a STOP failsafe holds."""
        vm = self.station.vehicle
        pilot = self.pilot
        if not self._auto_armed and not stopped:
            # a scenario that starts armed stands for an operator who armed it: navigation is
            # checked, the ESC-feedback pre-arm check is the ground station's
            result, _ = vm.arm(now_s, dataclasses.replace(ctx, escs_reporting=True))
            self._auto_armed = result == 0
        times = self.times
        times.lap(AP_MODES)
        demand = pilot.decide(now_s, (ctx.x_m, ctx.y_m), vm.mode, vm.armed and not stopped,
                              hold_xy=vm.hold_xy, guided_xy=vm.guided_target, rtl_xy=vm.rtl_goal,
                              manual=vm.manual_demand(now_s), psi_rad=ctx.psi_rad,
                              speed_mps=math.hypot(meas.u_mps, meas.v_mps) if meas is not None else 0.0,
                              surge_N=surge_N,
                              station_heading_rad=vm.station_heading_rad if vm.station_heading_rad is not None
                              else math.nan)
        times.lap(AP_GUIDANCE)
        self.send(self.station.progress(pilot.current_item(now_s), pilot.take_reached(now_s),
                                        complete=pilot.mission_complete))
        for t_ev, text in pilot.drain_events():
            self.event(t_ev, text)
        if (request := pilot.take_mode_request()) is not None:
            vm.set_mode(request[0], now_s, ctx, reason=request[1])
        times.lap(AP_MODES)
        return demand

    def conflict_action(self, now_s: float, reason: str, action: str, ctx: VehicleContext) -> str:
        """A CAN conflict's action (``hold``: HOLD, else disarm); what was done."""
        vm = self.station.vehicle
        if action == "hold":
            result, _ = vm.set_mode("HOLD", now_s, ctx, reason=reason, force=True)
            return "HOLD" if result == 0 else f"HOLD refused ({result})"
        done = "disarmed" if vm.armed else "already disarmed"
        vm.disarm(now_s, reason)
        return done
