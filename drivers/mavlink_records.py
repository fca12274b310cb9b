"""MAVLink messages as plain records, with the values a receiver decodes from the wire.

A navigation source (the SITL's sensors, ``sitl/sensors.py``) builds its messages as these
records: named tuples in the field order of the MAVLink definition (pymavlink's
``fieldnames``), plus ``src``, the (system, component) of the sender. They answer what a
decoded pymavlink message answers for the fields read downstream (``get_type()``,
``get_srcSystem()``, ``get_srcComponent()``, ``get_signed()``, ``get_msgId()``, the fields
by name),
so a reader (``autopilot/navigation``) takes either; ``pack(mav)`` packs one with a
pymavlink ``MAVLink`` object as that message (``MavlinkLink.send``/``send_many`` and
pymavlink's own ``send`` call it).

Wire values: a record's integer fields are the integers sent and its float fields are
float32 values (``f32``: the nearest float32, ties to even, as ``struct`` packs ``<f``), so
packing is lossless and a receiver decodes exactly the record's values
(``tests/drivers/test_mavlink_records.py`` checks it over random records). That is why an
in-process run can hand the records themselves to the autopilot (``tools/loopback.py``) and
get the numbers of a run over UDP without packing bytes nothing reads.

``V2_EXTENSION`` (message 248, ``message_type`` >= 32768: a local extension) carries the
ideal full-state navigation source (``STATE_MESSAGE_TYPE``, ``state_payload`` /
``state_values``): the state and sway acceleration as float64, for the paper's full-state
feedback (docs/campaigns.md).
"""

from __future__ import annotations

import struct
from collections import namedtuple
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as _mavlink2

_F32 = struct.Struct("<f")
_pack_f32, _unpack_f32 = _F32.pack, _F32.unpack


def f32(x: float) -> float:
    """``x`` as the float32 a MAVLink ``float`` field carries (raises OverflowError beyond
    its range, as packing would)."""
    return _unpack_f32(_pack_f32(x))[0]


#: the sender the SITL's navigation source is (system 1, MAV_COMP_ID_GPS), as its link sends
SITL_SOURCE = (1, _mavlink2.MAV_COMP_ID_GPS)


class _Record:
    """What every record answers (the part of a pymavlink message its readers use)."""

    __slots__ = ()
    MSGNAME = ""
    MSGID = -1
    _CLASS: Any = None

    def get_type(self) -> str:
        return self.MSGNAME

    def get_msgId(self) -> int:
        return self.MSGID

    def get_fieldnames(self) -> tuple[str, ...]:
        return self._fields[:-1]  # type: ignore[attr-defined]

    def get_srcSystem(self) -> int:
        return self.src[0]  # type: ignore[attr-defined]

    def get_srcComponent(self) -> int:
        return self.src[1]  # type: ignore[attr-defined]

    def get_signed(self) -> bool:
        return False

    def message(self) -> Any:
        """The pymavlink message of these values."""
        return self._CLASS(*self[:-1])  # type: ignore[index]

    def pack(self, mav: Any, force_mavlink1: bool = False) -> bytes:
        """The packet ``mav`` (a pymavlink ``MAVLink``, its ids and sequence) sends for this record."""
        return self.message().pack(mav, force_mavlink1=force_mavlink1)


def _record(name: str, doc: str) -> type:
    """A record class of MAVLink message ``name`` (its fields, then ``src``)."""
    cls = _mavlink2.mavlink_map[getattr(_mavlink2, f"MAVLINK_MSG_ID_{name}")]
    base = namedtuple(f"_{name}", [*cls.fieldnames, "src"], defaults=[SITL_SOURCE])
    return type("".join(p.capitalize() for p in name.split("_")), (_Record, base),
                {"__slots__": (), "__doc__": doc, "MSGNAME": name, "MSGID": cls.id, "_CLASS": cls})


GlobalPositionInt = _record("GLOBAL_POSITION_INT", "lat/lon 1e-7 deg, alt mm, vx/vy/vz cm/s, hdg cdeg")
Attitude = _record("ATTITUDE", "roll/pitch/yaw rad, their rates rad/s (float32)")
HighresImu = _record("HIGHRES_IMU", "accelerations m/s^2, rates rad/s (float32), body axes")
GpsRawInt = _record("GPS_RAW_INT", "the receiver's raw fix")
SystemTime = _record("SYSTEM_TIME", "the source's clock (time_boot_ms): the lockstep tick")
Heartbeat = _record("HEARTBEAT", "the source's 1 Hz heartbeat")
V2Extension = _record("V2_EXTENSION", "a private payload (here: the ideal state, STATE_MESSAGE_TYPE)")

#: V2_EXTENSION.message_type of the ideal full-state navigation message (>= 32768: a local
#: extension, "not checked in to any widely distributed codebase" by the MAVLink rules)
STATE_MESSAGE_TYPE = 0xA517
#: payload: time_usec (uint64), x_m, y_m, psi_rad, u_mps, v_mps, r_radps, v_dot_mps2 (float64)
_STATE = struct.Struct("<Q7d")
_PAYLOAD_LEN = 249


def state_payload(time_usec: int, values: tuple[float, ...]) -> bytes:
    """The V2_EXTENSION payload of one full-state sample (249 bytes, zero padded)."""
    return _STATE.pack(time_usec, *values).ljust(_PAYLOAD_LEN, b"\0")


def state_values(payload: Any) -> tuple:
    """``(time_usec, x_m, y_m, psi_rad, u_mps, v_mps, r_radps, v_dot_mps2)`` of a payload
    (bytes, or the list of ints a decoded message holds)."""
    data = payload if isinstance(payload, (bytes, bytearray)) else bytes(payload[:_STATE.size])
    return _STATE.unpack_from(data)
