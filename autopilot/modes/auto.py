"""AUTO: fly the uploaded mission, or, without one, the scenario's trajectory.

Needs navigation and a valid mission (the arming check "mission" too). The mission
reference (``MissionReference``) is built from where the boat is when AUTO starts, from the
pilot's ``start_seq`` (mission start, set current); the scenario's trajectory runs on a
clock that starts at the first AUTO entry. "Mission Complete" is reported once when the
mission ends, with a request for ``when_done`` (HOLD), which the runner makes.
"""

from __future__ import annotations

from .base import Demand, Mode, ModeInputs


class AutoMode(Mode):
    name = "AUTO"
    requires_mission = True
    uses_speed = True
    #: the mode asked for when the mission is complete
    when_done = "HOLD"

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        if pilot.replan(("AUTO", id(pilot.mission)), now_s):
            pilot.mission_complete = False
            if pilot.mission:
                from autopilot.guidance.mission import MissionReference

                pilot.mission_ref = MissionReference(
                    pilot.mission, pilot.home, speed_mps=pilot.cruise_speed_mps, min_turn_radius_m=pilot.turn_radius_m,
                    accel_mps2=pilot.accel_mps2, default_acceptance_radius_m=pilot.acceptance_radius_m,
                    default_loiter_radius_m=pilot.loiter_radius_m, start_xy_m=inputs.position,
                    start_seq=pilot.start_seq, start_speed_mps=pilot.start_speed_mps)
                pilot.start_speed_mps = None
                pilot.reference = pilot.mission_ref
            else:
                pilot.mission_ref = None
                if pilot.scenario_t0 is None:
                    pilot.scenario_t0 = now_s
                pilot.reference = pilot.scenario_trajectory
        ref = pilot.mission_ref
        t0 = pilot.t0 if ref is not None else pilot.scenario_t0
        if ref is not None and not pilot.mission_complete and ref.done(now_s - t0):
            pilot.mission_complete = True
            pilot.events.append((now_s, "Mission Complete"))
            pilot.mode_request = (self.when_done, "mission complete")
        return pilot.track(now_s, t0)
