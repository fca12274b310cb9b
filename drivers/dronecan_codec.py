"""DroneCAN messages of the thruster bus, to and from python-can frames (pure: no bus here).

Carried on the bus:

- ``uavcan.equipment.esc.RawCommand`` (data type id 1030): ``int14[<=20] cmd``, one value per
  ESC in [-8191, 8191] (ArduPilot scales a reversible output as ``8191 * u``, u in [-1, 1]);
- ``uavcan.equipment.esc.Status`` (1034): one ESC's feedback, 14 bytes, so always a
  multi-frame transfer on classic CAN;
- ``uavcan.protocol.NodeStatus`` (341): every node's 1 Hz heartbeat;
- ``uavcan.equipment.power.BatteryInfo`` (1092): a power module's battery report
  (voltage, current, state of charge, remaining energy), what ArduPilot reads with
  ``BATT_MONITOR = 8`` (DroneCAN-BatteryInfo);
- ``usv.actuator.GeneralisedForceCommand`` (20310, this project's vendor-specific type,
  ``drivers/dsdl/usv/``): ``float64 surge_N, yaw_Nm`` for a vessel whose actuator is ideal
  (the paper's plant has no thrusters: tau enters eq (4) directly).

``received_*`` (end of the file) give the decoded message a receiver gets from the frames of
the matching ``encode_*``, without the frames: the same checks and clamps, floats through
the same float16/float64 conversions of ``dronecan``. An in-process run carries them
(``tools/loopback.py``); the tests compare each with :class:`Decoder` on real frames.

Serialisation, the 29-bit CAN id, the tail bytes, the frame split and the multi-frame transfer
CRC all come from the ``dronecan`` package: its DSDL types and ``dronecan.transport.Transfer``
(``to_frames`` / ``from_frames``) and its CRC-16-CCITT seeded with the data type's signature
(``dronecan.dsdl.common.crc16_from_bytes``, ``base_crc``). Nothing is hand-packed here.

:class:`Decoder` is the receiving state machine (the part ``dronecan``'s own ``Node`` does
not offer without a bus and a clock of its own, and which there raises on bad input): it
reassembles transfers per (source node id, data type id), checks the tail bytes, toggle bits,
frame lengths, payload length and CRC, and never raises; every frame it is fed is counted in
exactly one of :data:`FRAME_DISPOSITIONS` of ``decoder.stats``.

Speed (the encoders and ``Decoder.feed`` are on the lockstep critical path): dronecan's
serialiser works on strings of bits and builds a tree of value objects per message, so
this module reuses those objects instead of building new ones per call. Encoding keeps
one dronecan value per type (per thread) and only re-sets the fields that changed, then
lets dronecan serialise it (``_pack``, the call ``Transfer`` itself makes) and frame it
(``Transfer.to_frames`` on a reused ``Transfer``); RawCommand payloads are memoised by
their clamped values. Decoding validates the frames here (as before) and deserialises
the payload with dronecan's ``_unpack`` into a reused value (exactly the step
``Transfer.from_frames`` ends with, without its repeated header, tail and CRC checks);
results are memoised by payload bytes. The multi-frame transfer CRC is CRC-16-CCITT
seeded with the type's ``base_crc`` (``fastcrc`` when available, the C implementation
pymavlink already depends on; dronecan's ``crc16_from_bytes`` otherwise). The tests
check all of this against dronecan's own encoder and decoder.
"""

from __future__ import annotations

import math
import struct
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal, NamedTuple, Sequence

import can
import dronecan
from dronecan.dsdl import ArrayType, CompoundType, PrimitiveType, parse_namespaces
from dronecan.dsdl.common import crc16_from_bytes
from dronecan.transport import CompoundValue, Transfer, bits_from_bytes, bytes_from_bits, cast

try:  # the C CRC-16 that pymavlink depends on; same polynomial, init, no reflection
    from fastcrc.crc16 import ibm_3740 as _fast_crc16_ccitt
except Exception:  # noqa: BLE001 - optional speed-up only
    _fast_crc16_ccitt = None

# Transfer priorities (libcanard's names; 0 is the most urgent, 31 the least).
PRIORITY_HIGHEST = 0
PRIORITY_HIGH = 8
PRIORITY_MEDIUM = 16
PRIORITY_LOW = 24
PRIORITY_LOWEST = 31

#: ArduPilot publishes RawCommand one above HIGH so that it wins over actuator arrays.
DEFAULT_RAW_COMMAND_PRIORITY = PRIORITY_HIGH - 1
DEFAULT_ESC_STATUS_PRIORITY = PRIORITY_MEDIUM
DEFAULT_NODE_STATUS_PRIORITY = PRIORITY_LOW
DEFAULT_BATTERY_INFO_PRIORITY = PRIORITY_MEDIUM

RAW_COMMAND_MAX = 8191
"""Largest magnitude sent in a RawCommand (int14 could carry -8192; it is never sent)."""
RAW_COMMAND_MAX_ESCS = 20

_RAW_COMMAND = dronecan.uavcan.equipment.esc.RawCommand
_ESC_STATUS = dronecan.uavcan.equipment.esc.Status
_NODE_STATUS = dronecan.uavcan.protocol.NodeStatus
_BATTERY_INFO = dronecan.uavcan.equipment.power.BatteryInfo


def _vendor_type(full_name: str) -> CompoundType:
    """One of this project's DSDL types (``drivers/dsdl/usv``), parsed with dronecan's own
    parser and given its transfer CRC and value constructor as ``dronecan.load_dsdl`` does
    (without replacing dronecan's global namespace)."""
    root = Path(__file__).resolve().parent / "dsdl" / "usv"
    dtype = next(t for t in parse_namespaces([str(root)]) if t.full_name == full_name)
    dtype.base_crc = crc16_from_bytes(struct.pack("<Q", dtype.get_data_type_signature()))
    dtype._instantiate = lambda *args, **kwargs: CompoundValue(dtype, *args, **kwargs)
    return dtype


_FORCE_COMMAND = _vendor_type("usv.actuator.GeneralisedForceCommand")

RAW_COMMAND_DTID: int = _RAW_COMMAND.default_dtid
ESC_STATUS_DTID: int = _ESC_STATUS.default_dtid
NODE_STATUS_DTID: int = _NODE_STATUS.default_dtid
BATTERY_INFO_DTID: int = _BATTERY_INFO.default_dtid
FORCE_COMMAND_DTID: int = _FORCE_COMMAND.default_dtid
#: the data types :class:`Decoder` decodes (any other frame it counts and drops)
DECODED_DTIDS = (RAW_COMMAND_DTID, ESC_STATUS_DTID, NODE_STATUS_DTID, BATTERY_INFO_DTID, FORCE_COMMAND_DTID)


def message_filters(dtids) -> list[dict]:
    """python-can receive filters (``bus.set_filters``) that pass only message frames of
    these data types, from any node: what a reader that decodes only them needs to see. A
    DroneCAN message frame's 29-bit id is priority (5) | data type id (16) | service flag
    (1) | source node (7): the mask keeps the type and the flag (0, a message). SocketCAN
    applies them in the kernel; python-can's own interfaces (virtual, udp_multicast) before
    a frame is returned; a remote (python-can-remote) client ignores them."""
    return [{"can_id": (int(d) & 0xFFFF) << 8, "can_mask": (0xFFFF << 8) | 0x80, "extended": True}
            for d in sorted(set(dtids))]


#: BatteryInfo.status_flags bits (DSDL constants).
_BATTERY_CONSTANTS = {c.name: int(c.value) for c in _BATTERY_INFO.constants}
BATTERY_STATUS_FLAG_IN_USE = _BATTERY_CONSTANTS["STATUS_FLAG_IN_USE"]
BATTERY_STATUS_FLAG_OVERLOAD = _BATTERY_CONSTANTS["STATUS_FLAG_OVERLOAD"]
BATTERY_STATE_OF_HEALTH_UNKNOWN = _BATTERY_CONSTANTS["STATE_OF_HEALTH_UNKNOWN"]

# NodeStatus constants, from the DSDL.
HEALTH_OK = 0
HEALTH_WARNING = 1
HEALTH_ERROR = 2
HEALTH_CRITICAL = 3
MODE_OPERATIONAL = 0
MODE_INITIALIZATION = 1
MODE_MAINTENANCE = 2
MODE_SOFTWARE_UPDATE = 3
MODE_OFFLINE = 7

_CLASSIC_CAN_MAX_DLC = 8

#: Every frame fed to a :class:`Decoder` is counted in exactly one of these.
FRAME_DISPOSITIONS = (
    "decoded",  # the frame completed a transfer that was returned
    "buffered",  # the frame was kept as part of a transfer not yet complete
    "not_a_message",  # not a can.Message at all
    "error_frame",
    "remote_frame",
    "standard_id",  # 11-bit id: not DroneCAN
    "fd_frame",  # CAN FD: this bus is classic CAN
    "malformed",  # bad DLC / data length / id range, or a short frame inside a transfer
    "service_frame",  # DroneCAN service request/response: not carried here
    "anonymous",  # source node id 0
    "unknown_type",  # a message data type id this codec does not decode
    "bad_toggle",  # toggle bit out of sequence (or set on a start frame)
    "unexpected_frame",  # a continuation with no transfer in progress or another transfer id / CAN id
    "too_long",  # a transfer grew past the largest payload of its type
    "crc_error",  # the last frame of a multi-frame transfer whose CRC did not match
    "bad_length",  # a complete payload whose length no value of the type serialises to
    "deserialize_error",  # dronecan could not deserialise the payload
    "internal_error",  # a bug: an exception inside the decoder (still swallowed)
)
#: Further counters: events on partial transfers, not frames.
EVENT_COUNTERS = (
    "frames",  # every call to feed()
    "transfers",  # decoded transfers (messages returned)
    "expired",  # partial transfers dropped because no frame came for transfer_timeout_s
    "restarted",  # partial transfers dropped because a new start frame arrived for their key
)


def _as_int(name: str, value: Any) -> int:
    """``value`` as an int (ints and numpy integers; not bools, not floats), else ValueError."""
    if isinstance(value, bool) or not (isinstance(value, int) or _is_integral(value)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


def _check_int(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in [low, high], or ValueError naming ``name``."""
    value = _as_int(name, value)
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
    return value


def _is_integral(value: Any) -> bool:
    """True for integer-like numbers such as numpy integers."""
    try:
        return hasattr(value, "__index__") and int(value) == value
    except (TypeError, ValueError):
        return False


def _finite_float(name: str, value: Any) -> float:
    try:
        value_f = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value_f):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value_f


def _clamped_int(name: str, value: Any, low: int, high: int) -> int:
    """A finite number rounded to the nearest int and saturated to [low, high]."""
    value_f = _finite_float(name, value)
    return max(low, min(high, int(round(value_f))))


def transfer_crc(payload: bytes | bytearray, base_crc: int) -> int:
    """The multi-frame transfer CRC: CRC-16-CCITT of ``payload`` seeded with ``base_crc``.

    Equal to dronecan's ``crc16_from_bytes(payload, initial=base_crc)`` (the tests check it).
    """
    if _fast_crc16_ccitt is not None:
        return _fast_crc16_ccitt(bytes(payload), base_crc)
    return crc16_from_bytes(bytes(payload), initial=base_crc)


def _header_int(name: str, value: Any, low: int, high: int) -> int:
    """:func:`_check_int`, with the common case (a plain int in range) first."""
    if type(value) is int and low <= value <= high:
        return value
    return _check_int(name, value, low, high)


class _Scratch(threading.local):
    """Per-thread reusable dronecan objects of the encoders (dronecan values are mutable)."""

    def __init__(self) -> None:
        # a message transfer on classic CAN; _frames sets the rest before each to_frames()
        self.transfer = Transfer(service_not_message=False, canfd=False)
        self.raw: dict[int, tuple[Any, Any, list[int]]] = {}  # n -> (value, its cmd array, last cmd)
        self.status: dict[int, tuple[Any, dict[str, Any]]] = {}  # esc_index -> (value, last fields)
        self.node: tuple[Any, dict[str, Any]] | None = None


_scratch = _Scratch()

#: Clamped RawCommand values -> payload bytes (as dronecan serialised them); bounded.
_RAW_PAYLOAD_MEMO: dict[tuple[int, ...], bytes] = {}
_MEMO_MAX = 4096

_RAW_COMMAND_CRC: int = _RAW_COMMAND.base_crc
_ESC_STATUS_CRC: int = _ESC_STATUS.base_crc
_NODE_STATUS_CRC: int = _NODE_STATUS.base_crc
_RAW_COMMAND_SIGNATURE: int = _RAW_COMMAND.get_data_type_signature()
_ESC_STATUS_SIGNATURE: int = _ESC_STATUS.get_data_type_signature()
_NODE_STATUS_SIGNATURE: int = _NODE_STATUS.get_data_type_signature()
_BATTERY_INFO_SIGNATURE: int = _BATTERY_INFO.get_data_type_signature()


def _serialize(value: Any) -> bytes:
    """dronecan's payload bytes of ``value``: what ``Transfer(payload=value)`` computes
    (tail array optimisation on, as on classic CAN; padded to whole bytes)."""
    return bytes(bytes_from_bits(value._pack(tao=True)))


def _set_fields(value: Any, last: dict[str, Any], fields: tuple[tuple[str, Any, Any], ...]) -> None:
    """Set ``(name, value, key)`` fields on a reused dronecan value, skipping those whose
    ``key`` equals the one last set (their serialised bits are already there)."""
    for name, v, key in fields:
        if last.get(name, _UNSET) != key:
            last.pop(name, None)
            setattr(value, name, v)
            last[name] = key


_UNSET = object()


def _float_key(v: float) -> tuple[float, float]:
    """A float's identity for the skip test: -0.0 and 0.0 serialise differently."""
    return (v, math.copysign(1.0, v))


def _frames(payload: bytes, dtid: int, signature: int, base_crc: int,
            source_node_id: Any, transfer_id: Any, priority: Any) -> list[can.Message]:
    """Check the header fields, frame ``payload`` with dronecan's ``Transfer.to_frames``."""
    source_node_id = _header_int("source_node_id", source_node_id, 1, 127)
    transfer_id = _header_int("transfer_id", transfer_id, 0, 31)
    priority = _header_int("priority", priority, 0, 31)
    transfer = _scratch.transfer
    transfer.transfer_id = transfer_id
    transfer.source_node_id = source_node_id
    transfer.transfer_priority = priority
    transfer.payload = payload
    transfer.data_type_id = dtid
    transfer.data_type_signature = signature
    transfer.data_type_crc = base_crc
    # Frame.bytes is a fresh bytearray per frame: can.Message keeps it as its data.
    return [
        can.Message(arbitration_id=frame.message_id, data=frame.bytes, is_extended_id=True, is_fd=False)
        for frame in transfer.to_frames()
    ]


def _raw_command_payload(clamped: tuple[int, ...]) -> bytes:
    """dronecan's RawCommand payload for already clamped ints (memoised)."""
    payload = _RAW_PAYLOAD_MEMO.get(clamped)
    if payload is not None:
        return payload
    n = len(clamped)
    entry = _scratch.raw.get(n)
    if entry is None:
        value = _RAW_COMMAND(cmd=[0] * n)
        entry = (value, value.cmd, [0] * n)
        _scratch.raw[n] = entry
    value, array, last = entry
    try:
        for i, c in enumerate(clamped):
            if c != last[i]:
                array[i] = c
                last[i] = c
        payload = _serialize(value)
    except BaseException:
        del _scratch.raw[n]  # in an unknown state: start afresh next time
        raise
    if len(_RAW_PAYLOAD_MEMO) >= _MEMO_MAX:
        _RAW_PAYLOAD_MEMO.clear()
    _RAW_PAYLOAD_MEMO[clamped] = payload
    return payload


def encode_raw_command(
    cmds: Sequence[float],
    source_node_id: int,
    transfer_id: int,
    priority: int = DEFAULT_RAW_COMMAND_PRIORITY,
) -> list[can.Message]:
    """Frames of one ``uavcan.equipment.esc.RawCommand`` transfer.

    ``cmds`` has one value per ESC (1 to 20), each rounded and saturated to
    [-8191, 8191]; a non-finite value raises ValueError. Up to 4 ESCs fit one frame; more
    make a multi-frame transfer (with the transfer CRC in front).
    """
    payload = _raw_command_payload(_raw_command_values(cmds))
    return _frames(payload, RAW_COMMAND_DTID, _RAW_COMMAND_SIGNATURE, _RAW_COMMAND_CRC,
                   source_node_id, transfer_id, priority)


def _raw_command_values(cmds: Sequence[float]) -> tuple[int, ...]:
    """The RawCommand values ``encode_raw_command`` sends for ``cmds`` (rounded, saturated)."""
    try:
        values = list(cmds)
    except TypeError:
        raise ValueError(f"cmds must be a sequence of numbers, got {cmds!r}") from None
    if not 1 <= len(values) <= RAW_COMMAND_MAX_ESCS:
        raise ValueError(f"cmds must have 1 to {RAW_COMMAND_MAX_ESCS} values, got {len(values)}")
    clamped = []
    isfinite = math.isfinite
    for i, v in enumerate(values):  # _clamped_int(f"cmds[{i}]", v, -8191, 8191), inlined
        if type(v) is int and -RAW_COMMAND_MAX <= v <= RAW_COMMAND_MAX:   # the allocator's
            clamped.append(v)
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"cmds[{i}] must be a number, got {v!r}") from None
        if not isfinite(f):
            raise ValueError(f"cmds[{i}] must be finite, got {v!r}")
        clamped.append(RAW_COMMAND_MAX if f >= RAW_COMMAND_MAX else
                       -RAW_COMMAND_MAX if f <= -RAW_COMMAND_MAX else round(f))
    return tuple(clamped)


def encode_esc_status(
    esc_index: int,
    rpm: float,
    voltage: float,
    current: float,
    temperature_K: float,
    power_rating_pct: float,
    error_count: int,
    source_node_id: int,
    transfer_id: int,
    priority: int = DEFAULT_ESC_STATUS_PRIORITY,
) -> list[can.Message]:
    """Frames of one ``uavcan.equipment.esc.Status`` transfer (always 3 frames).

    Units: ``rpm`` in rev/min (int18, saturated to [-131072, 131071]), ``voltage`` in V,
    ``current`` in A, ``temperature_K`` in kelvin (float16 each: about 3 significant digits,
    saturated to +-65504), ``power_rating_pct`` in percent (uint7, saturated to [0, 127]),
    ``error_count`` (uint32, saturated). ``esc_index`` is 0..31. Non-finite values raise.
    """
    esc_index, error_count_i, voltage_f, current_f, temperature_f, rpm_i, pct_i = _esc_status_values(
        esc_index, rpm, voltage, current, temperature_K, power_rating_pct, error_count)
    entry = _scratch.status.get(esc_index)
    if entry is None:
        entry = (_ESC_STATUS(), {})
        _scratch.status[esc_index] = entry
    value, last = entry
    try:
        _set_fields(value, last, (
            ("error_count", error_count_i, error_count_i),
            ("voltage", voltage_f, _float_key(voltage_f)),
            ("current", current_f, _float_key(current_f)),
            ("temperature", temperature_f, _float_key(temperature_f)),
            ("rpm", rpm_i, rpm_i),
            ("power_rating_pct", pct_i, pct_i),
            ("esc_index", esc_index, esc_index),
        ))
        payload = _serialize(value)
    except BaseException:
        del _scratch.status[esc_index]
        raise
    return _frames(payload, ESC_STATUS_DTID, _ESC_STATUS_SIGNATURE, _ESC_STATUS_CRC,
                   source_node_id, transfer_id, priority)


def _esc_status_values(esc_index: int, rpm: float, voltage: float, current: float, temperature_K: float,
                       power_rating_pct: float, error_count: int) -> tuple[int, int, float, float, float, int, int]:
    """``encode_esc_status``'s checked and saturated fields: ``(esc_index, error_count,
    voltage, current, temperature_K, rpm, power_rating_pct)``."""
    esc_index = _check_int("esc_index", esc_index, 0, 31)
    # validated in the order of the fields' keyword arguments before (the first bad one raises)
    error_count_i = max(0, min(0xFFFFFFFF, _as_int("error_count", error_count)))
    voltage_f = _finite_float("voltage", voltage)
    current_f = _finite_float("current", current)
    temperature_f = _finite_float("temperature_K", temperature_K)
    rpm_i = _clamped_int("rpm", rpm, -(1 << 17), (1 << 17) - 1)
    pct_i = _clamped_int("power_rating_pct", power_rating_pct, 0, 127)
    return esc_index, error_count_i, voltage_f, current_f, temperature_f, rpm_i, pct_i


def encode_node_status(
    uptime_sec: int,
    health: int,
    mode: int,
    vendor_specific_status_code: int,
    source_node_id: int,
    transfer_id: int,
    sub_mode: int = 0,
    priority: int = DEFAULT_NODE_STATUS_PRIORITY,
) -> list[can.Message]:
    """Frames of one ``uavcan.protocol.NodeStatus`` transfer (a single frame).

    ``uptime_sec`` in seconds (uint32, saturated), ``health`` 0..3 (HEALTH_*), ``mode`` 0..7
    (MODE_*), ``sub_mode`` 0..7, ``vendor_specific_status_code`` 0..65535.
    """
    uptime_sec, health, mode, sub_mode, vendor = _node_status_values(uptime_sec, health, mode,
                                                                     vendor_specific_status_code, sub_mode)
    entry = _scratch.node
    if entry is None:
        entry = _scratch.node = (_NODE_STATUS(), {})
    value, last = entry
    try:
        _set_fields(value, last, (
            ("uptime_sec", uptime_sec, uptime_sec),
            ("health", health, health),
            ("mode", mode, mode),
            ("sub_mode", sub_mode, sub_mode),
            ("vendor_specific_status_code", vendor, vendor),
        ))
        payload = _serialize(value)
    except BaseException:
        _scratch.node = None
        raise
    return _frames(payload, NODE_STATUS_DTID, _NODE_STATUS_SIGNATURE, _NODE_STATUS_CRC,
                   source_node_id, transfer_id, priority)


def _node_status_values(uptime_sec: int, health: int, mode: int, vendor_specific_status_code: int,
                        sub_mode: int) -> tuple[int, int, int, int, int]:
    """``encode_node_status``'s checked fields: ``(uptime_sec, health, mode, sub_mode, vendor)``."""
    uptime_sec = _as_int("uptime_sec", uptime_sec)
    if uptime_sec < 0:
        raise ValueError(f"uptime_sec must be >= 0, got {uptime_sec}")
    uptime_sec = min(0xFFFFFFFF, uptime_sec)
    health = _check_int("health", health, 0, 3)
    mode = _check_int("mode", mode, 0, 7)
    sub_mode = _check_int("sub_mode", sub_mode, 0, 7)
    vendor = _check_int("vendor_specific_status_code", vendor_specific_status_code, 0, 0xFFFF)
    return uptime_sec, health, mode, sub_mode, vendor


def encode_battery_info(
    voltage_V: float,
    current_A: float,
    temperature_K: float,
    remaining_capacity_Wh: float,
    full_charge_capacity_Wh: float,
    state_of_charge_pct: float,
    status_flags: int,
    battery_id: int,
    model_instance_id: int,
    source_node_id: int,
    transfer_id: int,
    average_power_10sec_W: float = 0.0,
    state_of_health_pct: int = BATTERY_STATE_OF_HEALTH_UNKNOWN,
    model_name: str = "",
    priority: int = DEFAULT_BATTERY_INFO_PRIORITY,
) -> list[can.Message]:
    """Frames of one ``uavcan.equipment.power.BatteryInfo`` transfer (multi-frame).

    Floats are float16 on the wire (about 3 significant digits); ``state_of_charge_pct``
    is rounded and saturated to 0..100 (uint7), ``state_of_health_pct`` 0..127 (127: unknown,
    the DSDL's), ``status_flags`` a uint11 of ``BATTERY_STATUS_FLAG_*``, ``battery_id``
    uint8, ``model_instance_id`` uint32, ``model_name`` at most 31 ASCII bytes.
    ``hours_to_full_charge`` is 0 (not charging). Non-finite values raise.
    """
    floats, soc, flags, health, bid, instance, name = _battery_info_values(
        voltage_V, current_A, temperature_K, remaining_capacity_Wh, full_charge_capacity_Wh, state_of_charge_pct,
        status_flags, battery_id, model_instance_id, average_power_10sec_W, state_of_health_pct, model_name)
    value = _BATTERY_INFO(
        temperature=floats["temperature_K"], voltage=floats["voltage_V"], current=floats["current_A"],
        average_power_10sec=floats["average_power_10sec_W"], remaining_capacity_wh=floats["remaining_capacity_Wh"],
        full_charge_capacity_wh=floats["full_charge_capacity_Wh"], hours_to_full_charge=0.0, status_flags=flags,
        state_of_health_pct=health, state_of_charge_pct=soc, state_of_charge_pct_stdev=0, battery_id=bid,
        model_instance_id=instance, model_name=list(name))
    return _frames(_serialize(value), BATTERY_INFO_DTID, _BATTERY_INFO_SIGNATURE, _BATTERY_INFO.base_crc,
                   source_node_id, transfer_id, priority)


def _battery_info_values(voltage_V: float, current_A: float, temperature_K: float, remaining_capacity_Wh: float,
                         full_charge_capacity_Wh: float, state_of_charge_pct: float, status_flags: int,
                         battery_id: int, model_instance_id: int, average_power_10sec_W: float,
                         state_of_health_pct: int, model_name: str) -> tuple:
    """``encode_battery_info``'s checked fields: ``(floats by name, soc, flags, health,
    battery_id, model_instance_id, model_name bytes)``."""
    floats = {name: _finite_float(name, v) for name, v in (
        ("voltage_V", voltage_V), ("current_A", current_A), ("temperature_K", temperature_K),
        ("remaining_capacity_Wh", remaining_capacity_Wh), ("full_charge_capacity_Wh", full_charge_capacity_Wh),
        ("average_power_10sec_W", average_power_10sec_W))}
    soc = _clamped_int("state_of_charge_pct", state_of_charge_pct, 0, 100)
    flags = _check_int("status_flags", status_flags, 0, 0x7FF)
    health = _check_int("state_of_health_pct", state_of_health_pct, 0, 127)
    bid = _check_int("battery_id", battery_id, 0, 255)
    instance = _check_int("model_instance_id", model_instance_id, 0, 0xFFFFFFFF)
    name = model_name.encode("ascii")
    if len(name) > 31:
        raise ValueError(f"model_name must be at most 31 bytes, got {len(name)}")
    return floats, soc, flags, health, bid, instance, name


def encode_generalised_force_command(
    surge_N: float,
    yaw_Nm: float,
    source_node_id: int,
    transfer_id: int,
    priority: int = DEFAULT_RAW_COMMAND_PRIORITY,
) -> list[can.Message]:
    """Frames of one ``usv.actuator.GeneralisedForceCommand`` transfer (two float64: three
    frames). Non-finite values raise."""
    value = _FORCE_COMMAND(surge_N=_finite_float("surge_N", surge_N), yaw_Nm=_finite_float("yaw_Nm", yaw_Nm))
    return _frames(_serialize(value), FORCE_COMMAND_DTID, _FORCE_COMMAND.get_data_type_signature(),
                   _FORCE_COMMAND.base_crc, source_node_id, transfer_id, priority)


class TransferIdCounter:
    """The 5-bit transfer id sequence a publishing node keeps per message type."""

    def __init__(self) -> None:
        self._next_by_dtid: dict[int, int] = {}

    def next(self, data_type_id: int) -> int:
        """The transfer id to use now for ``data_type_id``; the next call gets the following one."""
        transfer_id = self._next_by_dtid.get(data_type_id, 0)
        self._next_by_dtid[data_type_id] = (transfer_id + 1) & 0x1F
        return transfer_id


# ---------------------------------------------------------------------------------------------
# Decoding


@dataclass(frozen=True, kw_only=True)
class DecodedMessage:
    """What every decoded transfer carries; see the subclasses for the payloads."""

    source_node_id: int
    transfer_id: int
    priority: int
    timestamp_s: float
    """Timestamp of the frame that completed the transfer (``can.Message.timestamp``)."""


@dataclass(frozen=True, kw_only=True)
class RawCommand(DecodedMessage):
    """``uavcan.equipment.esc.RawCommand``: one int14 per ESC (-8192 is passed on as is)."""

    kind: Literal["raw_command"] = field(default="raw_command", init=False)
    cmd: tuple[int, ...]


@dataclass(frozen=True, kw_only=True)
class EscStatus(DecodedMessage):
    """``uavcan.equipment.esc.Status``; float fields carry float16 precision."""

    kind: Literal["esc_status"] = field(default="esc_status", init=False)
    esc_index: int
    rpm: int
    voltage: float
    """Volt."""
    current: float
    """Ampere."""
    temperature_K: float
    power_rating_pct: int
    error_count: int


@dataclass(frozen=True, kw_only=True)
class NodeStatus(DecodedMessage):
    """``uavcan.protocol.NodeStatus``."""

    kind: Literal["node_status"] = field(default="node_status", init=False)
    uptime_sec: int
    health: int
    mode: int
    sub_mode: int
    vendor_specific_status_code: int


@dataclass(frozen=True, kw_only=True)
class BatteryInfo(DecodedMessage):
    """``uavcan.equipment.power.BatteryInfo``; float fields carry float16 precision."""

    kind: Literal["battery_info"] = field(default="battery_info", init=False)
    voltage_V: float
    current_A: float
    temperature_K: float
    average_power_10sec_W: float
    remaining_capacity_Wh: float
    full_charge_capacity_Wh: float
    status_flags: int
    state_of_health_pct: int
    state_of_charge_pct: int
    battery_id: int
    model_instance_id: int
    model_name: str


@dataclass(frozen=True, kw_only=True)
class GeneralisedForceCommand(DecodedMessage):
    """``usv.actuator.GeneralisedForceCommand``: the forces an ideal actuator applies."""

    kind: Literal["force_command"] = field(default="force_command", init=False)
    surge_N: float
    yaw_Nm: float

    @property
    def cmd(self) -> tuple[float, float]:
        """``(surge_N, yaw_Nm)``: the command an actuator obeys, as ``RawCommand.cmd``."""
        return (self.surge_N, self.yaw_Nm)


def _valid_payload_lengths(dtype: CompoundType) -> frozenset[int]:
    """Byte lengths that some value of ``dtype`` serialises to (tail array optimisation on).

    For a message ending in a dynamic array of items of at least 8 bits, dronecan (like
    libcanard) drops the array's length prefix and the receiver infers the count from the
    payload length; so only the lengths ceil((fixed + n * item) / 8) are valid.
    """
    fields = list(dtype.fields)
    last = fields[-1].type if fields else None
    if (
        isinstance(last, ArrayType)
        and last.mode == ArrayType.MODE_DYNAMIC
        and isinstance(last.value_type, PrimitiveType)
        and last.value_type.get_min_bitlen() >= 8
    ):
        fixed_bits = 0
        for f in fields[:-1]:
            if f.type.get_min_bitlen() != f.type.get_max_bitlen():
                raise ValueError(f"{dtype.full_name}: variable-size field {f.name} before the tail array")
            fixed_bits += f.type.get_max_bitlen()
        item_bits = last.value_type.bitlen
        return frozenset((fixed_bits + n * item_bits + 7) // 8 for n in range(last.max_size + 1))
    low_bytes = (dtype.get_min_bitlen() + 7) // 8
    high_bytes = (dtype.get_max_bitlen() + 7) // 8
    return frozenset(range(low_bytes, high_bytes + 1))


def _raw_command_fields(value: Any) -> dict[str, Any]:
    return {"cmd": tuple(map(int, value.cmd))}


def _esc_status_fields(value: Any) -> dict[str, Any]:
    return {
        "esc_index": int(value.esc_index),
        "rpm": int(value.rpm),
        "voltage": float(value.voltage),
        "current": float(value.current),
        "temperature_K": float(value.temperature),
        "power_rating_pct": int(value.power_rating_pct),
        "error_count": int(value.error_count),
    }


def _force_command_fields(value: Any) -> dict[str, Any]:
    return {"surge_N": float(value.surge_N), "yaw_Nm": float(value.yaw_Nm)}


def _node_status_fields(value: Any) -> dict[str, Any]:
    return {
        "uptime_sec": int(value.uptime_sec),
        "health": int(value.health),
        "mode": int(value.mode),
        "sub_mode": int(value.sub_mode),
        "vendor_specific_status_code": int(value.vendor_specific_status_code),
    }


def _battery_info_fields(value: Any) -> dict[str, Any]:
    return {
        "voltage_V": float(value.voltage), "current_A": float(value.current),
        "temperature_K": float(value.temperature), "average_power_10sec_W": float(value.average_power_10sec),
        "remaining_capacity_Wh": float(value.remaining_capacity_wh),
        "full_charge_capacity_Wh": float(value.full_charge_capacity_wh), "status_flags": int(value.status_flags),
        "state_of_health_pct": int(value.state_of_health_pct), "state_of_charge_pct": int(value.state_of_charge_pct),
        "battery_id": int(value.battery_id), "model_instance_id": int(value.model_instance_id),
        "model_name": bytes(int(b) for b in value.model_name).decode("ascii", "replace"),
    }


class _TypeSpec:
    """One decodable type: its limits, its dronecan deserialiser and a memo of results."""

    __slots__ = ("dtype", "valid_lengths", "max_payload_bytes", "base_crc", "cls", "extract",
                 "_value", "_memo", "_memo_max")

    def __init__(self, dtype: CompoundType, cls: type, extract: Callable[[Any], dict[str, Any]],
                 memo_max: int) -> None:
        self.dtype = dtype
        self.valid_lengths = _valid_payload_lengths(dtype)
        self.max_payload_bytes = max(self.valid_lengths)
        self.base_crc: int = dtype.base_crc
        self.cls = cls
        self.extract = extract
        self._value: Any = None  # a reused dronecan value of dtype
        self._memo: dict[bytes, dict[str, Any]] = {}
        self._memo_max = memo_max  # 0: no memo (payloads that never repeat)

    def fields(self, payload: bytes) -> dict[str, Any]:
        """The message fields dronecan deserialises ``payload`` to (raises if it cannot).

        This is the last step of ``Transfer.from_frames`` (``dtype()._unpack(bits, tao=True)``,
        classic CAN), into a reused value; results are memoised by payload (bounded).
        """
        fields = self._memo.get(payload)
        if fields is not None:
            return fields
        value, self._value = self._value, None  # taken: dropped if _unpack raises midway
        if value is None:
            value = self.dtype()
        value._unpack(bits_from_bytes(payload), True)
        fields = self.extract(value)
        self._value = value
        if self._memo_max > 0:
            if len(self._memo) >= self._memo_max:
                self._memo.clear()
            self._memo[payload] = fields
        return fields


@dataclass
class _PartialTransfer:
    """A multi-frame transfer being reassembled."""

    arbitration_id: int
    transfer_id: int
    next_toggle: int
    crc: int
    payload: bytearray
    last_frame_s: float


class Decoder:
    """Receiving state machine for the thruster bus: frames in, decoded messages out.

    ``feed`` never raises. Reassembly follows the DroneCAN transport rules: a transfer is
    keyed by (source node id, data type id); a start frame (re)starts it; continuation frames
    must carry the same CAN id and transfer id, the alternating toggle bit, and be full
    (8 bytes) unless last; the last frame closes it and the transfer CRC is checked (the
    CRC-16-CCITT dronecan uses, seeded with the type's signature). Like libcanard, a continuation frame
    with the wrong toggle is dropped without dropping the transfer (a duplicate frame does no
    harm).

    Memory is bounded: only the five known types are buffered, at most one partial transfer
    per (node, type) (127 x 5), each at most its type's largest payload; a partial transfer
    with no frame for ``transfer_timeout_s`` is dropped. Time is ``now_s`` when given to
    ``feed``, else the frame's ``timestamp`` (seconds, any clock used consistently).
    """

    def __init__(self, transfer_timeout_s: float = 1.0) -> None:
        if not (isinstance(transfer_timeout_s, (int, float)) and transfer_timeout_s > 0):
            raise ValueError(f"transfer_timeout_s must be > 0, got {transfer_timeout_s!r}")
        self.transfer_timeout_s = float(transfer_timeout_s)
        self._types: dict[int, _TypeSpec] = {
            # memo sizes: commands repeat (saturation, zero); an idle ESC's status repeats;
            # a NodeStatus never does (its uptime counts)
            RAW_COMMAND_DTID: _TypeSpec(_RAW_COMMAND, RawCommand, _raw_command_fields, _MEMO_MAX),
            ESC_STATUS_DTID: _TypeSpec(_ESC_STATUS, EscStatus, _esc_status_fields, 256),
            NODE_STATUS_DTID: _TypeSpec(_NODE_STATUS, NodeStatus, _node_status_fields, 0),
            BATTERY_INFO_DTID: _TypeSpec(_BATTERY_INFO, BatteryInfo, _battery_info_fields, 0),
            FORCE_COMMAND_DTID: _TypeSpec(_FORCE_COMMAND, GeneralisedForceCommand, _force_command_fields, 0),
        }
        self._partials: dict[tuple[int, int], _PartialTransfer] = {}
        self._stats: dict[str, int] = {name: 0 for name in EVENT_COUNTERS + FRAME_DISPOSITIONS}
        #: the last exception behind a ``deserialize_error`` or ``internal_error`` (diagnosis)
        self.last_error: str | None = None

    @property
    def stats(self) -> dict[str, int]:
        """A copy of the counters (:data:`EVENT_COUNTERS` and :data:`FRAME_DISPOSITIONS`)."""
        return dict(self._stats)

    @property
    def pending_transfers(self) -> int:
        """How many multi-frame transfers are being reassembled now."""
        return len(self._partials)

    def reset(self) -> None:
        """Drop partial transfers and zero the counters."""
        self._partials.clear()
        for name in self._stats:
            self._stats[name] = 0

    def expire(self, now_s: float) -> int:
        """Drop partial transfers with no frame for ``transfer_timeout_s``; returns how many."""
        stale = [
            key
            for key, partial in self._partials.items()
            if abs(now_s - partial.last_frame_s) > self.transfer_timeout_s
        ]
        for key in stale:
            del self._partials[key]
        self._stats["expired"] += len(stale)
        return len(stale)

    def feed(self, msg: can.Message, now_s: float | None = None) -> DecodedMessage | None:
        """Take one frame; return the message it completes, else None (and count why)."""
        stats = self._stats
        stats["frames"] += 1
        try:
            disposition, decoded = self._feed(msg, now_s)
        except Exception as exc:  # noqa: BLE001 - the contract is never to raise on input
            self.last_error = f"internal: {type(exc).__name__}: {exc}"
            disposition, decoded = "internal_error", None
        stats[disposition] += 1
        if decoded is not None:
            stats["transfers"] += 1
        return decoded

    def _feed(self, msg: Any, now_s: float | None) -> tuple[str, DecodedMessage | None]:
        if not isinstance(msg, can.Message):
            return "not_a_message", None
        if msg.is_error_frame:
            return "error_frame", None
        if msg.is_remote_frame:
            return "remote_frame", None
        if not msg.is_extended_id:
            return "standard_id", None
        if msg.is_fd:
            return "fd_frame", None
        raw = msg.data
        data = bytes(raw) if raw is not None else b""
        can_id = msg.arbitration_id
        n_data = len(data)
        if not (
            1 <= n_data <= _CLASSIC_CAN_MAX_DLC
            and msg.dlc == n_data
            and isinstance(can_id, int)
            and 0 <= can_id <= 0x1FFFFFFF
        ):
            return "malformed", None

        now = float(msg.timestamp) if now_s is None else float(now_s)
        partials = self._partials
        if partials:
            self.expire(now)

        if can_id & 0x80:
            return "service_frame", None
        source_node_id = can_id & 0x7F
        if source_node_id == 0:
            return "anonymous", None
        dtid = (can_id >> 8) & 0xFFFF
        spec = self._types.get(dtid)
        if spec is None:
            return "unknown_type", None

        tail = data[-1]
        key = (source_node_id, dtid)

        if tail & 0x80:  # start of transfer
            if tail & 0x20:
                return "bad_toggle", None
            if partials and partials.pop(key, None) is not None:
                self._stats["restarted"] += 1
            if tail & 0x40:  # and end: a single-frame transfer
                return self._complete(spec, can_id, tail, data[:-1], msg.timestamp)
            if n_data != _CLASSIC_CAN_MAX_DLC:
                return "malformed", None
            partials[key] = _PartialTransfer(
                arbitration_id=can_id,
                transfer_id=tail & 0x1F,
                next_toggle=1,
                crc=data[0] | (data[1] << 8),
                payload=bytearray(data[2:-1]),
                last_frame_s=now,
            )
            return "buffered", None

        end = tail & 0x40
        partial = partials.get(key)
        if partial is None or partial.transfer_id != tail & 0x1F or partial.arbitration_id != can_id:
            return "unexpected_frame", None
        if (tail >> 5) & 1 != partial.next_toggle:
            return "bad_toggle", None
        if not end and n_data != _CLASSIC_CAN_MAX_DLC:
            del partials[key]
            return "malformed", None
        partial.payload += data[:-1]
        partial.next_toggle ^= 1
        partial.last_frame_s = now
        if len(partial.payload) > spec.max_payload_bytes:
            del partials[key]
            return "too_long", None
        if not end:
            return "buffered", None
        del partials[key]
        payload = bytes(partial.payload)
        if transfer_crc(payload, spec.base_crc) != partial.crc:
            return "crc_error", None
        return self._complete(spec, can_id, tail, payload, msg.timestamp)

    def _complete(
        self, spec: _TypeSpec, can_id: int, tail: int, payload: bytes, timestamp_s: float
    ) -> tuple[str, DecodedMessage | None]:
        """Deserialise a reassembled, checked transfer with dronecan.

        The header fields are those ``Transfer.from_frames`` reads: source node id and
        priority from the CAN id, the transfer id from the tail byte.
        """
        if len(payload) not in spec.valid_lengths:
            return "bad_length", None
        try:
            return "decoded", spec.cls(
                source_node_id=can_id & 0x7F,
                transfer_id=tail & 0x1F,
                priority=(can_id >> 24) & 0x1F,
                timestamp_s=float(timestamp_s),
                **spec.fields(payload),
            )
        except Exception as exc:  # noqa: BLE001 - dronecan raises assorted errors on odd payloads
            self.last_error = f"{spec.cls.__name__}: {type(exc).__name__}: {exc}"
            return "deserialize_error", None


# ---------------------------------------------------------------------------------------------
# Received without frames: what a Decoder returns for the frames of the matching encode_*


_U32 = struct.Struct("=I")
_F32 = struct.Struct("=f")
_F16_MAGIC = _F32.unpack(_U32.pack(15 << 23))[0]
_F16_INFTY_U = 31 << 23
_F16_TO_F32: dict[int, float] = {}


def f16_bits(x: float) -> int:
    """``dronecan.transport.f16_from_f32(x)``, step for step on the same 32-bit words (its
    ``Float32IntegerUnion`` packs them with ``struct``; libuavcan's rounding, ties away from
    zero): the same bits for every input (tests/drivers/test_dronecan_received.py), in a
    fraction of the time."""
    u = _U32.unpack(_F32.pack(x))[0]
    sign = u & 0x80000000
    u ^= sign
    if u >= 0x7F800000:                           # Inf or NaN
        out = 0x7FFF if u > 0x7F800000 else 0x7C00
    else:
        u &= -4096                                # round_mask = ~0xFFF
        u = _U32.unpack(_F32.pack(_F32.unpack(_U32.pack(u))[0] * _F16_MAGIC))[0]
        u += 4096                                 # u -= round_mask
        if u > _F16_INFTY_U:
            u = _F16_INFTY_U
        out = (u >> 13) & 0xFFFF
    return out | (sign >> 16) & 0xFFFF


_F16_SCALE = _F32.unpack(_U32.pack((254 - 15) << 23))[0]
_F16_INF_NAN = _F32.unpack(_U32.pack((127 + 16) << 23))[0]


def f16_value(bits: int) -> float:
    """``dronecan.transport.f32_from_f16(bits)``, step for step on the same 32-bit words
    (memoised: 65536 values at most; every one checked in tests/drivers/test_dronecan_received.py)."""
    v = _F16_TO_F32.get(bits)
    if v is None:
        u = _U32.unpack(_F32.pack(_F32.unpack(_U32.pack((bits & 0x7FFF) << 13))[0] * _F16_SCALE))[0]
        if _F32.unpack(_U32.pack(u))[0] >= _F16_INF_NAN:   # Inf and NaN survive
            u |= 255 << 23
        u |= (bits & 0x8000) << 16
        v = _F16_TO_F32[bits] = _F32.unpack(_U32.pack(u))[0]
    return v


def _float_as(dtype: CompoundType, name: str) -> Callable[[float], float]:
    """The value a float field of ``dtype`` carries: ``dronecan``'s cast and float16/float64
    conversion (``PrimitiveValue.value``'s setter and getter)."""
    ptype = next(f.type for f in dtype.fields if f.name == name)
    if ptype.bitlen == 16:
        lo, hi = ptype.value_range
        if ptype.cast_mode != PrimitiveType.CAST_MODE_SATURATED:
            raise ValueError(f"{dtype.full_name}.{name}: not a saturated float16")
        # cast(): saturated to the value range (NaN passes: its comparisons are false)
        return lambda v: f16_value(f16_bits(hi if v > hi else (lo if v < lo else v)))
    if ptype.bitlen == 64:
        return lambda v: float(cast(v, ptype))
    raise ValueError(f"{dtype.full_name}.{name}: a {ptype.bitlen}-bit float")


_ESC_F16 = tuple(_float_as(_ESC_STATUS, n) for n in ("voltage", "current", "temperature"))
_BATTERY_F16 = {n: _float_as(_BATTERY_INFO, d) for n, d in (
    ("voltage_V", "voltage"), ("current_A", "current"), ("temperature_K", "temperature"),
    ("average_power_10sec_W", "average_power_10sec"), ("remaining_capacity_Wh", "remaining_capacity_wh"),
    ("full_charge_capacity_Wh", "full_charge_capacity_wh"))}
_FORCE_F64 = tuple(_float_as(_FORCE_COMMAND, n) for n in ("surge_N", "yaw_Nm"))


def _header(source_node_id: Any, transfer_id: Any, priority: Any, timestamp_s: float) -> dict[str, Any]:
    return {"source_node_id": _header_int("source_node_id", source_node_id, 1, 127),
            "transfer_id": _header_int("transfer_id", transfer_id, 0, 31),
            "priority": _header_int("priority", priority, 0, 31), "timestamp_s": float(timestamp_s)}


def received_raw_command(cmds: Sequence[float], source_node_id: int, transfer_id: int,
                         priority: int = DEFAULT_RAW_COMMAND_PRIORITY, timestamp_s: float = 0.0) -> RawCommand:
    """The ``RawCommand`` decoded from ``encode_raw_command(cmds, ...)``'s frames."""
    return RawCommand(cmd=_raw_command_values(cmds), **_header(source_node_id, transfer_id, priority, timestamp_s))


def received_generalised_force_command(surge_N: float, yaw_Nm: float, source_node_id: int, transfer_id: int,
                                       priority: int = DEFAULT_RAW_COMMAND_PRIORITY,
                                       timestamp_s: float = 0.0) -> GeneralisedForceCommand:
    """The ``GeneralisedForceCommand`` decoded from ``encode_generalised_force_command``'s frames."""
    fu, fr = _FORCE_F64
    return GeneralisedForceCommand(surge_N=fu(_finite_float("surge_N", surge_N)),
                                   yaw_Nm=fr(_finite_float("yaw_Nm", yaw_Nm)),
                                   **_header(source_node_id, transfer_id, priority, timestamp_s))


def received_esc_status(esc_index: int, rpm: float, voltage: float, current: float, temperature_K: float,
                        power_rating_pct: float, error_count: int, source_node_id: int, transfer_id: int,
                        priority: int = DEFAULT_ESC_STATUS_PRIORITY, timestamp_s: float = 0.0) -> EscStatus:
    """The ``EscStatus`` decoded from ``encode_esc_status(...)``'s frames."""
    idx, errors, v, i, temp, rpm_i, pct = _esc_status_values(esc_index, rpm, voltage, current, temperature_K,
                                                             power_rating_pct, error_count)
    fv, fi, ft = _ESC_F16
    return EscStatus(esc_index=idx, rpm=rpm_i, voltage=fv(v), current=fi(i), temperature_K=ft(temp),
                     power_rating_pct=pct, error_count=errors,
                     **_header(source_node_id, transfer_id, priority, timestamp_s))


def received_node_status(uptime_sec: int, health: int, mode: int, vendor_specific_status_code: int,
                         source_node_id: int, transfer_id: int, sub_mode: int = 0,
                         priority: int = DEFAULT_NODE_STATUS_PRIORITY, timestamp_s: float = 0.0) -> NodeStatus:
    """The ``NodeStatus`` decoded from ``encode_node_status(...)``'s frames."""
    up, health, mode, sub, vendor = _node_status_values(uptime_sec, health, mode, vendor_specific_status_code,
                                                        sub_mode)
    return NodeStatus(uptime_sec=up, health=health, mode=mode, sub_mode=sub, vendor_specific_status_code=vendor,
                      **_header(source_node_id, transfer_id, priority, timestamp_s))


def received_battery_info(voltage_V: float, current_A: float, temperature_K: float, remaining_capacity_Wh: float,
                          full_charge_capacity_Wh: float, state_of_charge_pct: float, status_flags: int,
                          battery_id: int, model_instance_id: int, source_node_id: int, transfer_id: int,
                          average_power_10sec_W: float = 0.0,
                          state_of_health_pct: int = BATTERY_STATE_OF_HEALTH_UNKNOWN, model_name: str = "",
                          priority: int = DEFAULT_BATTERY_INFO_PRIORITY, timestamp_s: float = 0.0) -> BatteryInfo:
    """The ``BatteryInfo`` decoded from ``encode_battery_info(...)``'s frames."""
    floats, soc, flags, health, bid, instance, name = _battery_info_values(
        voltage_V, current_A, temperature_K, remaining_capacity_Wh, full_charge_capacity_Wh, state_of_charge_pct,
        status_flags, battery_id, model_instance_id, average_power_10sec_W, state_of_health_pct, model_name)
    return BatteryInfo(**{k: _BATTERY_F16[k](v) for k, v in floats.items()}, status_flags=flags,
                       state_of_health_pct=health, state_of_charge_pct=soc, battery_id=bid,
                       model_instance_id=instance, model_name=name.decode("ascii", "replace"),
                       **_header(source_node_id, transfer_id, priority, timestamp_s))


# ---------------------------------------------------------------------------------------------
# A transfer to publish, either transport


class Publication(NamedTuple):
    """One transfer a node publishes: its data type id and the arguments of its
    ``encode_*`` / ``received_*`` before ``(source_node_id, transfer_id)`` (then ``kwargs``,
    a mapping or None). A bus sends :func:`frames_of` it, an in-process link hands on
    :func:`received_of` it."""

    dtid: int
    args: tuple
    node_id: int
    kwargs: Any = None


#: data type id -> (encode_*, received_*): the same arguments, the frames or what they decode to
CODECS: dict[int, tuple[Callable[..., Any], Callable[..., Any]]] = {
    RAW_COMMAND_DTID: (encode_raw_command, received_raw_command),
    FORCE_COMMAND_DTID: (encode_generalised_force_command, received_generalised_force_command),
    ESC_STATUS_DTID: (encode_esc_status, received_esc_status),
    NODE_STATUS_DTID: (encode_node_status, received_node_status),
    BATTERY_INFO_DTID: (encode_battery_info, received_battery_info),
}


def frames_of(pub: Publication, transfer_id: int) -> list[can.Message]:
    """The frames of ``pub`` with ``transfer_id``."""
    return CODECS[pub.dtid][0](*pub.args, pub.node_id, transfer_id, **(pub.kwargs or {}))


def received_of(pub: Publication, transfer_id: int) -> DecodedMessage:
    """What a :class:`Decoder` returns for ``frames_of(pub, transfer_id)``."""
    return CODECS[pub.dtid][1](*pub.args, pub.node_id, transfer_id, **(pub.kwargs or {}))
