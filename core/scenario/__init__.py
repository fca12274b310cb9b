"""Scenario files (``core/scenarios/*.toml``) and their per-process views: ``file``, ``views``."""

from .file import (DEFAULT_SCENARIO, SCENARIO_DIR, Scenario, ScenarioError, load_scenario, read_scenario_data,
                   scenario_errors, scenario_from_data, shipped_scenarios)
from .views import AutopilotView, RobustDesign, SitlView

__all__ = ["DEFAULT_SCENARIO", "SCENARIO_DIR", "Scenario", "ScenarioError", "load_scenario", "read_scenario_data",
           "scenario_errors", "scenario_from_data", "shipped_scenarios", "AutopilotView", "RobustDesign", "SitlView"]
