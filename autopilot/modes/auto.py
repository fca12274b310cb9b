"""AUTO: fly the uploaded mission, or, without one, the scenario's trajectory.

Needs navigation and a valid mission (the arming check "mission" too). The mission
reference (``MissionReference``) is built from where the boat is when AUTO starts, from the
pilot's ``start_seq`` (mission start, set current); the scenario's trajectory runs on a
clock that starts at the first AUTO entry. "Mission Complete" is reported once when the
mission ends, with a request for ``when_done`` (HOLD), which the runner makes.
"""

from __future__ import annotations

from autopilot.mavlink.enums import MavResult

from .base import Demand, Mode, ModeInputs


class AutoMode(Mode):
    name = "AUTO"
    requires_mission = True
    uses_speed = True
    #: the mode asked for when the mission is complete
    when_done = "HOLD"

    def entry_refusal(self, ctx):
        """Also refused (DENIED) when the mission's planned reference from here leaves the
        geofence (``ctx.mission_refusal``: the item whose leg leaves it, ``docs/fence.md``)."""
        refusal = super().entry_refusal(ctx)
        check = getattr(ctx, "mission_refusal", None)
        if refusal is None and check is not None:
            why = check(ctx.start_seq)
            if why is not None:
                return MavResult.DENIED, why
        return refusal

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        if pilot.replan(("AUTO", id(pilot.mission)), now_s):
            pilot.mission_complete = False
            if pilot.mission:
                pilot.mission_ref = pilot.plan_mission(inputs.position, pilot.start_seq, pilot.start_speed_mps)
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
