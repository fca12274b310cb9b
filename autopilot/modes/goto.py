"""What GUIDED and RTL share: a straight path at the pilot's speed from where the goal was
set to the goal (from the boat's speed, braking to rest at the goal: ``ProfiledPath``), then
keeping station there as HOLD does (``GoToMode``): arrived when the
path's reference is at rest on the goal and the boat within the acceptance radius of it.
ArduPilot Rover's boats loiter at a GUIDED or RTL destination the same way."""

from __future__ import annotations

import math

from .base import Demand, Mode, ModeInputs
from .hold import moor, station_keep


class GoToMode(Mode):
    uses_speed = True

    def goal(self, inputs: ModeInputs) -> tuple[float, float] | None:
        raise NotImplementedError

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        goal = self.goal(inputs)
        target = tuple(goal) if goal is not None else inputs.position   # no goal: stay
        if pilot.replan((self.name, target), now_s):
            pilot.reference = pilot.path(inputs.position, target, inputs.speed_mps)
            pilot.mooring = None
        if pilot.mooring is None:
            demand = pilot.track(now_s)
            ref = demand.reference
            x, y = inputs.position
            if (ref.vx_mps == 0.0 and ref.vy_mps == 0.0
                    and math.hypot(x - target[0], y - target[1]) <= pilot.acceptance_radius_m):
                moor(pilot, target, inputs.psi_rad, now_s)
            else:
                return demand
        return station_keep(pilot, now_s, inputs)
