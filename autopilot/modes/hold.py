"""HOLD: station keeping at the point where HOLD was entered (refreshed on arming).

Needs navigation. ArduPilot Rover's HOLD stops the motors and lets a boat drift; ours holds
position (Rover's LOITER) as an underactuated boat can: a virtual mooring
(``autopilot/guidance/station_keeping.py``, docs/station_keeping.md) whose reference, the
hold point with the bow pointed at an anchor upstream, the active controller tracks. In a
current the boat weathervanes, bow into the flow, turning first if it entered bow
downstream; no thruster reverses within 1 s of its last reversal. A failsafe HOLD entered
without a known position holds where the boat is at the first step. GUIDED and RTL keep
station the same way once at their goal (``moor``, ``station_keep``).
"""

from __future__ import annotations

from autopilot.guidance.station_keeping import VirtualMooring
from autopilot.guidance.trajectory import StraightLine

from .base import Demand, Mode, ModeInputs

#: a propeller changes direction at most once in this many seconds while holding
REVERSAL_INTERVAL_S = 1.0


def moor(pilot, point: tuple[float, float], psi_rad: float, now_s: float) -> None:
    """Start keeping station at ``point`` (the bow's first guess of upstream: ``psi_rad``)."""
    pilot.mooring = VirtualMooring(point, psi_rad)
    pilot.mooring_t_s = now_s


def station_keep(pilot, now_s: float, inputs: ModeInputs) -> Demand:
    """One step of the pilot's mooring: its reference, thruster reversals rationed."""
    dt_s = max(0.0, now_s - pilot.mooring_t_s)
    pilot.mooring_t_s = now_s
    x, y = inputs.position
    ref = pilot.mooring.step(dt_s, x, y, inputs.psi_rad, inputs.speed_mps, inputs.surge_N,
                             heading_rad=pilot.station_heading(inputs))
    return Demand("track", ref, reversal_interval_s=REVERSAL_INTERVAL_S)


class HoldMode(Mode):
    name = "HOLD"
    stays_on_gcs_loss = True

    def enter(self, vehicle, ctx) -> None:
        vehicle.hold_xy = ctx.position

    def on_arm(self, vehicle, ctx) -> None:
        if ctx.position is not None:
            vehicle.hold_xy = ctx.position

    def update(self, pilot, now_s: float, inputs: ModeInputs) -> Demand:
        held = tuple(inputs.hold_xy) if inputs.hold_xy is not None else None
        if pilot.replan(("HOLD", held), now_s) or pilot.mooring is None:
            target = held if held is not None else inputs.position     # no point given: here
            pilot.reference = StraightLine(target[0], target[1], 0.0, 0.0)   # the point held
            moor(pilot, target, inputs.psi_rad, now_s)
        return station_keep(pilot, now_s, inputs)
