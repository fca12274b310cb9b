"""The autopilot process's own settings (scenario table ``[autopilot]``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from autopilot.modes import describe_names, mode
from core.fields import ConfigError, Param, check_fields, replace_from_table, spec  # noqa: F401  (ConfigError re-exported)

from .navigation.trust import TrustLimits

#: what the autopilot does on a CAN node-id conflict or a second RawCommand publisher
CAN_CONFLICT_ACTIONS = ("disarm", "hold")

_R_IMU = "next IMU sample; nothing reset"
_TRUST = "navigation trust, fixed at start ([autopilot] table; docs/trust.md)"


@dataclass(frozen=True, slots=True)
class AutopilotConfig:
    """The autopilot process's own settings (scenario table ``[autopilot]``)."""

    nav_timeout_s: float = spec(0.5, "s", "Navigation older than this trips the failsafe (zero thrust); "
                                "20 ms to 1 min", gt=0.0, param=Param("NAV_TIMEOUT", 0.02, 60.0))
    nav_extrapolate: bool = spec(True, "", "Dead-reckon the last fix to the control instant",
                                 not_param="estimator mode, fixed at start ([autopilot] table)")
    start_mode: str = spec("AUTO", "", "Mode at start (a registered mode): AUTO runs the scenario's trajectory "
                           "(or a mission)",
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
    esc_node_id: int = spec(20, "", "The ESC node it takes status from (others: counted, not used)", ge=1, le=127,
                            not_param="DroneCAN bus identity, fixed at start ([autopilot] table)")
    battery_node_id: int = spec(21, "", "The power module it takes BatteryInfo from (others: counted, not used)",
                                ge=1, le=127, not_param="DroneCAN bus identity, fixed at start ([autopilot] table)")
    node_status_rate_hz: float = spec(1.0, "Hz", "DroneCAN NodeStatus rate", gt=0.0,
                                      not_param="DroneCAN NodeStatus rate, fixed at start ([autopilot] table)")
    # trusted navigation (autopilot/navigation/trust.py, docs/trust.md)
    nav_source_system: int = spec(1, "", "Navigation only from this MAVLink system id (0: any sender)",
                                  ge=0, le=255, not_param=_TRUST)
    nav_source_component: int = spec(220, "", "... and this component id (MAV_COMP_ID_GPS, as the SITL sends)",
                                     ge=0, le=255, not_param=_TRUST)
    nav_require_signed: bool = spec(False, "", "Only signed navigation messages (key from signing_passphrase)",
                                    not_param=_TRUST)
    nav_max_speed_mps: float = spec(20.0, "m/s", "A fix farther from the last one than this speed allows is a jump",
                                    gt=0.0, not_param=_TRUST)
    nav_accuracy_m: float = spec(1.0, "m", "Position accuracy (1 sigma) when the source reports none "
                                 "(GPS_RAW_INT.h_acc)", gt=0.0, not_param=_TRUST)
    nav_max_ahead_s: float = spec(0.25, "s", "A time stamp this far ahead of the source's clock is refused",
                                  gt=0.0, not_param=_TRUST)
    nav_max_behind_s: float = spec(2.0, "s", "... and this far behind it", gt=0.0, not_param=_TRUST)
    nav_frozen_s: float = spec(1.0, "s", "The same position this long while the boat moves is a frozen fix",
                               gt=0.0, not_param=_TRUST)
    nav_reject_count: int = spec(3, "", "This many rejections ...", ge=1, not_param=_TRUST)
    nav_reject_window_s: float = spec(1.0, "s", "... within this window trip the navigation failsafe",
                                      gt=0.0, not_param=_TRUST)
    # the accelerometer's calibration (ArduPilot's INS_ACCOFFS_*: subtracted from the IMU's readings)
    accel_offset_x_mps2: float = spec(0.0, "m/s^2", "Accelerometer calibration, x (forward): subtracted from "
                                      "HIGHRES_IMU.xacc (an axis the autopilot does not use)", ge=-3.5, le=3.5,
                                      param=Param("ACCOFFS_X", -3.5, 3.5, reset=_R_IMU, name="INS_ACCOFFS_X"))
    accel_offset_y_mps2: float = spec(0.0, "m/s^2", "Accelerometer calibration, y (starboard): subtracted from "
                                      "HIGHRES_IMU.yacc before v_dot = a_y - u r", ge=-3.5, le=3.5,
                                      param=Param("ACCOFFS_Y", -3.5, 3.5, reset=_R_IMU, name="INS_ACCOFFS_Y"))
    accel_offset_z_mps2: float = spec(0.0, "m/s^2", "Accelerometer calibration, z (down): subtracted from "
                                      "HIGHRES_IMU.zacc (an axis the autopilot does not use)", ge=-3.5, le=3.5,
                                      param=Param("ACCOFFS_Z", -3.5, 3.5, reset=_R_IMU, name="INS_ACCOFFS_Z"))
    # trusted CAN (autopilot/can_monitor.py)
    can_conflict_action: str = spec("disarm", "", "Action on a CAN node-id conflict or a second RawCommand "
                                    "publisher", choices=CAN_CONFLICT_ACTIONS,
                                    not_param="CAN trust, fixed at start ([autopilot] table; docs/trust.md)")

    def __post_init__(self) -> None:
        check_fields(self, "autopilot")
        # the modes are a registry (autopilot.modes): a registered mode is a valid start mode
        if mode(self.start_mode) is None:
            raise ValueError(f"start_mode must be {describe_names()}, got {self.start_mode!r}")
        if self.node_id == self.esc_node_id:
            raise ValueError("node_id and esc_node_id must differ")
        if self.battery_node_id in (self.node_id, self.esc_node_id):
            raise ValueError("battery_node_id must differ from node_id and esc_node_id")
        if self.nav_require_signed and not self.signing_passphrase:
            raise ValueError("nav_require_signed needs a signing_passphrase (the key)")

    @property
    def accel_offsets_mps2(self) -> tuple[float, float, float]:
        """The accelerometer calibration (x, y, z) for ``NavEstimator``."""
        return (self.accel_offset_x_mps2, self.accel_offset_y_mps2, self.accel_offset_z_mps2)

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
