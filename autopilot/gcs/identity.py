"""Who the vehicle says it is on MAVLink: one identity, used by every message that tells.

An ArduPilot-Rover-compatible surface boat (README "Which identity and why"):
HEARTBEAT.autopilot ``MAV_AUTOPILOT_ARDUPILOTMEGA``, type ``MAV_TYPE_SURFACE_BOAT``, Rover's
custom mode numbers (``autopilot/modes``), integer parameters C-cast
(``autopilot/params/encoding.py``), DO_SET_MODE as ArduPilot reads it (base mode with the
custom-mode flag, param2 the Rover number, no sub mode), missions numbered with home as
item 0 (``MISSION_NUMBERING``, ``mission_numbering.py``: every ground station puts home there
for an ArduPilot vehicle). ``CAPABILITIES`` are the AUTOPILOT_VERSION bits of what the
vehicle really does (FTP: ``gcs/ftp.py``); ``autopilot_version`` builds it.
"""

from __future__ import annotations

import hashlib
import re
from importlib import metadata

from autopilot.params.encoding import PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST

from autopilot.mavlink.enums import mavlink
from .mission_numbering import ARDUPILOT

AUTOPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
VEHICLE_TYPE = mavlink.MAV_TYPE_SURFACE_BOAT
#: the wire numbering of missions that goes with the autopilot identity: ArduPilot's (home = 0)
MISSION_NUMBERING = ARDUPILOT
#: the distribution whose version is ``flight_sw_version``
DISTRIBUTION = "usv-asmc"

#: MAV_PROTOCOL_CAPABILITY bits: legacy MISSION_ITEM and MISSION_ITEM_INT, COMMAND_INT,
#: C-cast parameters, GUIDED's two setpoint messages, MAVLink 2, fence and rally plans,
#: MAVLink FTP (read-only: the parameter file)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_FTP
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)


def package_version() -> str:
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "0.0.0"


def flight_sw_version(version: str | None = None) -> int:
    """``major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE`` (the spec's layout):
    OFFICIAL for a release "X.Y.Z" from 1.0.0 on, DEV for anything with a suffix
    ("0.2.0.dev1", "1.0rc1") and for 0.y.z (semantic versioning's initial development).
    QGroundControl compares an OFFICIAL version with ArduPilot Rover's latest stable release
    (4.x) and calls an older one out of date; for this vehicle's own numbers that comparison
    means nothing, and a 0.y.z release is not called official."""
    text = package_version() if version is None else version
    m = re.match(r"^(\d+)(?:\.(\d+))?(?:\.(\d+))?", text)
    parts = [min(255, int(g)) if g else 0 for g in (m.groups() if m else ())] or [0, 0, 0]
    official = bool(m) and m.end() == len(text) and parts[0] >= 1
    kind = mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL if official else mavlink.FIRMWARE_VERSION_TYPE_DEV
    return (parts[0] << 24) | (parts[1] << 16) | (parts[2] << 8) | kind


def uid_for(name: str, system_id: int = 1) -> int:
    """A stable 64-bit uid for the boat named ``name`` (the vessel) as system ``system_id``:
    the same on every run and machine, different for another boat or system id."""
    digest = hashlib.sha256(f"{DISTRIBUTION}:{name}:{system_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") or 1       # 0 means "no uid" in the spec


def autopilot_version(mav, uid: int, version: str | None = None):
    """The AUTOPILOT_VERSION message (capabilities, versions, uid)."""
    return mav.autopilot_version_encode(CAPABILITIES, flight_sw_version(version), 0, 0, 0,
                                        [0] * 8, [0] * 8, [0] * 8, 0, 0, uid, [0] * 18)
