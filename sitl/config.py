"""SITL configuration at the edge: the scenario's ``[environment]`` and
``[initial_state]`` tables into environment components and a state vector."""

from __future__ import annotations

from typing import Any

from dataclasses import dataclass

from core.fields import ConfigError, replace_from_table
from core.fields import number_field as _num

from .environment import Calm, Environment, Sum
from .environment.config import COMPONENT_NAMES, components_from_table
from .environment.paper_disturbance import PaperDisturbance

STATE_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


@dataclass(frozen=True, slots=True)
class SitlConfig:
    """The SITL process's own settings (scenario table ``[sitl]``)."""

    esc_timeout_s: float = 0.3             # a real ESC stops when commands stop (vessels.md 4)
    esc_status_rate_hz: float = 10.0       # uavcan.equipment.esc.Status per ESC
    node_status_rate_hz: float = 1.0       # uavcan.protocol.NodeStatus
    esc_node_id: int = 20                  # the ESC node on the thruster bus
    autopilot_node_id: int = 10            # RawCommands from other nodes are counted, not obeyed
    lockstep_timeout_s: float = 2.0        # wall time to wait for a command before running free
    heartbeat_rate_hz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("esc_timeout_s", "esc_status_rate_hz", "node_status_rate_hz", "lockstep_timeout_s", "heartbeat_rate_hz"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        for name in ("esc_node_id", "autopilot_node_id"):
            if not 1 <= getattr(self, name) <= 127:
                raise ValueError(f"{name} must be in 1..127")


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
