"""Settings only the parameter table owns so far: ground-station failsafe, mission guidance
defaults and manual limits, and the force box's sign rule."""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

from core.fields import Param, check_fields, is_finite_number, spec
from core.interface import ForceBox

from autopilot.gcs.link_failsafe import FS_ACTIONS, GCS_ENABLES
from autopilot.guidance.mission import MissionReference

from .encoding import format_value

_MR_DEFAULTS = {k: p.default for k, p in inspect.signature(MissionReference.__init__).parameters.items()
                if p.default is not inspect.Parameter.empty}


@dataclass(frozen=True, slots=True)
class GcsFailsafe:
    """Loss of the ground-station link, with ArduPilot Rover's names and meaning: with
    ``FS_GCS_ENABLE`` on, ``timeout_s`` without a GCS HEARTBEAT (after one was heard) takes
    ``FS_ACTION`` once. Off by default, as in ArduPilot: a ground station that appears and
    goes never changes a run (docs/failsafes.md). ``FS_ACTION`` is Rover's failsafe action
    (it also names the throttle failsafe there; this boat has no RC receiver, so the GCS
    loss is the only failsafe it acts for)."""

    enable: str = spec("off", "", "GCS failsafe (ArduPilot's FS_GCS_ENABLE): on_except_auto keeps a mission "
                       "running in AUTO", choices=GCS_ENABLES, param=Param("GCS_ENABLE", 0, 2))
    timeout_s: float = spec(5.0, "s", "No GCS heartbeat for this long takes FS_ACTION (with FS_GCS_ENABLE, once "
                            "a GCS was heard); 1 s to 10 min", gt=0.0, param=Param("GCS_TIMEOUT", 1.0, 600.0))
    action: str = spec("hold", "", "Failsafe action on a GCS link loss (ArduPilot's FS_ACTION)", choices=FS_ACTIONS,
                       param=Param("ACTION", 0, 2))

    def __post_init__(self) -> None:
        check_fields(self, "gcs failsafe")


@dataclass(frozen=True, slots=True)
class GuidanceDefaults:
    """The mission defaults ``MissionReference`` is built with (its own defaults for
    ``acceptance_radius_m``, ``accel_mps2`` and ``loiter_radius_m``; the paper circle's 9 m/s
    and ``otter_survey``'s 10 m turn radius). ``from_trajectory`` takes speed and turn radius
    from a scenario's trajectory."""

    speed_mps: float = spec(9.0, "m/s", "Mission default speed (DO_CHANGE_SPEED -2 returns to it); > 0, at "
                            "most 20 m/s", gt=0.0, param=Param("SPEED", 0.05, 20.0))
    acceptance_radius_m: float = spec(float(_MR_DEFAULTS["default_acceptance_radius_m"]), "m",
                                      "Default waypoint acceptance radius (a waypoint's param2 = 0); >= 0",
                                      ge=0.0, param=Param("ACCEPT_R", 0.0, 1000.0))
    turn_radius_m: float = spec(10.0, "m", "Minimum turn radius of fillets and loiter entries; tighter "
                                "corners become stops; > 0", gt=0.0, param=Param("TURN_R", 0.1, 1000.0))
    accel_mps2: float = spec(float(_MR_DEFAULTS["accel_mps2"]), "m/s^2", "Along-path acceleration and "
                             "braking of the mission speed profile; > 0, at most 1 g",
                             gt=0.0, param=Param("ACCEL", 0.01, 10.0))
    loiter_radius_m: float = spec(float(_MR_DEFAULTS["default_loiter_radius_m"]), "m", "Default loiter "
                                  "radius (a loiter's param3 = 0), at least NAV_TURN_R; > 0",
                                  gt=0.0, param=Param("LOITER_R", 0.1, 1.0e4))
    hold_heading_deg: float = spec(-1.0, "deg", "Heading kept on station (HOLD, GUIDED and RTL at their goal): "
                                   "< 0 weathervane (bow into current and wind), 0 to 360 a fixed heading "
                                   "(MAV_CMD_CONDITION_YAW sets one until the mode changes)",
                                   ge=-1.0, le=360.0, param=Param("HOLD_HDG", -1.0, 360.0))

    def __post_init__(self) -> None:
        check_fields(self, "guidance")

    @classmethod
    def from_trajectory(cls, trajectory: Any, base: "GuidanceDefaults | None" = None) -> "GuidanceDefaults":
        """``base`` with the ``speed_mps`` and ``turn_radius_m`` of ``trajectory`` (a
        ``Circle`` has a speed, a ``WaypointPath`` has both); missing ones keep ``base``'s."""
        base = base if base is not None else cls()
        changes = {}
        for name in ("speed_mps", "turn_radius_m"):
            v = getattr(trajectory, name, None)
            if is_finite_number(v):
                changes[name] = float(v)
        return dataclasses.replace(base, **changes)


@dataclass(frozen=True, slots=True)
class ManualLimits:
    """The surge force and yaw moment of a full manual stick (then saturated by the force
    box); the defaults are ``ForceBox``'s maxima, ``from_box`` gives a vessel's."""

    thrust_max_N: float = spec(ForceBox.__dataclass_fields__["tau_u_max_N"].default, "N",
                               "Surge force of a full manual throttle stick (then saturated by FRC_U_*); >= 0",
                               ge=0.0, param=Param("THR_MAX", 0.0, 1.0e6))
    yaw_max_Nm: float = spec(ForceBox.__dataclass_fields__["tau_r_max_Nm"].default, "N m",
                             "Yaw moment of a full manual steering stick (then saturated by FRC_R_*); >= 0",
                             ge=0.0, param=Param("YAW_MAX", 0.0, 1.0e6))

    def __post_init__(self) -> None:
        check_fields(self, "manual")

    @classmethod
    def from_box(cls, box: ForceBox) -> "ManualLimits":
        return cls(float(box.tau_u_max_N), float(box.tau_r_max_Nm))


def check_box_signs(box: ForceBox) -> None:
    """The rule on ``FRC_*``: ``min < 0 < max`` on both axes (``ValueError`` otherwise), so
    that a zero command lies strictly inside the box."""
    for axis, lo, hi, unit in (("surge", box.tau_u_min_N, box.tau_u_max_N, "N"),
                               ("yaw", box.tau_r_min_Nm, box.tau_r_max_Nm, "N m")):
        if not (lo < 0.0 < hi):
            raise ValueError(f"{axis} box needs min < 0 < max: "
                             f"[{format_value(float(lo))}, {format_value(float(hi))}] {unit}")
