"""MAVLink numbers the autopilot uses, taken from pymavlink (none copied by hand).

``mavlink`` is the MAVLink 2 ``ardupilotmega`` dialect module the links use; its
``MAV_*`` / ``MAV_CMD_*`` / ``MAV_FRAME_*`` / ``POSITION_TARGET_TYPEMASK_*`` constants are
read from it where they are used. The enums answered with (``MavResult``, ``Severity``,
``MavMissionResult``) are ``IntEnum`` views of pymavlink's tables, so a result prints
with its name. ``ROVER_MODES`` is ArduPilot Rover's mode table (``mavutil.mode_mapping_rover``)
as name -> custom mode number: the numbers ground stations use to name a boat's modes.
"""

from __future__ import annotations

from enum import IntEnum

from drivers import mavlink_link as _mavlink_link  # noqa: F401  (MAVLINK20 before pymavlink.mavutil)
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["mavlink", "MavResult", "Severity", "MavMissionResult", "ROVER_MODES", "INT16_MAX"]


def _int_enum(name: str, enum: str, prefix: str) -> type[IntEnum]:
    """The pymavlink enum ``enum`` as an ``IntEnum``, member names without ``prefix``."""
    members = {entry.name[len(prefix):]: value for value, entry in mavlink.enums[enum].items()
               if not entry.name.endswith("_ENUM_END")}
    return IntEnum(name, members)


#: MAV_RESULT (COMMAND_ACK.result): ``MavResult.ACCEPTED``, ``.TEMPORARILY_REJECTED``, ...
MavResult = _int_enum("MavResult", "MAV_RESULT", "MAV_RESULT_")
#: MAV_SEVERITY (RFC 5424): ``Severity.WARNING``, ``.INFO``, ...
Severity = _int_enum("Severity", "MAV_SEVERITY", "MAV_SEVERITY_")
#: MAV_MISSION_RESULT, members keep their full names (``MavMissionResult.MAV_MISSION_ACCEPTED``)
MavMissionResult = _int_enum("MavMissionResult", "MAV_MISSION_RESULT", "")

#: ArduPilot Rover's custom mode numbers, by name (MANUAL 0, HOLD 4, AUTO 10, RTL 11, GUIDED 15, ...)
ROVER_MODES: dict[str, int] = {name: number for number, name in mavutil.mode_mapping_rover.items()}

#: MANUAL_CONTROL marks an axis invalid with INT16_MAX (the message's field type)
INT16_MAX = 2 ** 15 - 1
