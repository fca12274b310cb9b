"""GUIDED: go to the ground station's target (SET_POSITION_TARGET_*, ``gcs/inputs.py``).

Needs navigation. On entry (and on arming without a target) the target is the boat's
position: a boat keeps station until a target arrives, as ArduPilot Rover's GUIDED does
for boats. Targets are accepted only in this mode.
"""

from __future__ import annotations

from .base import ModeInputs
from .goto import GoToMode


class GuidedMode(GoToMode):
    name = "GUIDED"
    accepts_targets = True

    def enter(self, vehicle, ctx) -> None:
        vehicle.guided_target = None
        if ctx.position is not None:
            vehicle.set_guided_target(ctx.position)

    def on_arm(self, vehicle, ctx) -> None:
        if vehicle.guided_target is None and ctx.position is not None:
            vehicle.set_guided_target(ctx.position)

    def goal(self, inputs: ModeInputs):
        return inputs.guided_xy
