"""The vehicle side of the MAVLink parameter protocol as a pure state machine:
PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET in, PARAM_VALUE out.

``handle(msg)`` and ``poll(now_s)`` return the messages to send; the caller sends them
(e.g. ``MavlinkLink.send``). No socket, no clock. The protocol choices (C-cast encoding,
paced list stream, silence on unknown ids, addressing) are in docs/parameters.md.
Notices are kept short (STATUSTEXT carries 50 characters) but name the parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from core.fields import check_fields, is_integer, spec

from .encoding import MAV_COMP_ID_ALL, PARAM_ID_LEN, decode_param_id
from .table import ParamTable, SetResult


@dataclass(frozen=True, slots=True)
class ParamServiceConfig:
    """Our MAVLink ids (requests must target them) and the list-stream pacing: a token
    bucket of ``stream_rate_per_s`` messages per second holding at most
    ``stream_burst_max`` (the most one ``poll`` emits)."""

    system_id: int = spec(1, "", "Our MAVLink system id", ge=1, le=255)
    component_id: int = spec(1, "", "Our MAVLink component id (MAV_COMP_ID_AUTOPILOT1)", ge=1, le=255)
    stream_rate_per_s: float = spec(200.0, "1/s", "Pace of the PARAM_VALUE list stream", gt=0.0)
    stream_burst_max: int = spec(10, "", "Most PARAM_VALUE messages one poll emits", ge=1)

    def __post_init__(self) -> None:
        check_fields(self, "param service")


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

    #: the inbound messages it handles (the router registers exactly these)
    messages = frozenset(_PARAM_TYPES)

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
        if is_integer(index) and index >= 0:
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
