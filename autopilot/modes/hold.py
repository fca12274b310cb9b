"""HOLD: station keeping at the point where HOLD was entered (refreshed on arming).

Needs navigation. ArduPilot Rover's HOLD stops the motors and lets a boat drift; ours holds
position (Rover's LOITER). A failsafe HOLD entered without a known position holds where the
boat is at the first step.
"""

from __future__ import annotations

from autopilot.guidance.trajectory import StraightLine

from .base import Demand, Mode, ModeInputs


class HoldMode(Mode):
    name = "HOLD"
    stays_on_gcs_loss = True

    def enter(self, vehicle, ctx) -> None:
        vehicle.hold_xy = ctx.position

    def on_arm(self, vehicle, ctx) -> None:
        if ctx.position is not None:
            vehicle.hold_xy = ctx.position

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        target = tuple(inputs.hold_xy) if inputs.hold_xy is not None else inputs.position
        if pilot.replan(("HOLD", target), now_s):
            pilot.reference = StraightLine(target[0], target[1], 0.0, 0.0)
        return pilot.track(now_s)
