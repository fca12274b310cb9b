"""What GUIDED and RTL share: a straight path at the pilot's speed from where the goal was
set to the goal, then holding there (``GoToMode``)."""

from __future__ import annotations

from .base import Demand, Mode, ModeInputs


class GoToMode(Mode):
    uses_speed = True

    def goal(self, inputs: ModeInputs) -> tuple[float, float] | None:
        raise NotImplementedError

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        goal = self.goal(inputs)
        target = tuple(goal) if goal is not None else inputs.position   # no goal: stay
        if pilot.replan((self.name, target), now_s):
            pilot.reference = pilot.path(inputs.position, target)
        return pilot.track(now_s)
