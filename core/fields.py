"""Configuration fields at the edge: TOML tables into frozen parameter values, with clear errors.

``replace_from_table`` applies a TOML table to a frozen dataclass of defaults: unknown keys
and wrongly typed values raise ``ConfigError`` naming the field (``[controller.asmc].lam``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message names the field."""


_MISSING = object()


def number_field(table: dict[str, Any], key: str, where: str, default: Any = _MISSING,
                 error: type[ValueError] | None = None) -> float:
    """``table[key]`` as a finite float (``default`` when absent); otherwise an error
    (``ConfigError`` or ``error``) naming ``[where].key``."""
    exc = error or ConfigError
    if key not in table:
        if default is _MISSING:
            raise exc(f"missing field [{where}].{key}")
        return default
    val = table[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise exc(f"[{where}].{key} must be a finite number, got {val!r}")
    return float(val)


def _coerce(where: str, current: Any, value: Any) -> Any:
    if dataclasses.is_dataclass(current):
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a table")
        return replace_from_table(current, value, where)
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if isinstance(current, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {value!r}")
        return int(value) if isinstance(current, int) else float(value)
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    if isinstance(current, tuple):
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{where} must be a non-empty list, got {value!r}")
        out = []
        for i, x in enumerate(value):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ConfigError(f"{where}[{i}] must be a finite number, got {x!r}")
            out.append(float(x))
        return tuple(out)
    raise ConfigError(f"{where} cannot be set from a file")


def replace_from_table(obj: T, table: dict[str, Any], where: str) -> T:
    """A copy of the frozen dataclass ``obj`` with the fields of ``table`` replaced."""
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    names = {f.name for f in dataclasses.fields(obj)}  # type: ignore[arg-type]
    changes = {}
    for key, value in table.items():
        if key not in names:
            raise ConfigError(f"unknown field [{where}].{key} (known: {', '.join(sorted(names))})")
        changes[key] = _coerce(f"[{where}].{key}", getattr(obj, key), value)
    try:
        return dataclasses.replace(obj, **changes)  # type: ignore[type-var]
    except ValueError as exc:
        raise ConfigError(f"[{where}]: {exc}") from None
