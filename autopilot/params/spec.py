"""One parameter's declaration: MAVLink id, default, range, unit, type, description and
what changing it resets, validated when it is built."""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass

from .encoding import FLT_MAX, INT_LIMITS, PARAM_ID_LEN, ParamType

_NAME_RE = re.compile(r"[A-Z][A-Z0-9_]*\Z")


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
                if abs(v) > FLT_MAX:
                    raise ValueError(f"parameter {name}: {fname} {v} exceeds float32")
            else:
                if not v.is_integer():
                    raise ValueError(f"parameter {name}: {fname} must be an integer for "
                                     f"{ptype.name}, got {v}")
                lo, hi = INT_LIMITS[ptype]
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
