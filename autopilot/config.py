"""The autopilot process's own settings (scenario table ``[autopilot]``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from autopilot.modes import describe_names, mode
from core.fields import ConfigError, replace_from_table  # noqa: F401  (ConfigError re-exported for callers)

from .navigation.trust import TrustLimits

#: what the autopilot does on a CAN node-id conflict or a second RawCommand publisher
CAN_CONFLICT_ACTIONS = ("disarm", "hold")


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
    esc_node_id: int = 20            # the ESC node it takes status from (others: counted, not used)
    node_status_rate_hz: float = 1.0
    # trusted navigation (autopilot/navigation/trust.py, docs/trust.md)
    nav_source_system: int = 1       # navigation only from this MAVLink system id (0: any sender) ...
    nav_source_component: int = 220  # ... and component id (MAV_COMP_ID_GPS, as the SITL sends)
    nav_require_signed: bool = False  # only signed navigation messages (key from signing_passphrase)
    nav_max_speed_mps: float = 20.0  # a fix farther from the last than this speed allows is a jump
    nav_accuracy_m: float = 1.0      # position accuracy when the source reports none (GPS_RAW_INT.h_acc)
    nav_max_ahead_s: float = 0.25    # a time stamp this far ahead of the source's clock is refused
    nav_max_behind_s: float = 2.0    # ... and this far behind it
    nav_frozen_s: float = 1.0        # the same position this long while the boat moves: frozen
    nav_reject_count: int = 3        # this many rejections ...
    nav_reject_window_s: float = 1.0  # ... within this window trip the navigation failsafe
    # trusted CAN (autopilot/can_monitor.py): a node-id conflict or a second RawCommand publisher
    can_conflict_action: str = "disarm"  # disarm | hold

    def __post_init__(self) -> None:
        for name in ("nav_timeout_s", "source_timeout_s", "node_status_rate_hz", "nav_max_speed_mps",
                     "nav_accuracy_m", "nav_max_ahead_s", "nav_max_behind_s", "nav_frozen_s", "nav_reject_window_s"):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be a finite number > 0")
        if mode(self.start_mode) is None:
            raise ValueError(f"start_mode must be {describe_names()}, got {self.start_mode!r}")
        for name in ("node_id", "esc_node_id"):
            if not 1 <= getattr(self, name) <= 127:
                raise ValueError(f"{name} must be in 1..127")
        if self.node_id == self.esc_node_id:
            raise ValueError("node_id and esc_node_id must differ")
        for name in ("nav_source_system", "nav_source_component"):
            if not 0 <= getattr(self, name) <= 255:
                raise ValueError(f"{name} must be in 0..255")
        if self.nav_reject_count < 1:
            raise ValueError("nav_reject_count must be >= 1")
        if self.nav_require_signed and not self.signing_passphrase:
            raise ValueError("nav_require_signed needs a signing_passphrase (the key)")
        if self.can_conflict_action not in CAN_CONFLICT_ACTIONS:
            raise ValueError(f"can_conflict_action must be {' or '.join(CAN_CONFLICT_ACTIONS)}, "
                             f"got {self.can_conflict_action!r}")

    def trust_limits(self) -> TrustLimits:
        """The navigation source's trust limits from these settings."""
        source = None if self.nav_source_system == 0 else (self.nav_source_system, self.nav_source_component)
        return TrustLimits(source=source, require_signed=self.nav_require_signed,
                           max_speed_mps=self.nav_max_speed_mps, accuracy_m=self.nav_accuracy_m,
                           max_ahead_s=self.nav_max_ahead_s, max_behind_s=self.nav_max_behind_s,
                           frozen_s=self.nav_frozen_s, reject_count=self.nav_reject_count,
                           reject_window_s=self.nav_reject_window_s)


def autopilot_config(table: dict[str, Any], where: str = "autopilot") -> AutopilotConfig:
    return replace_from_table(AutopilotConfig(), table, where)
