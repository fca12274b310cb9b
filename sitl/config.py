"""SITL configuration at the edge: the scenario's ``[environment]`` and
``[initial_state]`` tables into environment components and a state vector."""

from __future__ import annotations

from typing import Any

from dataclasses import dataclass

from core.fields import ConfigError, check_fields, replace_from_table, spec
from core.fields import number_field as _num

from .environment import Calm, Environment, Sum
from .environment.config import COMPONENT_NAMES, components_from_table
from .environment.paper_disturbance import PaperDisturbance

STATE_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


@dataclass(frozen=True, slots=True)
class SitlConfig:
    """The SITL process's own settings (scenario table ``[sitl]``)."""

    esc_timeout_s: float = spec(0.3, "s", "A real ESC stops when commands stop (vessels.md 4)", gt=0.0)
    esc_status_rate_hz: float = spec(10.0, "Hz", "uavcan.equipment.esc.Status rate per ESC", gt=0.0)
    node_status_rate_hz: float = spec(1.0, "Hz", "uavcan.protocol.NodeStatus rate", gt=0.0)
    esc_node_id: int = spec(20, "", "The ESC node on the thruster bus", ge=1, le=127)
    autopilot_node_id: int = spec(10, "", "RawCommands from other nodes are counted, not obeyed", ge=1, le=127)
    lockstep_timeout_s: float = spec(2.0, "s", "Wall time to wait for a command before running free", gt=0.0)
    heartbeat_rate_hz: float = spec(1.0, "Hz", "MAVLink HEARTBEAT rate", gt=0.0)

    def __post_init__(self) -> None:
        check_fields(self, "sitl")


def sitl_config(table: dict[str, Any], where: str = "sitl") -> SitlConfig:
    return replace_from_table(SitlConfig(), table, where)


def sensor_config(table: dict[str, Any], where: str = "sensors", home=None):
    """``[sensors]`` (without ``home``: the scenario's, ``core.scenario``) into a ``SensorConfig``."""
    from .sensors import SensorConfig

    return replace_from_table(SensorConfig() if home is None else SensorConfig(home=home), table, where)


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
        parts.append(PaperDisturbance(_num(table, "disturbance_gain", where, 1.0)))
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
    return [_num(table, k, where, 0.0) for k in STATE_FIELDS]
