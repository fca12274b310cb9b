"""The field schema: every configurable field declared once, and TOML tables read through it.

A field of a frozen configuration dataclass is declared with ``spec(default, unit, doc,
gt=..., ge=..., choices=..., param=Param(...))``: the declaration (``FieldSpec``) rides in
the dataclass field's metadata. From it come the checks of ``check_fields`` (called by the
dataclass's ``__post_init__``), the TOML reading of ``replace_from_table`` (unknown keys and
wrong types raise ``ConfigError`` naming ``[table].key``), the MAVLink parameter rows
(``autopilot.params``) and ``docs/parameters.md`` (``schema_rows``). Plain dataclasses with
metadata, no third-party schema library: docs/parameters.md says why. None of it runs on
the control step; controllers read the frozen values.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any, Iterator, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message names the field."""


def is_number(v: Any) -> bool:
    """A real number that is not a bool (TOML and MAVLink both have booleans)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def is_finite_number(v: Any) -> bool:
    return is_number(v) and math.isfinite(v)


def is_integer(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


@dataclass(frozen=True, slots=True)
class Param:
    """A field's MAVLink parameter: ``id`` after its group's prefix (``LAMBDA`` in
    ``ASMC_LAMBDA``), the table's range (a sane envelope, possibly tighter than the
    field's own rule) and, when it differs from its group's, what a change resets.
    ``name``, when given, is the whole MAVLink id instead of prefix + ``id``: ArduPilot's
    own names that do not carry the group's prefix (``INS_ACCOFFS_X``, ``MODE1``)."""

    id: str
    min: float
    max: float
    reset: str | None = None
    name: str | None = None


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """One field: unit ("" when dimensionless), description, the rule (``gt``/``ge``/``le``
    bounds, ``choices``, ``integer``; for tuples of numbers ``nonempty``, ``length``), its parameter or
    ``not_param`` (why it is none, for classes whose fields are parameters)."""

    unit: str
    doc: str
    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    lt: float | None = None
    allow_inf: bool = False
    choices: tuple[Any, ...] | None = None
    integer: bool = False
    nonempty: bool = False
    length: int | None = None
    hint: str = ""
    key: str = ""          # where a file names it (``section.key``), when not the field name
    param: Param | None = None
    not_param: str = ""

    def rule(self) -> str:
        parts = []
        if self.choices is not None:
            parts.append("one of " + ", ".join(map(str, self.choices)))
        if self.gt is not None:
            parts.append(f"> {self.gt:g}")
        if self.ge is not None:
            parts.append(f">= {self.ge:g}")
        if self.le is not None:
            parts.append(f"<= {self.le:g}")
        if self.lt is not None:
            parts.append(f"< {self.lt:g}")
        if self.nonempty:
            parts.append("non-empty")
        if self.length is not None:
            parts.append(f"{self.length} values")
        return ", ".join(parts)


def spec(default: Any = dataclasses.MISSING, unit: str = "", doc: str = "", *, factory: Any = None,
         **rule: Any) -> Any:
    """A dataclass field with its ``FieldSpec`` (``rule``: the ``FieldSpec`` keywords)."""
    meta = {"spec": FieldSpec(unit, doc, **rule)}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def field_spec(f: dataclasses.Field) -> FieldSpec | None:
    return f.metadata.get("spec")


def _kind(f: dataclasses.Field) -> str:
    ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    for kind in ("bool", "int", "float", "str", "tuple"):
        if ann.startswith(kind):
            return kind
    # a compiled (mypyc) class keeps no annotation it cannot represent (``tuple[float, ...]``
    # becomes ``type``): a tuple default says the kind
    if ann == "type" and isinstance(f.default, tuple):
        return "tuple"
    return "other"


_COUNT = {2: "two", 3: "three", 4: "four"}


def _bounds(s: FieldSpec, v: float, what: str = "") -> str | None:
    """The violated bound as text; with a lower and an upper bound, the interval."""
    lower = (s.ge, "[", v >= s.ge) if s.ge is not None else ((s.gt, "(", v > s.gt) if s.gt is not None else None)
    upper = (s.le, "]", v <= s.le) if s.le is not None else ((s.lt, ")", v < s.lt) if s.lt is not None else None)
    if (lower is None or lower[2]) and (upper is None or upper[2]):
        return None
    if lower is not None and upper is not None:
        return f"{what}must be in {lower[1]}{lower[0]:g}, {upper[0]:g}{upper[1]}"
    bound, bracket, _ = lower if lower is not None else upper  # type: ignore[misc]
    op = {"[": ">=", "(": ">", "]": "<=", ")": "<"}[bracket]
    return f"{what}must be {op} {bound:g}"


def problem(s: FieldSpec, kind: str, v: Any) -> str | None:
    """What is wrong with value ``v`` of a field of ``kind`` (``"float"``, ``"int"``,
    ``"bool"``, ``"str"``, ``"tuple"``) declared by ``s``: ``"must be ..., got v"``, or
    ``None``. The one rule check: ``check_fields`` and ``read_field`` frame its text."""
    if s.choices is not None:
        if v not in s.choices:
            return f"must be one of {', '.join(map(repr, s.choices))}, got {v!r}"
        return None
    if kind == "bool":
        return None if isinstance(v, bool) else f"must be true or false, got {v!r}"
    if kind == "str":
        if not isinstance(v, str) or (s.nonempty and not v):
            return f"must be a {'non-empty ' if s.nonempty else ''}string, got {v!r}"
        return None
    if kind == "tuple":
        n = s.length
        if not (isinstance(v, (tuple, list)) and (n is None or len(v) == n)
                and all(is_finite_number(x) for x in v)):
            count = f"{_COUNT.get(n, n)} " if n is not None else ""
            return f"must be an array of {count}finite numbers{' ' + s.hint if s.hint else ''}, got {v!r}"
        if s.nonempty and len(v) == 0:
            return "must not be empty"
        for x in v:
            bad = _bounds(s, x, "entries ")
            if bad:
                return f"{bad}, got {v!r}"
        return None
    if kind not in ("int", "float"):
        return None
    if (s.integer or kind == "int") and not is_integer(v):
        return f"must be an integer, got {v!r}"
    if not is_number(v) or math.isnan(v) or (math.isinf(v) and not s.allow_inf):
        return f"must be a finite number, got {v!r}"
    bad = _bounds(s, v)
    return f"{bad}, got {v!r}" if bad else None


def kind_of(f: dataclasses.Field) -> str:
    return _kind(f)


def check_fields(obj: Any, owner: str) -> None:
    """Check every declared field of the dataclass ``obj`` against its spec; the first
    violation raises ``ValueError("owner: name must be ..., got value")`` (no prefix for
    an empty ``owner``)."""
    for f in dataclasses.fields(obj):
        s = field_spec(f)
        if s is not None:
            bad = problem(s, _kind(f), getattr(obj, f.name))
            if bad:
                raise ValueError(f"{owner + ': ' if owner else ''}{f.name} {bad}")


def schema_rows(cls: type, prefix: str = "", nested: bool = True
                ) -> Iterator[tuple[str, dataclasses.Field, FieldSpec, type]]:
    """``(dotted name, field, spec, declaring class)`` of every declared field of ``cls``,
    nested dataclasses (a ``factory`` that is a dataclass) expanded in place when ``nested``."""
    for f in dataclasses.fields(cls):
        s = field_spec(f)
        sub = f.default_factory if f.default_factory is not dataclasses.MISSING else None
        if nested and isinstance(sub, type) and dataclasses.is_dataclass(sub):
            yield from schema_rows(sub, f"{prefix}{f.name}.")
        elif s is not None:
            yield f"{prefix}{f.name}", f, s, cls


def default_of(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


_MISSING = object()


def number_field(table: dict[str, Any], key: str, where: str, default: Any = _MISSING,
                 error: type[ValueError] | None = None, *, gt: float | None = None, ge: float | None = None,
                 nonzero: bool = False, unit: str = "", hint: str = "") -> float:
    """``table[key]`` as a finite float (``default`` when absent); otherwise an error
    (``ConfigError`` or ``error``) naming ``[where].key`` and the value. ``gt`` / ``ge`` /
    ``nonzero``: the bound it must keep (``unit`` and ``hint`` in the message)."""
    exc = error or ConfigError
    if key not in table:
        if default is _MISSING:
            raise exc(f"missing field [{where}].{key}")
        return default
    val = table[key]
    if not is_finite_number(val):
        raise exc(f"[{where}].{key} must be a finite number, got {val!r}")
    rule = (f"> {gt:g}" if gt is not None and not val > gt else f">= {ge:g}" if ge is not None and not val >= ge
            else "non-zero" if nonzero and val == 0 else None)
    if rule is not None:
        raise exc(f"[{where}].{key} must be {rule}{' ' + unit if unit and rule != 'non-zero' else ''}, got {val!r}"
                  + (f" ({hint})" if hint else ""))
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
        if not is_number(value):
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
            if not is_finite_number(x):
                raise ConfigError(f"{where}[{i}] must be a finite number, got {x!r}")
            out.append(float(x))
        return tuple(out)
    raise ConfigError(f"{where} cannot be set from a file")


def replace_from_table(obj: T, table: dict[str, Any], where: str) -> T:
    """A copy of the frozen dataclass ``obj`` with the fields of ``table`` replaced; each
    value is checked against its declaration (``problem``) before the dataclass's own
    (cross-field) checks run."""
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    fields = {f.name: f for f in dataclasses.fields(obj)}  # type: ignore[arg-type]
    changes = {}
    for key, value in table.items():
        if key not in fields:
            raise ConfigError(f"unknown field [{where}].{key} (known: {', '.join(sorted(fields))})")
        changes[key] = _coerce(f"[{where}].{key}", getattr(obj, key), value)
        s = field_spec(fields[key])
        bad = problem(s, _kind(fields[key]), changes[key]) if s is not None else None
        if bad:
            raise ConfigError(f"[{where}].{key} {bad}")
    try:
        return dataclasses.replace(obj, **changes)  # type: ignore[type-var]
    except ValueError as exc:
        raise ConfigError(f"[{where}]: {exc}") from None


def read_table(cls: type, table: Any, where: str, error: type[ValueError] = ConfigError) -> dict[str, Any]:
    """The values ``table`` gives for the declared fields of ``cls`` (key = field name),
    each checked by ``problem``; unknown keys, missing required fields and bad values raise
    ``error`` naming ``[where].key`` (``key`` alone for ``where=""``). Absent optional
    fields are left out; numbers come back as ``float``, arrays as tuples of ``float``."""
    def name(key: str) -> str:
        return f"[{where}].{key}" if where else key

    if not isinstance(table, dict):
        raise error(f"[{where}] must be a table")
    declared = {f.name: f for f in dataclasses.fields(cls) if field_spec(f) is not None}
    for key in table:
        if key not in declared:
            raise error(f"unknown field {name(key)} (known: {', '.join(sorted(declared))})")
    out: dict[str, Any] = {}
    for key, f in declared.items():
        if key not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise error(f"missing field {name(key)}")
            continue
        kind, val = _kind(f), table[key]
        bad = problem(field_spec(f), kind, val)  # type: ignore[arg-type]
        if bad:
            raise error(f"field {name(key)} {bad}")
        out[key] = (tuple(float(x) for x in val) if kind == "tuple" else
                    float(val) if kind == "float" else val)
    return out
