"""The parameter service: specs, the table of values in force, the MAVLink parameter
protocol as a pure state machine, and ``.parm`` files.

Four pieces, none of which owns a socket or a clock:

* ``ParamSpec``: one parameter's declaration (MAVLink id, default, range, unit, type,
  description, what changing it resets), validated when it is built.
* ``ParamTable``: the values in force. ``set`` refuses unknown names, non-numbers,
  non-finite and out-of-range values, and non-integers for integer parameters, and
  always says why; a refused value leaves the value in force unchanged. Accepted changes
  are queued for ``pending_changes()``.
* ``ParamService``: PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET in, PARAM_VALUE
  out. ``handle(msg)`` and ``poll(now_s)`` return the messages to send; the caller sends
  them (e.g. ``MavlinkLink.send``, which re-packs them with the link's own ids).
* ``save_params`` / ``load_params``: "NAME VALUE" files as MAVProxy's ``param save`` and
  ``param load`` write and read them; the write is atomic, the read never raises on content.

When changes take effect
------------------------
A PARAM_SET (or a file load) changes the table's value at once, so the PARAM_VALUE reply
carries the value now in force. The control loop applies changes at its next *step
boundary*: between two steps it drains ``table.pending_changes()`` and hands each change
to whatever uses the parameter. What a change resets (an adaptive estimate, an integrator,
a filter) is the caller's decision; ``ParamSpec.reset`` documents it for the reader and is
carried in each ``ParamChange``.

Protocol choices (mavlink.io "Parameter Protocol"; ArduPilot where the spec leaves room)
-------------------------------------------------------------------------------------
* Value encoding: **C-cast**, as ArduPilot does (we present as ArduPilot Rover): an
  integer parameter's ``param_value`` is the float with the integer's *value* (2 -> 2.0),
  not the float whose *bytes* are the integer (the spec's byte-wise encoding, used by PX4).
  MAVProxy decodes byte-wise only when the HEARTBEAT says PX4, and QGroundControl chooses
  by firmware, so the vehicle's AUTOPILOT_VERSION should carry
  ``PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST`` (exported here). A C-cast is exact only up to
  2**24, so integer parameters are limited to [-2**24, 2**24] (checked in ``ParamSpec``).
  An incoming PARAM_SET is read the same way; its ``param_type`` is ignored (the table's
  type decides, as in ArduPilot). A byte-wise encoded integer arrives as a tiny
  non-integral float and is refused, never silently rounded to 0.
* REAL32 values are held as float32 (what the wire carries), so the value in force, the
  PARAM_VALUE and the saved file agree exactly; ranges are compared in float32 too, so the
  float32 nearest to a bound (e.g. 0.1) is inside the range.
* PARAM_REQUEST_LIST starts a stream of every PARAM_VALUE (``param_count`` = table size,
  ``param_index`` 0..N-1, in the specs' order); ``poll(now_s)`` emits it paced by a token
  bucket (``stream_rate_per_s``, default 200/s, at most ``stream_burst_max`` per call), so
  a 50 Hz loop never blocks and the link is not flooded (the spec asks for pauses). A new
  list request restarts the stream at index 0. Values are read when sent.
* PARAM_REQUEST_READ: ``param_index >= 0`` selects by index (the id is then ignored),
  otherwise by id. An unknown id or index gets **no PARAM_VALUE**: the spec has no
  negative answer and says the vehicle should emit a STATUSTEXT; ArduPilot sends nothing.
  We send nothing and return a ``notice`` the caller may send as STATUSTEXT.
* PARAM_SET is always answered with a PARAM_VALUE carrying the value now in force, also
  when the set was refused (the spec's rule); the refusal reason is returned as
  ``notice`` for a STATUSTEXT. An unknown id has no value to report: no PARAM_VALUE,
  only the notice. Replies to READ and SET are sent at once (not paced) and carry the
  parameter's real index.
* Addressing: requests are accepted when ``target_system`` is ours or 0 (broadcast) and
  ``target_component`` is ours or MAV_COMP_ID_ALL (0); anything else is not ours
  (``handled`` False, nothing sent).
* Ids: at most 16 characters; a 16-character id has no terminating NUL on the wire
  (``decode_param_id`` handles str and bytes, with or without NUL padding).

Notices are kept short (STATUSTEXT carries 50 characters) but name the parameter.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import struct
import tempfile
import types
from decimal import Decimal
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Iterable, Iterator, Mapping

#: MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST, for AUTOPILOT_VERSION.capabilities.
PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST = 131072
#: MAV_COMP_ID_ALL.
MAV_COMP_ID_ALL = 0
#: Longest MAVLink parameter id.
PARAM_ID_LEN = 16
#: Largest integer a C-cast float carries exactly.
INT_EXACT_MAX = 2 ** 24
#: PARAM_REQUEST_READ.param_index is an int16: the most parameters addressable by index.
MAX_PARAMS = 32767
#: A parameter file larger than this is refused as not a parameter file.
MAX_FILE_BYTES = 1 << 20

_NAME_RE = re.compile(r"[A-Z][A-Z0-9_]*\Z")
_FLT_MAX = 3.4028234663852886e38


class ParamType(IntEnum):
    """MAV_PARAM_TYPE values this service holds (the integer ones travel C-cast)."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    INT32 = 6
    REAL32 = 9


_INT_LIMITS = {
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


# -- specs -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One parameter. ``name`` is its MAVLink id (1..16 of ``A-Z 0-9 _``, starting with a
    letter); ``min <= default <= max``; ``type`` a ``ParamType`` (REAL32 for real values,
    INT32 for integers, enums and booleans, optionally a smaller integer type); ``unit``
    e.g. "m/s" ("" when dimensionless); ``reset`` says what changing it resets ("" if
    nothing). Integer types take integral bounds and default (stored as ``int``) within
    the type's range, INT32 within +-2**24 (exact as C-cast floats). Raises ``ValueError``
    naming the parameter and the field on a bad spec.
    """

    name: str
    default: float | int
    min: float | int
    max: float | int
    unit: str
    description: str
    type: ParamType = ParamType.REAL32
    reset: str = ""

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name:
            raise ValueError(f"parameter name must be a non-empty string, got {name!r}")
        if len(name) > PARAM_ID_LEN:
            raise ValueError(f"parameter {name!r}: name longer than {PARAM_ID_LEN} characters")
        if not _NAME_RE.match(name):
            raise ValueError(f"parameter {name!r}: name must be A-Z, 0-9, _ starting with a letter")
        try:
            ptype = ParamType(self.type)
        except (ValueError, TypeError):
            raise ValueError(f"parameter {name}: type {self.type!r} is not one of "
                             f"{[t.name for t in ParamType]}") from None
        object.__setattr__(self, "type", ptype)
        for fname in ("unit", "description", "reset"):
            if not isinstance(getattr(self, fname), str):
                raise ValueError(f"parameter {name}: {fname} must be a string")
        if not self.description.strip():
            raise ValueError(f"parameter {name}: description must not be empty")
        values = {}
        for fname in ("default", "min", "max"):
            v = getattr(self, fname)
            if not isinstance(v, numbers.Real):
                raise ValueError(f"parameter {name}: {fname} must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise ValueError(f"parameter {name}: {fname} must be finite, got {v}")
            if ptype is ParamType.REAL32:
                if abs(v) > _FLT_MAX:
                    raise ValueError(f"parameter {name}: {fname} {v} exceeds float32")
            else:
                if not v.is_integer():
                    raise ValueError(f"parameter {name}: {fname} must be an integer for "
                                     f"{ptype.name}, got {v}")
                lo, hi = _INT_LIMITS[ptype]
                if not lo <= v <= hi:
                    raise ValueError(f"parameter {name}: {fname} {int(v)} outside "
                                     f"{ptype.name} range [{lo}, {hi}]")
                v = int(v)
            values[fname] = v
            object.__setattr__(self, fname, v)
        if not values["min"] <= values["max"]:
            raise ValueError(f"parameter {name}: min {values['min']} > max {values['max']}")
        if not values["min"] <= values["default"] <= values["max"]:
            raise ValueError(f"parameter {name}: default {values['default']} outside "
                             f"[{values['min']}, {values['max']}]")

    @property
    def is_integer(self) -> bool:
        return self.type is not ParamType.REAL32


# -- the table -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SetResult:
    """Outcome of ``ParamTable.set``: ``value_in_force`` is the value after the call (the
    old one when refused; ``None`` for an unknown name); ``reason`` is "" when ``ok``."""

    ok: bool
    value_in_force: float | int | None
    reason: str = ""


@dataclass(frozen=True, slots=True)
class ParamChange:
    """A change waiting for the next step boundary: ``old`` was in force at the previous
    drain, ``new`` is in force now; ``reset`` is copied from the spec."""

    name: str
    old: float | int
    new: float | int
    reset: str


class ParamTable:
    """The values in force for a fixed list of ``ParamSpec`` (their order is the MAVLink
    ``param_index``; names unique; at most 32767). Starts at the defaults (REAL32 ones
    rounded to float32). Integer parameters hold ``int``, REAL32 ones ``float``.
    """

    def __init__(self, specs: Iterable[ParamSpec]) -> None:
        self._specs: tuple[ParamSpec, ...] = tuple(specs)
        for s in self._specs:
            if not isinstance(s, ParamSpec):
                raise TypeError(f"ParamTable takes ParamSpec objects, got {type(s).__name__}")
        if len(self._specs) > MAX_PARAMS:
            raise ValueError(f"ParamTable: {len(self._specs)} parameters, at most {MAX_PARAMS}")
        self._index: dict[str, int] = {}
        for i, s in enumerate(self._specs):
            if s.name in self._index:
                raise ValueError(f"ParamTable: parameter {s.name} declared twice")
            self._index[s.name] = i
        self._bounds = tuple(self._bounds_of(s) for s in self._specs)
        self._values: list[float | int] = [self._initial(s) for s in self._specs]
        self._pending: dict[str, ParamChange] = {}

    @staticmethod
    def _bounds_of(s: ParamSpec) -> tuple[float | int, float | int]:
        if s.is_integer:
            return s.min, s.max
        return to_float32(s.min), to_float32(s.max)

    @staticmethod
    def _initial(s: ParamSpec) -> float | int:
        if s.is_integer:
            return s.default
        return min(max(to_float32(s.default), to_float32(s.min)), to_float32(s.max))

    # lookups
    def __len__(self) -> int:
        return len(self._specs)

    def __iter__(self) -> Iterator[str]:
        return (s.name for s in self._specs)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @property
    def specs(self) -> tuple[ParamSpec, ...]:
        return self._specs

    def spec(self, name: str) -> ParamSpec | None:
        i = self._index.get(name) if isinstance(name, str) else None
        return None if i is None else self._specs[i]

    def index_of(self, name: str) -> int | None:
        """The parameter's ``param_index``, ``None`` for an unknown name."""
        return self._index.get(name) if isinstance(name, str) else None

    def by_index(self, index: int) -> ParamSpec | None:
        """The spec at ``param_index`` ``index``, ``None`` when out of range."""
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(self._specs):
            return None
        return self._specs[index]

    def get(self, name: str) -> float | int:
        """The value in force; ``KeyError`` naming the parameter if it is not declared."""
        i = self.index_of(name)
        if i is None:
            raise KeyError(f"unknown parameter {name!r}")
        return self._values[i]

    def snapshot(self) -> Mapping[str, float | int]:
        """All values in force, in index order, as a read-only mapping (a copy)."""
        return types.MappingProxyType({s.name: v for s, v in zip(self._specs, self._values)})

    # changing
    def check(self, name: Any, value: Any) -> tuple[float | int | None, str]:
        """``(value as it would be held, "")`` if ``set(name, value)`` would be accepted,
        else ``(None, reason)``. Changes nothing."""
        i = self.index_of(name)
        if i is None:
            if not isinstance(name, str):
                return None, f"parameter name must be a string, got {type(name).__name__}"
            return None, f"unknown parameter {name[:40]!r}"
        spec = self._specs[i]
        if not isinstance(value, numbers.Real):
            return None, f"{name}: value must be a number, got {type(value).__name__}"
        v = float(value)
        if not math.isfinite(v):
            return None, f"{name}: {v} is not a finite number"
        lo, hi = self._bounds[i]
        unit = f" {spec.unit}" if spec.unit else ""
        if spec.is_integer:
            if not v.is_integer():
                return None, f"{name}: {format_value(v)} is not an integer"
            held: float | int = int(v)
        else:
            held = to_float32(v)
        if not (lo <= held <= hi):
            shown = format_value(held) if spec.is_integer and abs(v) < 1e9 else format_value(v)
            return None, (f"{name}: {shown} not in "
                          f"[{format_value(spec.min)}, {format_value(spec.max)}]{unit}")
        return held, ""

    def set(self, name: str, value: float | int) -> SetResult:
        """Set the value in force; refused (value unchanged, reason given) for an unknown
        name, a non-number, nan/inf, a value outside [min, max], or a non-integer for an
        integer parameter. An accepted change is queued for ``pending_changes``."""
        held, reason = self.check(name, value)
        i = self.index_of(name)
        if held is None:
            return SetResult(False, None if i is None else self._values[i], reason)
        old = self._values[i]
        if held != old:
            self._values[i] = held
            prev = self._pending.get(name)
            first_old = old if prev is None else prev.old
            if held == first_old:
                self._pending.pop(name, None)  # back where it was at the last drain
            else:
                self._pending[name] = ParamChange(name, first_old, held, self._specs[i].reset)
        return SetResult(True, held, "")

    def pending_changes(self) -> tuple[ParamChange, ...]:
        """Drain the changes since the last call, one per parameter (several sets between
        two drains coalesce; a parameter set back to its old value is not a change), in
        the order they were first changed. Call it at a control step boundary."""
        out = tuple(self._pending.values())
        self._pending.clear()
        return out


# -- the protocol ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ParamServiceConfig:
    """Our MAVLink ids (requests must target them) and the list-stream pacing: a token
    bucket of ``stream_rate_per_s`` messages per second holding at most
    ``stream_burst_max`` (the most one ``poll`` emits)."""

    system_id: int = 1
    component_id: int = 1  # MAV_COMP_ID_AUTOPILOT1
    stream_rate_per_s: float = 200.0
    stream_burst_max: int = 10

    def __post_init__(self) -> None:
        for fname, lo in (("system_id", 1), ("component_id", 1)):
            v = getattr(self, fname)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= 255:
                raise ValueError(f"param service: {fname} must be an integer in [{lo}, 255], got {v!r}")
        r = self.stream_rate_per_s
        if isinstance(r, bool) or not isinstance(r, numbers.Real) or not (math.isfinite(r) and r > 0):
            raise ValueError(f"param service: stream_rate_per_s must be a finite number > 0, got {r!r}")
        b = self.stream_burst_max
        if isinstance(b, bool) or not isinstance(b, int) or b < 1:
            raise ValueError(f"param service: stream_burst_max must be an integer >= 1, got {b!r}")


@dataclass(frozen=True, slots=True)
class ParamResponse:
    """What ``ParamService.handle`` made of a message. ``handled``: a parameter request
    addressed to us; ``messages``: PARAM_VALUE to send now; ``notice``: text for a
    STATUSTEXT ("" if none); ``set_result``: the outcome of a PARAM_SET."""

    handled: bool
    messages: tuple = ()
    notice: str = ""
    set_result: SetResult | None = None


_NOT_OURS = ParamResponse(False)
_PARAM_TYPES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")


class ParamService:
    """The vehicle side of the MAVLink parameter protocol over a ``ParamTable``.

    ``mav`` is a pymavlink ``MAVLink`` encoder (anything with ``param_value_encode``);
    messages are built with it and returned, never sent from here. Feed every received
    message to ``handle`` and call ``poll(now_s)`` every loop (it paces the list stream).
    """

    def __init__(self, table: ParamTable, mav: Any,
                 config: ParamServiceConfig = ParamServiceConfig()) -> None:
        if not isinstance(table, ParamTable):
            raise TypeError(f"ParamService needs a ParamTable, got {type(table).__name__}")
        if not callable(getattr(mav, "param_value_encode", None)):
            raise TypeError("ParamService needs a MAVLink encoder with param_value_encode")
        if not isinstance(config, ParamServiceConfig):
            raise TypeError("ParamService config must be a ParamServiceConfig")
        self.table = table
        self.config = config
        self._mav = mav
        self._next_index: int | None = None  # list stream position, None when idle
        self._tokens = float(config.stream_burst_max)
        self._last_poll_s: float | None = None
        self.stats = {"list_requests": 0, "streamed": 0, "reads": 0, "reads_unknown": 0,
                      "sets_accepted": 0, "sets_refused": 0, "sets_unknown": 0,
                      "not_ours": 0}

    @property
    def streaming(self) -> bool:
        return self._next_index is not None

    @property
    def stream_remaining(self) -> int:
        return 0 if self._next_index is None else len(self.table) - self._next_index

    def value_message(self, index: int) -> Any:
        """PARAM_VALUE for the parameter at ``index`` (C-cast encoding)."""
        spec = self.table.specs[index]
        value = self.table.get(spec.name)
        return self._mav.param_value_encode(param_id=spec.name.encode("ascii"),
                                            param_value=float(value), param_type=int(spec.type),
                                            param_count=len(self.table), param_index=index)

    def _addressed_to_us(self, msg: Any) -> bool:
        ts = getattr(msg, "target_system", None)
        tc = getattr(msg, "target_component", None)
        return ts in (0, self.config.system_id) and tc in (MAV_COMP_ID_ALL, self.config.component_id)

    def handle(self, msg: Any) -> ParamResponse:
        """Process one received message; anything that is not a parameter request
        addressed to us gives ``handled=False`` and nothing to send."""
        try:
            kind = msg.get_type()
        except Exception:
            return _NOT_OURS
        if kind not in _PARAM_TYPES:
            return _NOT_OURS
        if not self._addressed_to_us(msg):
            self.stats["not_ours"] += 1
            return _NOT_OURS
        if kind == "PARAM_REQUEST_LIST":
            return self._on_list()
        if kind == "PARAM_REQUEST_READ":
            return self._on_read(msg)
        return self._on_set(msg)

    def _on_list(self) -> ParamResponse:
        self.stats["list_requests"] += 1
        if len(self.table) == 0:
            return ParamResponse(True)  # the spec: a component with no parameters ignores it
        self._next_index = 0
        return ParamResponse(True)

    def _on_read(self, msg: Any) -> ParamResponse:
        self.stats["reads"] += 1
        index = getattr(msg, "param_index", -1)
        if isinstance(index, int) and not isinstance(index, bool) and index >= 0:
            if self.table.by_index(index) is None:
                self.stats["reads_unknown"] += 1
                return ParamResponse(True, (), f"no parameter index {index} (count {len(self.table)})")
        else:
            name = decode_param_id(getattr(msg, "param_id", None))
            index = self.table.index_of(name) if name is not None else None
            if index is None:
                self.stats["reads_unknown"] += 1
                shown = repr(name[:PARAM_ID_LEN]) if name is not None else "(not text)"
                return ParamResponse(True, (), f"unknown parameter {shown}")
        return ParamResponse(True, (self.value_message(index),))

    def _on_set(self, msg: Any) -> ParamResponse:
        name = decode_param_id(getattr(msg, "param_id", None))
        if name is None:
            self.stats["sets_unknown"] += 1
            return ParamResponse(True, (), "unknown parameter (id not text)",
                                 SetResult(False, None, "unknown parameter (id not text)"))
        result = self.table.set(name, getattr(msg, "param_value", None))
        index = self.table.index_of(name)
        if index is None:
            self.stats["sets_unknown"] += 1
            return ParamResponse(True, (), result.reason, result)
        self.stats["sets_accepted" if result.ok else "sets_refused"] += 1
        return ParamResponse(True, (self.value_message(index),), result.reason, result)

    def poll(self, now_s: float) -> list:
        """The PARAM_VALUE messages of the list stream due at ``now_s`` (possibly none).

        Tokens accrue at ``stream_rate_per_s`` since the previous poll, capped at
        ``stream_burst_max``; each message costs one. A ``now_s`` that is not finite or
        goes backwards adds nothing (no crash, no burst)."""
        try:
            t = float(now_s)
        except (TypeError, ValueError):
            t = math.nan
        if math.isfinite(t):
            if self._last_poll_s is not None and t > self._last_poll_s:
                self._tokens = min(float(self.config.stream_burst_max),
                                   self._tokens + (t - self._last_poll_s) * self.config.stream_rate_per_s)
            if self._last_poll_s is None or t > self._last_poll_s:
                self._last_poll_s = t
        out = []
        while self._next_index is not None and self._tokens >= 1.0 - 1e-6:  # float slack
            out.append(self.value_message(self._next_index))
            self._tokens -= 1.0
            self.stats["streamed"] += 1
            self._next_index += 1
            if self._next_index >= len(self.table):
                self._next_index = None
        return out


# -- files -----------------------------------------------------------------------------


def format_param_file(table: ParamTable) -> str:
    """The table as MAVProxy's ``param save`` lays it out: one ``%-16.16s VALUE`` line per
    parameter, sorted by name, no header (values: see ``format_value``)."""
    snap = table.snapshot()
    return "".join(f"{name:<16.16s} {format_value(snap[name])}\n" for name in sorted(snap))


@dataclass(frozen=True, slots=True)
class SaveReport:
    """``ok``; ``count`` parameters written; ``error`` says why not (the old file, if any,
    is then untouched)."""

    ok: bool
    path: str
    count: int = 0
    error: str = ""


def save_params(path: str | os.PathLike, table: ParamTable) -> SaveReport:
    """Write ``table`` to ``path`` atomically: a temporary file in the same directory is
    written, flushed and fsync'ed, then ``os.replace``d onto ``path`` (and the directory
    fsync'ed, best effort). Readers see the old file or the new one, never a mix. I/O
    failures are reported (``ok`` False, ``error``), the temporary file removed."""
    path = os.fspath(path)
    text = format_param_file(table)
    directory = os.path.dirname(os.path.abspath(path))
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="ascii", newline="\n") as f:
            try:
                os.fchmod(f.fileno(), os.stat(path).st_mode & 0o7777)
            except OSError:
                os.fchmod(f.fileno(), 0o644)
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        return SaveReport(False, path, 0, f"cannot save parameters to {path}: "
                                          f"{exc.strerror or exc}")
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    try:
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return SaveReport(True, path, len(table))


@dataclass(frozen=True, slots=True)
class LoadReport:
    """What ``load_params`` did. ``file_found`` False: no file, the table unchanged.
    ``errors``: the file is unreadable or not a parameter file (nothing applied);
    otherwise ``applied`` names were set, ``unknown`` names are not in the table and
    ``refused`` holds ``(name, reason)`` for values the table refused (neither applied)."""

    path: str
    file_found: bool
    applied: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    refused: tuple[tuple[str, str], ...] = ()
    errors: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not (self.errors or self.unknown or self.refused)

    def summary(self) -> str:
        """One line for a log."""
        if not self.file_found:
            return f"no parameter file {self.path}: defaults in force"
        if self.errors:
            return (f"parameter file {self.path} not loaded ({self.errors[0]}"
                    f"{'; ...' if len(self.errors) > 1 else ''}): table unchanged")
        text = f"parameter file {self.path}: {len(self.applied)} applied"
        if self.unknown:
            text += f", {len(self.unknown)} unknown ({', '.join(self.unknown[:5])})"
        if self.refused:
            text += f", {len(self.refused)} refused ({'; '.join(r for _, r in self.refused[:3])})"
        return text


def _clip(text: str, n: int = 40) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def parse_param_file(text: str) -> tuple[list[tuple[str, float | int]], list[str]]:
    """``(entries, errors)`` from a parameter file's text, read as MAVProxy ``param load``
    does: ``#`` starts a comment anywhere, commas count as spaces, blank lines are
    skipped, each other line is exactly ``NAME VALUE`` (a ``0x`` value is hexadecimal).
    ``errors`` name the line; ``entries`` keep file order."""
    entries: list[tuple[str, float | int]] = []
    errors: list[str] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        fields = line.split()
        if len(fields) != 2:
            errors.append(f"line {lineno}: expected 'NAME VALUE', got {_clip(line)}")
            continue
        name, vtext = fields
        try:
            value: float | int = int(vtext[2:], 16) if vtext.lower().startswith("0x") else float(vtext)
        except ValueError:
            errors.append(f"line {lineno}: {name[:20]} value {_clip(vtext, 20)} is not a number")
            continue
        entries.append((name, value))
    return entries, errors


def load_params(path: str | os.PathLike, table: ParamTable) -> LoadReport:
    """Load a "NAME VALUE" file into ``table``; never raises on the file's content.

    A missing file: ``file_found`` False, nothing changed. An unreadable file, one that is
    not UTF-8 text, contains NUL bytes, exceeds 1 MiB or has any malformed line: the errors
    are reported and *nothing* is applied (a damaged file is not trusted in part). Else
    every line is offered to ``table.set`` in file order (a repeated name: the last
    accepted value wins); unknown names and refused values are reported, not applied.
    Applied values are queued in ``table.pending_changes()`` like any other change.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        return LoadReport(path, False)
    except OSError as exc:
        return LoadReport(path, True, errors=(f"cannot read {path}: {exc.strerror or exc}",))
    if len(data) > MAX_FILE_BYTES:
        return LoadReport(path, True, errors=(f"larger than {MAX_FILE_BYTES} bytes: "
                                              f"not a parameter file",))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return LoadReport(path, True, errors=(f"not a text file (byte 0x{data[exc.start]:02x} "
                                              f"at offset {exc.start} is not UTF-8)",))
    if "\x00" in text:
        return LoadReport(path, True, errors=(f"not a text file (NUL byte at offset "
                                              f"{text.index(chr(0))})",))
    entries, errors = parse_param_file(text)
    if errors:
        return LoadReport(path, True, errors=tuple(errors))
    applied: dict[str, None] = {}
    unknown: dict[str, None] = {}
    refused: list[tuple[str, str]] = []
    for name, value in entries:
        if name not in table:
            unknown[name] = None
            continue
        result = table.set(name, value)
        if result.ok:
            applied[name] = None
        else:
            refused.append((name, result.reason))
    return LoadReport(path, True, tuple(applied), tuple(unknown), tuple(refused))
