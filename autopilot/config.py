"""The autopilot process's own settings (scenario table ``[autopilot]``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from core.fields import ConfigError, Param, check_fields, replace_from_table, spec  # noqa: F401  (ConfigError re-exported)

#: the modes the autopilot can start in
START_MODES = ("MANUAL", "HOLD", "AUTO", "GUIDED", "RTL")


@dataclass(frozen=True, slots=True)
class AutopilotConfig:
    """The autopilot process's own settings (scenario table ``[autopilot]``)."""

    nav_timeout_s: float = spec(0.5, "s", "Navigation older than this trips the failsafe (zero thrust); "
                                "20 ms to 1 min", gt=0.0, param=Param("NAV_TIMEOUT", 0.02, 60.0))
    nav_extrapolate: bool = spec(True, "", "Dead-reckon the last fix to the control instant",
                                 not_param="estimator mode, fixed at start ([autopilot] table)")
    start_mode: str = spec("AUTO", "", "Mode at start: AUTO runs the scenario's trajectory (or a mission)",
                           choices=START_MODES,
                           not_param="the mode at start ([autopilot] table); the GCS changes modes")
    start_armed: bool = spec(True, "", "Arm at the first navigation fix (SITL runs); false: wait for the GCS",
                             not_param="arming at start ([autopilot] table); the GCS arms and disarms")
    signing_passphrase: str = spec("", "", "MAVLink 2 signing on the GCS link (key = sha256, as MAVProxy's)",
                                   not_param="a secret: never served as a parameter ([autopilot] table or "
                                             "SETUP_SIGNING)")
    source_timeout_s: float = spec(2.0, "s", "No MAVLink input from the navigation source for this long trips "
                                   "the failsafe (zero thrust)", gt=0.0, param=Param("SRC_TIMEOUT", 0.1, 600.0))
    node_id: int = spec(10, "", "The autopilot's DroneCAN node id", ge=1, le=127,
                        not_param="DroneCAN bus identity, fixed at start ([autopilot] table)")
    esc_node_id: int = spec(20, "", "The ESC node it expects status from", ge=1, le=127,
                            not_param="DroneCAN bus identity, fixed at start ([autopilot] table)")
    node_status_rate_hz: float = spec(1.0, "Hz", "DroneCAN NodeStatus rate", gt=0.0,
                                      not_param="DroneCAN NodeStatus rate, fixed at start ([autopilot] table)")

    def __post_init__(self) -> None:
        check_fields(self, "autopilot")


def autopilot_config(table: dict[str, Any], where: str = "autopilot") -> AutopilotConfig:
    return replace_from_table(AutopilotConfig(), table, where)
