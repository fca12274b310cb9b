"""One view per process of a scenario: the part each process reads, nothing more.

* ``AutopilotView``: home, the nominal model (the vessel file's nominal part), force box
  and actuator (thrusters, or the ideal generalised-force actuator), the navigation source
  the boat has (``[sensors] model``), the controller and its tables, the trajectory, the
  ``[autopilot]`` settings and ``RobustDesign``, what a robust controller (the SMC
  baseline) assumes known.
* ``SitlView``: the true vessel, environment, sensors, start state, ``[sitl]`` settings.

Both share the run's timing and the home (``[home]``; ``[sensors].home`` in older files).
Plain records of numbers and tables; the builders are ``autopilot.setup`` and
``sitl.setup``. Rules and reasons: docs/scenarios.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from core.geodesy import Home
from core.interface import ForceBox, NominalModel
from core.vessel import VesselModel


#: the navigation sources a scenario's ``[sensors] model`` names: a GNSS/INS (the SITL's
#: sensors, ``sitl/sensors.py``) or the ideal full-state source (``sitl/nav_source.py``)
NAV_MODELS = ("gnss_ins", "state")


@dataclass(frozen=True)
class RobustDesign:
    """The uncertainty a robust design assumes known: the disturbance bound
    ``sup|d_u|`` [N], ``sup|d_r|`` [N m], and the unmodeled damping of eq (51) as
    ``(d_ii, quadratic, cubic)`` for surge and yaw (the vessel file's uncertain terms)."""

    disturbance_u_N: float = 0.0
    disturbance_r_Nm: float = 0.0
    unmodeled_u: tuple[float, float, float] = (0.0, 0.0, 0.0)
    unmodeled_r: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("disturbance_u_N", "disturbance_r_Nm"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val >= 0.0):
                raise ValueError(f"design: {name} must be a finite number >= 0, got {val!r}")


@dataclass(frozen=True)
class _Run:
    name: str
    source: str
    t_final_s: float
    control_rate_hz: float
    steady_after_s: float
    home: Home

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz


@dataclass(frozen=True)
class AutopilotView(_Run):
    vessel_name: str = ""
    model: NominalModel = field(default_factory=NominalModel)
    force_box: ForceBox = field(default_factory=ForceBox)
    thrusters: tuple = ()
    controller: str = "asmc"
    controller_table: dict[str, Any] = field(default_factory=dict, repr=False)
    trajectory_table: dict[str, Any] = field(default_factory=dict, repr=False)
    settings_table: dict[str, Any] = field(default_factory=dict, repr=False)   # [autopilot] without sub-tables
    design: RobustDesign = field(default_factory=RobustDesign)
    #: the navigation rate the scenario's ``[sensors]`` declare (None: the simulator's default)
    nav_rate_hz: float | None = None
    #: the navigation source the boat has (``[sensors] model``): ``gnss_ins`` or ``state``
    nav_model: str = "gnss_ins"
    #: the vessel's actuator (``VesselModel.actuator``): ``thrusters`` or ``generalised_force``
    actuator: str = "thrusters"
    #: the vessel file's admissible yaw rate ``[limits] r_max_radps`` (inf: not stated)
    r_max_radps: float = float("inf")

    def __post_init__(self) -> None:
        if self.nav_model not in NAV_MODELS:
            raise ValueError(f"[sensors] model must be one of {', '.join(NAV_MODELS)}, got {self.nav_model!r}")


@dataclass(frozen=True)
class SitlView(_Run):
    vessel: VesselModel | None = None
    seed: int = 0
    substeps: int = 1
    environment_table: dict[str, Any] = field(default_factory=dict, repr=False)
    initial_state_table: dict[str, Any] = field(default_factory=dict, repr=False)
    sensors_table: dict[str, Any] = field(default_factory=dict, repr=False)    # without home
    settings_table: dict[str, Any] = field(default_factory=dict, repr=False)   # [sitl]
