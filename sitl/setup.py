"""The SITL's part of a scenario, built from its view: settings, sensors, start state, environment.

``sitl_setup(view)`` checks every SITL table of the scenario (``[sitl]``, ``[sensors]``,
``[initial_state]``, ``[environment]``) by building them once, and raises
``ScenarioError`` naming the file and field. It reads only ``core.scenario.SitlView``.
``disturbance_bound()`` is the environment's bound on ``(d_u, d_r)``: what ``tools.compose``
hands the autopilot as its robust design's assumption when the file declares none.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.scenario import SitlView, scenario_errors

from .config import SitlConfig, build_environment, initial_state, sensor_config, sitl_config
from .environment import Environment
from .sensors import SensorConfig


@dataclass(frozen=True)
class SitlSetup:
    view: SitlView
    config: SitlConfig
    sensors: SensorConfig
    initial_state: tuple[float, ...]

    def make_environment(self) -> Environment:
        return build_environment(self.view.environment_table, seed=self.view.seed)

    def disturbance_bound(self) -> tuple[float, float]:
        """``(sup|d_u| [N], sup|d_r| [N m])`` of the simulated environment (``Environment.bound``)."""
        bu, _, br = self.make_environment().bound()
        return bu, br


def sitl_setup(view: SitlView) -> SitlSetup:
    """Build and check the SITL's part of a scenario (module docstring)."""
    with scenario_errors(view.source):
        sensors = sensor_config(view.sensors_table, home=view.home)
        setup = SitlSetup(view, sitl_config(view.settings_table), sensors,
                          tuple(initial_state(view.initial_state_table)))
        setup.make_environment()
    return setup
