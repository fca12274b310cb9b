"""Applying parameter changes to the frozen configuration, and the table that refuses what
the configuration would refuse.

``apply_changes(configs, changes)`` returns NEW frozen objects (``dataclasses.replace``) for
the changed parameters; objects whose parameters did not change stay the *same* objects.
A change the dataclass refuses (``__post_init__``) or that breaks the box rule is refused
with the reason, and the old value stays in force. ``ConfigParamTable`` is the
``ParamTable`` whose ``set`` (PARAM_SET, ``load_params``) refuses those at once.
When each change takes effect: docs/parameters.md ("When a change takes effect").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from .bindings import BINDINGS, BY_NAME, RANGES, RESTART_PARAMS, TARGETS, Binding, param_specs
from .configs import ParamConfigs
from .settings import check_box_signs
from .table import ParamChange, ParamTable


@dataclass(frozen=True, slots=True)
class Refusal:
    """A change not applied: ``value`` asked for, ``value_in_force`` (the parameter value of
    the configuration still in force, as a table holds it; ``None`` for an unknown name)
    and why."""

    name: str
    value: Any
    value_in_force: float | int | None
    reason: str


@dataclass(frozen=True, slots=True)
class ApplyResult:
    """What ``apply_changes`` did. ``configs``: the configuration now in force (the input
    object itself when nothing changed); ``applied``: parameters that changed it, in order;
    ``resets``: ``(name, reset note)`` of each applied one; ``refused``: changes not applied;
    ``restart_required``: applied parameters that act only after a restart;
    ``controller_switched``: ``CTRL_TYPE`` selected another controller."""

    configs: ParamConfigs
    applied: tuple[str, ...] = ()
    resets: tuple[tuple[str, str], ...] = ()
    refused: tuple[Refusal, ...] = ()
    restart_required: tuple[str, ...] = ()
    controller_switched: bool = False

    @property
    def ok(self) -> bool:
        return not self.refused


def _items(changes: Any) -> list[tuple[Any, Any]]:
    if isinstance(changes, Mapping):
        return list(changes.items())
    out = []
    for c in changes:
        if isinstance(c, ParamChange):
            out.append((c.name, c.new))
        else:
            name, value = c
            out.append((name, value))
    return out


def _nested_replace(obj: Any, path: tuple[str, ...], value: Any) -> Any:
    if len(path) == 1:
        return dataclasses.replace(obj, **{path[0]: value})
    return dataclasses.replace(obj, **{path[0]: _nested_replace(getattr(obj, path[0]), path[1:], value)})


def _validated(target: str, obj: Any) -> Any:
    if target == "box":
        check_box_signs(obj)
    return obj


def _build(target: str, base: Any, updates: list[tuple[Binding, Any]]) -> Any:
    """``base`` with every update applied in one ``replace`` (nested members, e.g. ``rbf``,
    in one ``replace`` each); ``ValueError`` or ``TypeError`` when the result is refused."""
    top: dict[str, Any] = {}
    nested: dict[str, list[tuple[tuple[str, ...], Any]]] = {}
    for b, value in updates:
        if len(b.path) == 1:
            top[b.path[0]] = value
        else:
            nested.setdefault(b.path[0], []).append((b.path[1:], value))
    for member, subs in nested.items():
        obj = getattr(base, member)
        for path, value in subs:
            obj = _nested_replace(obj, path, value)
        top[member] = obj
    return _validated(target, dataclasses.replace(base, **top))


def apply_changes(configs: ParamConfigs,
                  changes: Mapping[str, Any] | Iterable[ParamChange] | Iterable[tuple[str, Any]]) -> ApplyResult:
    """NEW frozen objects for the changed parameters (module doc). ``changes`` is a mapping
    ``name -> value``, ``table.pending_changes()`` or ``(name, value)`` pairs. Each change is
    checked as the table checks it (known name, number, range, integer), then applied.
    The changes to one object are applied together when the combination is valid. Otherwise
    they are applied one at a time in the given order, and each one the dataclass (or the box
    rule) refuses is reported with its reason, keeping the previous value. Objects with
    no applied change stay the same objects (``is``). A refused change leaves the caller to
    put the value in force back into its table (``revert_refused``)."""
    if not isinstance(configs, ParamConfigs):
        raise TypeError(f"apply_changes needs a ParamConfigs, got {type(configs).__name__}")
    items = _items(changes)
    refused: list[Refusal] = []
    pending: dict[str, dict[str, tuple[Binding, Any, Any]]] = {}  # target -> name -> (b, cfg value, asked)
    for name, value in items:
        b = BY_NAME.get(name) if isinstance(name, str) else None
        held, reason = RANGES.check(name, value)
        if b is None or held is None:
            refused.append(Refusal(str(name), value, None if b is None else b.in_force(configs), reason))
            continue
        per_target = pending.setdefault(b.target, {})
        per_target.pop(name, None)  # the last value for a name wins, in its new position
        per_target[name] = (b, b.to_config(held), value)

    new_objs: dict[str, Any] = {}
    applied: list[str] = []
    for target in TARGETS:
        entries = pending.get(target)
        if not entries:
            continue
        base = configs if not target else getattr(configs, target)
        # changes equal to the value in force are no changes
        todo = [(b, v, asked) for b, v, asked in entries.values()
                if not b.same(b.to_param(v), b.to_param(b.read(configs)))]
        if not todo:
            continue
        if not target:  # the ParamConfigs scalars: validated when the new ParamConfigs is built
            new_objs.update({b.path[0]: v for b, v, _ in todo})
            applied.extend(b.name for b, _, _ in todo)
            continue
        try:
            new_objs[target] = _build(target, base, [(b, v) for b, v, _ in todo])
            applied.extend(b.name for b, _, _ in todo)
        except (ValueError, TypeError):
            obj = base
            for b, v, asked in todo:
                try:
                    obj = _build(target, obj, [(b, v)])
                    applied.append(b.name)
                except (ValueError, TypeError) as exc:
                    refused.append(Refusal(b.name, asked, b.in_force(configs), f"{b.name}: {exc}"))
            if obj is not base:
                new_objs[target] = obj

    if not new_objs:
        return ApplyResult(configs, (), (), tuple(refused))
    try:
        new_configs = dataclasses.replace(configs, **new_objs)
    except (ValueError, TypeError) as exc:  # only a top-level combination gets here
        names = tuple(applied)
        refused.extend(Refusal(n, None, BY_NAME[n].in_force(configs), f"{n}: {exc}")
                       for n in names)
        return ApplyResult(configs, (), (), tuple(refused))
    order = {n: i for i, (n, _) in enumerate(items) if isinstance(n, str)}
    applied.sort(key=lambda n: order.get(n, 0))
    return ApplyResult(
        new_configs, tuple(applied), tuple((n, BY_NAME[n].reset) for n in applied), tuple(refused),
        tuple(n for n in applied if n in RESTART_PARAMS), new_configs.controller != configs.controller)


def revert_refused(table: ParamTable, result: ApplyResult) -> tuple[str, ...]:
    """Put the values in force back into ``table`` for every refused change. The returned
    names are those whose table value changed; the caller announces each with a
    PARAM_VALUE (``ParamService.value_message(table.index_of(name))``). The pending change
    this queues is a no-op for ``apply_changes``."""
    out = []
    for r in result.refused:
        if r.value_in_force is None or r.name not in table:
            continue
        before = table.get(r.name)
        if table.set(r.name, r.value_in_force).ok and table.get(r.name) != before:
            out.append(r.name)
    return tuple(out)


class ConfigParamTable(ParamTable):
    """A ``ParamTable`` built from a ``ParamConfigs`` whose ``set`` (so also PARAM_SET and
    ``load_params``) also refuses values the configuration would refuse. Examples are
    ``FRC_U_MIN = 0`` and anything a dataclass's ``__post_init__`` rejects, checked against the
    values in force of the same object. A refused PARAM_SET is then answered with the old
    value, as the protocol asks, instead of being reverted at the next step."""

    def __init__(self, configs: ParamConfigs) -> None:
        if not isinstance(configs, ParamConfigs):
            raise TypeError(f"ConfigParamTable needs a ParamConfigs, got {type(configs).__name__}")
        self._base = configs
        super().__init__(param_specs(configs))

    @property
    def base_configs(self) -> ParamConfigs:
        """The configuration the table was built from (its defaults)."""
        return self._base

    def configs_in_force(self) -> ParamConfigs:
        """``base_configs`` with every value in force applied."""
        return apply_changes(self._base, self.snapshot()).configs

    def check(self, name: Any, value: Any) -> tuple[float | int | None, str]:
        held, reason = ParamTable.check(self, name, value)
        if held is None:
            return held, reason
        b = BY_NAME[name]
        values = {x.name: self.get(x.name) for x in BINDINGS if x.target == b.target}
        values.pop(name)
        values[name] = held
        result = apply_changes(self._base, values)
        for r in result.refused:
            if r.name == name:
                return None, r.reason
        return held, ""


def build_param_table(configs: ParamConfigs | None = None, **members: Any) -> ConfigParamTable:
    """The parameter table whose defaults are ``configs`` (``ParamConfigs()`` when ``None``;
    a scenario's: ``effective_configs``), with any of its members (``controller``,
    ``control_rate_hz``, ``asmc``, ``smc``, ``los``, ``box``, ...) replaced by the keyword
    arguments given and not ``None``. When ``configs`` is ``None`` and ``manual`` is not
    given, the manual limits follow ``box``."""
    kw = {k: v for k, v in members.items() if v is not None}
    configs = ParamConfigs(**kw) if configs is None else (dataclasses.replace(configs, **kw) if kw else configs)
    return ConfigParamTable(configs)
