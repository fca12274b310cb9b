"""Settings the parameter table declares for the layers above it (each field once, with its
unit, range and MAVLink name): the ground-station failsafe, the pre-arm checks, the geofence
and rally points, the mission guidance defaults, the manual limits, and the force box's sign
rule. The layers that act on them (``gcs.link_failsafe``, ``gcs.arming``, ``geofence``)
import them from here."""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

from core.fields import Param, check_fields, is_finite_number, spec
from core.interface import ForceBox

from autopilot.guidance.mission import MissionReference

from .encoding import format_value

#: FS_ACTION values (``autopilot.params.settings.GcsFailsafe.action``) in ArduPilot Rover's wire
#: order (0 Nothing, 1 RTL, 2 Hold; append only), and as the vehicle's actions
FS_ACTIONS = ("none", "rtl", "hold")
#: FS_GCS_ENABLE values (``GcsFailsafe.enable``) in Rover's wire order (0 Disabled, 1 Enabled,
#: 2 Enabled Continue with Mission in Auto; append only)
GCS_ENABLES = ("off", "on", "on_except_auto")
#: FENCE_ACTION values, in wire order (ArduPilot Rover's 0 Report Only, 1 RTL or Hold, 2 Hold)
FENCE_ACTIONS = ("report", "rtl", "hold")
ARMING_CHECKS = frozenset({"nav", "escs", "mission"})
#: ArduPilot's ARMING_CHECK bits (AP_Arming::Check): ALL, and the bit of each check here
ARMING_CHECK_ALL = 1 << 0
ARMING_CHECK_BITS = {"nav": 1 << 3, "escs": 1 << 13, "mission": 1 << 14}   # GPS, SYSTEM, MISSION
#: the highest bit ArduPilot defines (OSD, 1 << 20): ARMING_CHECK takes any mask below 1 << 21
ARMING_CHECK_MAX = (1 << 21) - 1


@dataclass(frozen=True, slots=True)
class ArmingSettings:
    """Which pre-arm checks run (``ARMING_CHECK``, ArduPilot's bitmask and default: all)."""

    check: int = spec(ARMING_CHECK_ALL, "", "Pre-arm checks (ArduPilot's bitmask): 1 all; else 8 navigation (GPS), "
                      "8192 ESCs reporting (SYSTEM), 16384 a mission for AUTO (MISSION); 0 none. Other bits name "
                      "sensors this boat has not", ge=0, le=ARMING_CHECK_MAX,
                      param=Param("CHECK", 0, ARMING_CHECK_MAX))

    def __post_init__(self) -> None:
        check_fields(self, "arming")

    @property
    def checks(self) -> frozenset[str]:
        """The checks the mask selects (``VehicleModes.arming_checks``)."""
        if self.check & ARMING_CHECK_ALL:
            return ARMING_CHECKS
        return frozenset(name for name, bit in ARMING_CHECK_BITS.items() if self.check & bit)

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


@dataclass(frozen=True, slots=True)
class FenceSettings:
    """``FENCE_ENABLE``, ``FENCE_ACTION``, ``FENCE_MARGIN`` (ArduPilot's names; its defaults:
    off, RTL, 2 m)."""

    enable: bool = spec(False, "", "Geofence on: a breach takes FENCE_ACTION once, a mission whose planned "
                        "reference leaves the fence is refused", param=Param("ENABLE", 0, 1))
    action: str = spec("rtl", "", "Action on a fence breach (once per breach; RTL goes to the nearest rally "
                       "point or home, RALLY_INCL_HOME)", choices=FENCE_ACTIONS, param=Param("ACTION", 0, 2))
    margin_m: float = spec(2.0, "m", "A mission's planned reference must keep this far inside the fence; "
                           "0 to 100 m", ge=0.0, param=Param("MARGIN", 0.0, 100.0))

    def __post_init__(self) -> None:
        check_fields(self, "fence")


@dataclass(frozen=True, slots=True)
class RallySettings:
    """``RALLY_INCL_HOME`` (ArduPilot's name and Rover's default: 1)."""

    include_home: bool = spec(True, "", "Home is a rally point too: RTL goes home when it is nearer than the "
                              "nearest rally point (0: to the nearest rally point however far)",
                              param=Param("INCL_HOME", 0, 1))

    def __post_init__(self) -> None:
        check_fields(self, "rally")
