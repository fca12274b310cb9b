"""Bindings: each MAVLink parameter and the configuration field it maps to, generated from
the field declarations (``core.fields.spec(..., param=Param(...))``).

A parameter group is a ``ParamConfigs`` member, its class, its id prefix and what a change
resets (``"*"`` for every field without its own note). The controller groups come from the
registry (``ControllerEntry.param_prefix``/``param_resets``); the others are listed here.
Every field of a group's class needs a ``Param`` or a ``not_param`` reason, or the import
fails. Order (the MAVLink ``param_index``): ``GROUPS``, then fields in declaration order.
"""

from __future__ import annotations

import dataclasses
import types
from dataclasses import dataclass
from typing import Any, Mapping

from core.fields import FieldSpec, kind_of, schema_rows

from autopilot.params.rc_input import RC_CHANNELS

from .configs import CONTROLLER_MEMBERS, SETTINGS_MEMBERS, ParamConfigs
from .encoding import ParamType, format_value, to_float32
from .spec import ParamSpec
from .table import ParamTable

_R_FS = "next failsafe check; a failsafe in progress keeps its action"
_R_RC = "next RC_CHANNELS_OVERRIDE; nothing reset"


@dataclass(frozen=True, slots=True)
class ParamGroup:
    member: str                # ParamConfigs attribute ("": ParamConfigs itself)
    cls: type
    prefix: str
    resets: Mapping[str, str]  # field -> what a change resets; "*": the others


GROUPS: tuple[ParamGroup, ...] = (
    ParamGroup("", ParamConfigs, "CTRL", {
        "controller": "next step boundary: switches controllers, the new one starts from its initial state",
        "control_rate_hz": "applies at restart; the running loop keeps its period (stored and saved)"}),
    ParamGroup("box", SETTINGS_MEMBERS["box"], "FRC",
               {"*": "next step (saturation, allocation, LOS+PID integrator clamps); no state reset"}),
    ParamGroup("autopilot", SETTINGS_MEMBERS["autopilot"], "FS", {"*": _R_FS}),
    ParamGroup("gcs_failsafe", SETTINGS_MEMBERS["gcs_failsafe"], "FS", {"*": _R_FS}),
    ParamGroup("guidance", SETTINGS_MEMBERS["guidance"], "NAV", {
        "*": "next mission reference built (upload, mission restart); the one followed is not re-planned"}),
    ParamGroup("manual", SETTINGS_MEMBERS["manual"], "MAN", {"*": "next manual step; nothing reset"}),
) + tuple(ParamGroup(m, e.params_type, e.param_prefix, e.param_resets) for m, e in CONTROLLER_MEMBERS.items()) + (
    ParamGroup("battery", SETTINGS_MEMBERS["battery"], "BATT", {"*": _R_FS}),
    ParamGroup("fence", SETTINGS_MEMBERS["fence"], "FENCE", {
        "*": "next step (breach check, next mission check); a breach in progress keeps its action"}),
    ParamGroup("arming", SETTINGS_MEMBERS["arming"], "ARMING", {"*": "next arming (and the SYS_STATUS pre-arm bit)"}),
    ParamGroup("rc", SETTINGS_MEMBERS["rc"], "RCMAP", {"*": _R_RC}),
) + tuple(ParamGroup(f"rc{n}", SETTINGS_MEMBERS[f"rc{n}"], f"RC{n}", {"*": _R_RC})
          for n in range(1, RC_CHANNELS + 1)) + (
    ParamGroup("compass", SETTINGS_MEMBERS["compass"], "COMPASS", {"*": "read-only: this boat has no compass"}),
    ParamGroup("rally", SETTINGS_MEMBERS["rally"], "RALLY", {"*": "next RTL entry; an RTL in progress keeps its goal"}),
)


@dataclass(frozen=True, slots=True)
class Binding:
    name: str
    target: str                    # ParamConfigs attribute ("" : ParamConfigs itself)
    path: tuple[str, ...]          # field path inside the target, e.g. ("rbf", "width_u")
    unit: str
    min: float
    max: float
    description: str
    reset: str
    kind: str = "real"             # "real", "enum", "bool", "int"
    choices: tuple[str, ...] = ()  # enum values, in wire order

    @property
    def ptype(self) -> ParamType:
        return ParamType.REAL32 if self.kind == "real" else ParamType.INT32

    def read(self, configs: Any) -> Any:
        obj: Any = configs if not self.target else getattr(configs, self.target)
        for p in self.path:
            obj = getattr(obj, p)
        return obj

    def to_param(self, value: Any) -> float | int:
        """A configuration value as the parameter value."""
        if self.kind == "enum":
            if value not in self.choices:
                raise ValueError(f"{self.name}: {value!r} is not one of {self.choices}")
            return self.choices.index(value)
        if self.kind == "bool":
            return int(bool(value))
        if self.kind == "int":
            return int(value)
        return float(value)

    def to_config(self, value: float | int) -> Any:
        """A parameter value (already range-checked) as the configuration value."""
        if self.kind == "enum":
            return self.choices[int(value)]
        if self.kind == "bool":
            return bool(int(value))
        if self.kind == "int":
            return int(value)
        return float(format_value(to_float32(float(value))))

    def in_force(self, configs: Any) -> float | int:
        """The parameter value of ``configs`` as a table holds it (REAL32: float32)."""
        v = self.to_param(self.read(configs))
        return to_float32(v) if self.kind == "real" else v

    def same(self, a: float | int, b: float | int) -> bool:
        """Whether two parameter values are the same value in force."""
        if self.kind == "real":
            return to_float32(float(a)) == to_float32(float(b))
        return int(a) == int(b)

    def full_description(self) -> str:
        if self.kind == "enum":
            return f"{self.description}: " + ", ".join(f"{i} {c}" for i, c in enumerate(self.choices))
        return self.description


def _bind(g: ParamGroup, dotted: str, f: dataclasses.Field, s: FieldSpec) -> Binding:
    """A field's binding: a str field with ``choices`` is an enum (the wire value is the
    choice's index), a bool is 0/1, an int is INT32 (its ``choices``, if any, are the values
    it may take, checked by the field's own rule), anything else REAL32."""
    p = s.param
    assert p is not None
    name = p.name or f"{g.prefix}_{p.id}"
    reset = p.reset or g.resets.get(dotted, g.resets.get("*", ""))
    path = tuple(dotted.split("."))
    kind = kind_of(f)
    if s.choices is not None and kind != "int":
        if (p.min, p.max) != (0, len(s.choices) - 1):  # pragma: no cover - a declaration typo
            raise ImportError(f"params: {name} range must be 0..{len(s.choices) - 1}")
        return Binding(name, g.member, path, s.unit, p.min, p.max, s.doc, reset, "enum", tuple(s.choices))
    return Binding(name, g.member, path, s.unit, p.min, p.max, s.doc, reset,
                   kind if kind in ("bool", "int") else "real")


def _all() -> tuple[tuple[Binding, ...], dict[tuple[str, str], str]]:
    out: list[Binding] = []
    excluded: dict[tuple[str, str], str] = {}
    for g in GROUPS:
        for dotted, f, s, owner in schema_rows(g.cls, nested=bool(g.member)):
            if s.param is not None:
                out.append(_bind(g, dotted, f, s))
            elif s.not_param:
                excluded[(owner.__name__, f.name)] = s.not_param
            else:
                raise ImportError(f"params: {g.cls.__name__}.{dotted} has no parameter and no not_param reason")
    names = [b.name for b in out]
    if len(set(names)) != len(names):  # pragma: no cover - a declaration typo
        raise ImportError("params: duplicate parameter names")
    return tuple(out), excluded


BINDINGS, _EXCLUDED = _all()
BY_NAME: dict[str, Binding] = {b.name: b for b in BINDINGS}
TARGETS: tuple[str, ...] = tuple(dict.fromkeys(b.target for b in BINDINGS))

#: Fields that are deliberately not parameters: ``(class name, field) -> reason``.
EXCLUDED_FIELDS: Mapping[tuple[str, str], str] = types.MappingProxyType(_EXCLUDED)
#: Parameter name -> ``(ParamConfigs attribute, field path)``; ``""`` is ParamConfigs itself.
PARAM_FIELDS: Mapping[str, tuple[str, str]] = types.MappingProxyType(
    {b.name: (b.target, ".".join(b.path)) for b in BINDINGS})
#: Parameters whose change waits for a restart.
RESTART_PARAMS = frozenset({"CTRL_RATE_HZ"})


def spec_of(b: Binding, default: float | int) -> ParamSpec:
    return ParamSpec(b.name, default, b.min, b.max, b.unit, b.full_description(), b.ptype, b.reset)


#: The static ranges as a table (its defaults are the minima): ``apply_changes`` checks
#: values exactly as the live table does, and names the range the same way.
RANGES = ParamTable(spec_of(b, b.min) for b in BINDINGS)


def param_specs(configs: Any = None) -> tuple[ParamSpec, ...]:
    """The specs, in ``param_index`` order, with defaults from ``configs`` (``ParamConfigs()``
    by default). A configured value outside a parameter's range raises ``ValueError``
    naming the parameter."""
    configs = configs if configs is not None else ParamConfigs()
    out = []
    for b in BINDINGS:
        value = b.to_param(b.read(configs))
        try:
            out.append(spec_of(b, value))
        except ValueError as exc:
            raise ValueError(f"configured value of {b.name} ({'.'.join((b.target,) + b.path).lstrip('.')} = "
                             f"{b.read(configs)!r}) cannot be a parameter default: {exc}") from None
    return tuple(out)


def param_values(configs: Any) -> dict[str, float | int]:
    """The parameter values ``configs`` implies, in ``param_index`` order (unrounded)."""
    return {b.name: b.to_param(b.read(configs)) for b in BINDINGS}
