"""SITL configuration at the edge: the scenario's ``[environment]`` and
``[initial_state]`` tables into environment components and a state vector."""

from __future__ import annotations

import math
from typing import Any

from autopilot.config import ConfigError

from .environment import Calm, Environment, Sum
from .environment.config import COMPONENT_NAMES, components_from_table
from .environment.paper_disturbance import PaperDisturbance

STATE_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


def _number(table: dict[str, Any], key: str, where: str, default: float) -> float:
    val = table.get(key, default)
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise ConfigError(f"[{where}].{key} must be a finite number, got {val!r}")
    return float(val)


def build_environment(table: dict[str, Any], where: str = "environment", seed: int = 0) -> Environment:
    """``disturbance = "paper" | "none"`` (eq 52) and ``disturbance_gain``; the current,
    wind and waves are the sub-tables ``[environment.current]``, ``[environment.wind]``,
    ``[environment.waves]`` (``sitl.environment.config``), seeded from ``seed``."""
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    known = {"disturbance", "disturbance_gain", *COMPONENT_NAMES}
    for key in table:
        if key not in known:
            raise ConfigError(f"unknown field [{where}].{key} (known: {', '.join(sorted(known))})")
    parts: list[Environment] = []
    kind = table.get("disturbance", "none")
    if kind == "paper":
        parts.append(PaperDisturbance(_number(table, "disturbance_gain", where, 1.0)))
    elif kind != "none":
        raise ConfigError(f"[{where}].disturbance must be 'paper' or 'none', got {kind!r}")
    parts += components_from_table(table, where, seed)
    if not parts:
        return Calm()
    return parts[0] if len(parts) == 1 else Sum(parts)


def initial_state(table: dict[str, Any], where: str = "initial_state") -> list[float]:
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    for key in table:
        if key not in STATE_FIELDS:
            raise ConfigError(f"unknown field [{where}].{key} (known: {', '.join(STATE_FIELDS)})")
    return [_number(table, k, where, 0.0) for k in STATE_FIELDS]
