"""The autopilot's part of a scenario, built from its view: settings, trajectory, controllers.

``autopilot_setup(view)`` checks every autopilot table of the scenario (``[autopilot]``,
``[trajectory]``, ``[controller]`` and its sub-tables) by building them once, and raises
``ScenarioError`` naming the file and field. It reads only ``core.scenario.AutopilotView``:
home, nominal model, force box and limits are the autopilot's own, never the simulator's.

The SMC baseline's switching gains follow ``smc_baseline.switching_gains`` from the view's
``RobustDesign``: the disturbance bound the design assumes (``[autopilot.design]``, or the
one ``tools.compose`` gives, the simulated environment's ``bound()``; zero when the
autopilot runs alone on a file that declares none) and the vessel file's unmodeled terms,
with ``U`` the reference speed bound plus ``lambda``. docs/scenarios.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.interface import Controller
from core.scenario import AutopilotView, ScenarioError, scenario_errors

from .config import AutopilotConfig, autopilot_config
from .control import registry
from .control.registry import CONTROLLERS, DesignInputs
from .control.smc_baseline import switching_gains
from .guidance.config import build_trajectory
from .guidance.trajectory import Trajectory

#: the reference speed bound of a run samples at most this many times (a month-long run starts at once)
SPEED_SAMPLES = 100_001


@dataclass(frozen=True)
class AutopilotSetup:
    view: AutopilotView
    config: AutopilotConfig

    def make_trajectory(self) -> Trajectory:
        return build_trajectory(self.view.trajectory_table)

    def reference_speed_bound_mps(self) -> float:
        """The largest reference speed over the run (sampled each second; a run longer than
        :data:`SPEED_SAMPLES` s at that many evenly spaced times)."""
        traj = self.make_trajectory()
        n = int(self.view.t_final_s) + 1
        step = 1.0 if n <= SPEED_SAMPLES else self.view.t_final_s / (SPEED_SAMPLES - 1)
        return max(math.hypot(r.vx_mps, r.vy_mps)
                   for r in (traj.sample(float(k) * step) for k in range(min(n, SPEED_SAMPLES))))

    def smc_gains(self) -> tuple[float, float]:
        """The sliding-mode baseline's switching gains ``(k_u_N, k_r_Nm)`` (module docstring)."""
        d = self.view.design
        lam = registry.controller_params("asmc", DesignInputs(self.view.model, self.view.controller_table)).lam
        return switching_gains(d.disturbance_u_N, d.disturbance_r_Nm, d.unmodeled_u, d.unmodeled_r,
                               self.reference_speed_bound_mps() + lam)

    def design_inputs(self) -> DesignInputs:
        """What the registry's design rules may use (the costly ones computed on demand)."""
        v = self.view
        return DesignInputs(v.model, v.controller_table, self.smc_gains, vessel=v, dt_s=v.dt_s,
                            reference_speed_mps=self.reference_speed_bound_mps)

    def make_controller(self, name: str | None = None) -> Controller:
        return registry.build(name or self.view.controller, self.design_inputs(), self.view.force_box, self.view.dt_s)


def autopilot_setup(view: AutopilotView) -> AutopilotSetup:
    """Build and check the autopilot's part of a scenario (module docstring)."""
    src = view.source
    if view.controller not in CONTROLLERS:
        raise ScenarioError(f"{src}: field [controller].type must be one of {', '.join(CONTROLLERS)}, "
                            f"got {view.controller!r}")
    for key in view.controller_table:
        if key not in registry.tables():
            raise ScenarioError(f"{src}: unknown field [controller].{key}")
        if not isinstance(view.controller_table[key], dict):
            raise ScenarioError(f"{src}: [controller.{key}] must be a table")
    with scenario_errors(src):
        setup = AutopilotSetup(view, autopilot_config(view.settings_table))
        setup.make_trajectory()
        for name in CONTROLLERS:
            setup.make_controller(name)
    return setup

