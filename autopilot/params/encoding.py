"""Parameter values on the wire: MAVLink parameter types and limits, float32 rounding,
value text, ``param_id`` decoding. Enum values are pymavlink's, not copied.

REAL32 values travel as float32; integer parameters travel **C-cast** (ArduPilot's
encoding: 2 -> 2.0), exact up to 2**24 (docs/parameters.md, "Protocol choices").
"""

from __future__ import annotations

import math
import struct
from decimal import Decimal
from enum import IntEnum
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as _mavlink

#: MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST, for AUTOPILOT_VERSION.capabilities.
PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST = _mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
#: MAV_COMP_ID_ALL.
MAV_COMP_ID_ALL = _mavlink.MAV_COMP_ID_ALL
#: Longest MAVLink parameter id.
PARAM_ID_LEN = 16
#: Largest integer a C-cast float carries exactly.
INT_EXACT_MAX = 2 ** 24
#: PARAM_REQUEST_READ.param_index is an int16: the most parameters addressable by index.
MAX_PARAMS = 32767

FLT_MAX = 3.4028234663852886e38


class ParamType(IntEnum):
    """MAV_PARAM_TYPE values this service holds (the integer ones travel C-cast)."""

    UINT8 = _mavlink.MAV_PARAM_TYPE_UINT8
    INT8 = _mavlink.MAV_PARAM_TYPE_INT8
    UINT16 = _mavlink.MAV_PARAM_TYPE_UINT16
    INT16 = _mavlink.MAV_PARAM_TYPE_INT16
    INT32 = _mavlink.MAV_PARAM_TYPE_INT32
    REAL32 = _mavlink.MAV_PARAM_TYPE_REAL32


INT_LIMITS = {
    ParamType.UINT8: (0, 255),
    ParamType.INT8: (-128, 127),
    ParamType.UINT16: (0, 65535),
    ParamType.INT16: (-32768, 32767),
    ParamType.INT32: (-INT_EXACT_MAX, INT_EXACT_MAX),  # C-cast exact, not the full int32
}


def to_float32(x: float) -> float:
    """``x`` rounded to the nearest float32 (beyond float32's range: +-inf; nan stays)."""
    try:
        return struct.unpack("<f", struct.pack("<f", x))[0]
    except OverflowError:
        return math.copysign(math.inf, x)


def format_value(value: float | int) -> str:
    """A parameter value as text: integers without decimals; a float as the shortest
    decimal that reads back as the same float32, with a decimal point ("4.5", "20.0",
    "1e-07"). MAVProxy's own ``%f`` would write 1e-7 as 0.000000."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    v = float(value)
    if not math.isfinite(v):
        return repr(v)
    target = to_float32(v)
    for digits in range(1, 18):
        text = f"{v:.{digits}g}"
        if to_float32(float(text)) == target:
            break
    if "e" in text and 1e-4 <= abs(v) < 1e16:
        text = format(Decimal(text), "f")  # "2e+01" -> "20"
    if not any(c in text for c in ".en"):
        text += ".0"
    return text


def decode_param_id(raw: Any) -> str | None:
    """A MAVLink ``param_id`` field as text: cut at the first NUL (a 16-character id has
    none), at most 16 characters; ``None`` when it is not text (undecodable bytes, other
    types)."""
    if isinstance(raw, (bytes, bytearray)):
        raw = bytes(raw).split(b"\x00", 1)[0]
        try:
            raw = raw.decode("ascii")
        except UnicodeDecodeError:
            return None
    if not isinstance(raw, str):
        return None
    return raw.split("\x00", 1)[0][:PARAM_ID_LEN]
