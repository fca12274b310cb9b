"""The values in force for a fixed list of ``ParamSpec``, and the changes waiting for the
control loop's next step boundary (``pending_changes``).

``set`` refuses unknown names, non-numbers, non-finite and out-of-range values, and
non-integers for integer parameters, and always says why; a refused value leaves the
value in force unchanged. REAL32 values are held as float32, so the value in force, the
PARAM_VALUE and the saved file agree exactly.
"""

from __future__ import annotations

import math
import numbers
import types
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping

from core.fields import is_integer

from .encoding import MAX_PARAMS, format_value, to_float32
from .spec import ParamSpec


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
        if not is_integer(index) or not 0 <= index < len(self._specs):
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
