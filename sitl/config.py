"""SITL configuration at the edge: the scenario's ``[environment]`` and
``[initial_state]`` tables into environment components and a state vector."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from core.fields import ConfigError, check_fields, read_table, replace_from_table, spec

from .environment import Calm, Environment, Sum
from .environment.config import COMPONENT_NAMES, components_from_table
from .environment.paper_disturbance import PaperDisturbance



@dataclass(frozen=True, slots=True)
class InitialState:
    """``[initial_state]``: the state the run starts from (NED, body velocities)."""

    x_m: float = spec(0.0, "m", "North position")
    y_m: float = spec(0.0, "m", "East position")
    psi_rad: float = spec(0.0, "rad", "Heading from north, clockwise")
    u_mps: float = spec(0.0, "m/s", "Surge speed")
    v_mps: float = spec(0.0, "m/s", "Sway speed")
    r_radps: float = spec(0.0, "rad/s", "Yaw rate")


STATE_FIELDS = tuple(f.name for f in dataclasses.fields(InitialState))


@dataclass(frozen=True, slots=True)
class EnvironmentFields:
    """``[environment]``'s own keys (its sub-tables: ``sitl.environment.config``)."""

    disturbance: str = spec("none", "", "The paper's disturbance of eq (52), or none", choices=("none", "paper"))
    disturbance_gain: float = spec(1.0, "", "Scale of the eq (52) disturbance")


@dataclass(frozen=True, slots=True)
class SitlConfig:
    """The SITL process's own settings (scenario table ``[sitl]``)."""

    esc_timeout_s: float = spec(0.3, "s", "A real ESC stops when commands stop (vessels.md 4)", gt=0.0)
    esc_status_rate_hz: float = spec(10.0, "Hz", "uavcan.equipment.esc.Status rate per ESC", gt=0.0)
    node_status_rate_hz: float = spec(1.0, "Hz", "uavcan.protocol.NodeStatus rate", gt=0.0)
    esc_node_id: int = spec(20, "", "The ESC node on the thruster bus", ge=1, le=127)
    autopilot_node_id: int = spec(10, "", "Whose RawCommand is the lockstep reply (the ESCs obey any; others are counted)", ge=1, le=127)
    lockstep_timeout_s: float = spec(2.0, "s", "Wall time to wait for a command before running free", gt=0.0)
    heartbeat_rate_hz: float = spec(1.0, "Hz", "MAVLink HEARTBEAT rate", gt=0.0)
    battery_info_rate_hz: float = spec(2.0, "Hz", "uavcan.equipment.power.BatteryInfo rate (the vessel's [battery])",
                                       gt=0.0)
    battery_node_id: int = spec(21, "", "The power module (battery monitor) node on the thruster bus", ge=1, le=127)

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
    env = EnvironmentFields(**read_table(EnvironmentFields, {k: v for k, v in table.items()
                                                             if k not in COMPONENT_NAMES}, where))
    parts: list[Environment] = []
    if env.disturbance == "paper":
        parts.append(PaperDisturbance(env.disturbance_gain))
    parts += components_from_table(table, where, seed)
    if not parts:
        return Calm()
    return parts[0] if len(parts) == 1 else Sum(parts)


def initial_state(table: dict[str, Any], where: str = "initial_state") -> list[float]:
    state = InitialState(**read_table(InitialState, table, where))
    return [getattr(state, k) for k in STATE_FIELDS]
