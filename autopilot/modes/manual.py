"""MANUAL: the sticks drive the thrust directly; needs nothing to be entered.

The demands (surge, yaw in [-1, 1], ``autopilot/gcs/inputs.py``) are scaled by the pilot's
``MAN_THR_MAX`` / ``MAN_YAW_MAX`` limits; the force box saturates the result.
"""

from __future__ import annotations

from .base import Demand, Mode, ModeInputs


class ManualMode(Mode):
    name = "MANUAL"
    requires_navigation = False
    uses_sticks = True

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        pilot.forget_reference()
        surge, yaw = inputs.manual
        return Demand("manual", tau_u_N=surge * pilot.manual_thrust_N, tau_r_Nm=yaw * pilot.manual_yaw_Nm)
