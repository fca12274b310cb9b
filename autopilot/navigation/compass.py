"""The compass, as ArduPilot's parameters describe it: this boat has none.

Heading comes from the navigation source's ATTITUDE (docs/trust.md), so there is no
magnetometer to detect, use or calibrate: ``COMPASS_DEV_ID`` (ArduPilot: the detected
device's id, read-only) and ``COMPASS_USE`` are 0 for all three compass slots, and a
PARAM_SET of another value is refused. QGroundControl's compass setup check reads exactly
these: a slot with device id 0 needs no calibration.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.fields import Param, check_fields, spec

_NONE = "no compass on this boat (heading from the navigation source's ATTITUDE): 0, read-only"


@dataclass(frozen=True, slots=True)
class CompassSettings:
    """The three compass slots ArduPilot has, all empty (module doc)."""

    dev_id: int = spec(0, "", f"Device id of compass 1: {_NONE}", ge=0, le=0, param=Param("DEV_ID", 0, 0))
    dev_id2: int = spec(0, "", f"Device id of compass 2: {_NONE}", ge=0, le=0, param=Param("DEV_ID2", 0, 0))
    dev_id3: int = spec(0, "", f"Device id of compass 3: {_NONE}", ge=0, le=0, param=Param("DEV_ID3", 0, 0))
    use: int = spec(0, "", f"Compass 1 used for yaw: {_NONE}", ge=0, le=0, param=Param("USE", 0, 0))
    use2: int = spec(0, "", f"Compass 2 used for yaw: {_NONE}", ge=0, le=0, param=Param("USE2", 0, 0))
    use3: int = spec(0, "", f"Compass 3 used for yaw: {_NONE}", ge=0, le=0, param=Param("USE3", 0, 0))

    def __post_init__(self) -> None:
        check_fields(self, "compass")
