"""What a vehicle mode is (the shape of ArduPilot Rover's ``Mode`` class, Rover/mode.h).

A mode is a stateless object, one per registered class, with

- what it needs to be entered: ``requires_navigation``, ``requires_mission``, checked by
  ``entry_refusal(ctx)`` (a MAV_RESULT and a reason, or None);
- what the vehicle keeps for it: ``enter`` / ``exit`` / ``on_arm`` on the vehicle's state
  (``VehicleModes``: the hold point, the guided target);
- what it tracks: ``update(pilot, now_s, inputs)``, the ``Demand`` of one control step
  (``Pilot`` holds the reference being tracked);
- what it accepts: ``uses_speed`` (DO_CHANGE_SPEED), ``accepts_targets``
  (SET_POSITION_TARGET_*), ``uses_sticks`` (manual input; its loss is reported),
  ``stays_on_gcs_loss`` (a GCS-loss failsafe leaves it in force).

The state lives with the vehicle and the pilot, so one mode object serves them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from core.interface import Reference
from autopilot.mavlink.enums import ROVER_MODES, MavResult


@dataclass(frozen=True, slots=True)
class Demand:
    """What the boat is asked to do for one control step."""

    kind: str                        # "idle" | "manual" | "track"
    reference: Reference | None = None
    tau_u_N: float = 0.0
    tau_r_Nm: float = 0.0
    #: > 0: no thruster may reverse within this many seconds of its last reversal
    #: (``autopilot/reversal_guard.py``; HOLD)
    reversal_interval_s: float = 0.0


IDLE = Demand("idle")


@dataclass(frozen=True, slots=True)
class ModeInputs:
    """The vehicle's side of a step: where the boat is and what the operator set, with
    what station keeping measures (heading, speed over ground, the surge force the
    thrusters were last asked for)."""

    position: tuple[float, float]
    hold_xy: tuple[float, float] | None = None
    guided_xy: tuple[float, float] | None = None
    rtl_xy: tuple[float, float] = (0.0, 0.0)
    manual: tuple[float, float] = (0.0, 0.0)
    psi_rad: float = 0.0
    speed_mps: float = 0.0
    surge_N: float = 0.0
    #: the ground station's heading on station (CONDITION_YAW) [rad]; NaN: NAV_HOLD_HDG
    station_heading_rad: float = float("nan")


class Mode:
    name: ClassVar[str]
    requires_navigation: ClassVar[bool] = True
    requires_mission: ClassVar[bool] = False
    uses_speed: ClassVar[bool] = False
    accepts_targets: ClassVar[bool] = False
    uses_sticks: ClassVar[bool] = False
    stays_on_gcs_loss: ClassVar[bool] = False

    @property
    def number(self) -> int:
        """ArduPilot Rover's custom mode number (HEARTBEAT.custom_mode)."""
        return ROVER_MODES[self.name]

    def entry_refusal(self, ctx: Any) -> tuple[MavResult, str] | None:
        """Why the mode cannot be entered now (``ctx``: a ``VehicleContext``), or None."""
        if self.requires_mission and not ctx.mission_valid:
            return MavResult.FAILED, "no valid mission"
        if self.requires_navigation and not ctx.nav_fresh:
            return MavResult.TEMPORARILY_REJECTED, "navigation not fresh"
        return None

    def enter(self, vehicle: Any, ctx: Any) -> None:
        """The vehicle switched to this mode (after ``entry_refusal`` passed or was forced)."""

    def exit(self, vehicle: Any) -> None:
        """The vehicle leaves this mode."""

    def on_arm(self, vehicle: Any, ctx: Any) -> None:
        """The vehicle was armed in this mode."""

    def update(self, pilot: Any, now_s: float, inputs: ModeInputs) -> Demand:
        """The demand of one armed control step in this mode."""
        raise NotImplementedError
