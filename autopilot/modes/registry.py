"""The vehicle's modes by name: the one place a mode is registered.

``register_mode(cls)`` adds a ``Mode`` subclass (its ``name`` must be one of ArduPilot
Rover's, ``ROVER_MODES``, which gives its custom mode number); everything else asks here:
``mode(name)`` (the instance, None for a mode this vehicle has not), ``mode_names()`` (in
registration order), ``mode_by_number(n)``. Adding a mode is one module with its class and
one ``register_mode`` line in ``autopilot/modes/__init__.py``.
"""

from __future__ import annotations

from autopilot.mavlink.enums import ROVER_MODES

from .base import Mode

_MODES: dict[str, Mode] = {}


def register_mode(cls: type[Mode]) -> type[Mode]:
    """Register ``cls`` (usable as a class decorator); one instance serves every vehicle."""
    name = cls.name
    if name not in ROVER_MODES:
        raise ValueError(f"mode {name!r} is not an ArduPilot Rover mode ({sorted(ROVER_MODES)})")
    if name in _MODES:
        raise ValueError(f"mode {name} registered twice")
    _MODES[name] = cls()
    return cls


def mode(name: str) -> Mode | None:
    return _MODES.get(name)


def mode_names() -> tuple[str, ...]:
    return tuple(_MODES)


def mode_by_number(number: int) -> Mode | None:
    return next((m for m in _MODES.values() if m.number == number), None)


def describe_names(names=None) -> str:
    """'MANUAL, HOLD, AUTO, GUIDED or RTL' (for error messages)."""
    names = list(mode_names() if names is None else names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
