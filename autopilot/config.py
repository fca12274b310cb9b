"""The autopilot process's own settings (scenario table ``[autopilot]``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from autopilot.modes import describe_names, mode
from core.fields import ConfigError, replace_from_table  # noqa: F401  (ConfigError re-exported for callers)


@dataclass(frozen=True, slots=True)
class AutopilotConfig:
    """The autopilot process's own settings (scenario table ``[autopilot]``)."""

    nav_timeout_s: float = 0.5       # navigation older than this -> failsafe: zero thrust
    nav_extrapolate: bool = True     # dead-reckon the last fix to the control instant
    start_mode: str = "AUTO"         # mode at start: AUTO runs the scenario's trajectory (or a mission)
    start_armed: bool = True         # arm at the first navigation fix (SITL runs); false: wait for the GCS
    signing_passphrase: str = ""     # MAVLink 2 signing on the GCS link (key = sha256, as MAVProxy's)
    source_timeout_s: float = 2.0    # wall time without any MAVLink input -> failsafe
    node_id: int = 10                # the autopilot's DroneCAN node id
    esc_node_id: int = 20            # the ESC node it expects status from
    node_status_rate_hz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("nav_timeout_s", "source_timeout_s", "node_status_rate_hz"):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be a finite number > 0")
        if mode(self.start_mode) is None:
            raise ValueError(f"start_mode must be {describe_names()}, got {self.start_mode!r}")
        for name in ("node_id", "esc_node_id"):
            if not 1 <= getattr(self, name) <= 127:
                raise ValueError(f"{name} must be in 1..127")


def autopilot_config(table: dict[str, Any], where: str = "autopilot") -> AutopilotConfig:
    return replace_from_table(AutopilotConfig(), table, where)
