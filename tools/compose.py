"""A scenario composed for both processes: ``tools`` is the one layer that sees both parts.

``compose(scenario)`` builds the SITL's part, then the autopilot's, giving the autopilot's
robust design the simulated environment's disturbance bound when the file declares none
(``[autopilot.design]``): the SMC baseline's gains are then the ones a designer who knows
the environment would choose (docs/scenarios.md). Every table of the
file is checked here, so a bad field is a ``ScenarioError`` before anything runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from autopilot.setup import AutopilotSetup, autopilot_setup
from core.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from sitl.setup import SitlSetup, sitl_setup


@dataclass(frozen=True)
class Composed:
    scenario: Scenario
    autopilot: AutopilotSetup
    sitl: SitlSetup

    @property
    def design_disturbance(self) -> tuple[float, float]:
        """The disturbance bound the autopilot's robust design was given (``--design-disturbance``)."""
        d = self.autopilot.view.design
        return d.disturbance_u_N, d.disturbance_r_Nm


def compose(scenario: Scenario) -> Composed:
    sitl = sitl_setup(scenario.sitl_view())
    bound = scenario.design_disturbance or sitl.disturbance_bound()
    return Composed(scenario, autopilot_setup(scenario.autopilot_view(bound)), sitl)


def load_composed(name_or_path: str | Path = DEFAULT_SCENARIO) -> Composed:
    return compose(load_scenario(name_or_path))
