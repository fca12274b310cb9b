"""The control stage: the registered controller stepped on the measurement and the
reference, and rebuilt when its parameters change (state carried over unless the
controller type changed: ``registry.rebuild``). A pure core."""

from __future__ import annotations

from core.interface import ControlOutput, Controller, Measurement, Reference


class ControlStage:
    def __init__(self, controller: Controller) -> None:
        self.controller = controller

    @property
    def name(self) -> str:
        return self.controller.name

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        return self.controller.step(meas, ref)

    def configure(self, configs, view, switched: bool) -> None:
        """The controller with the parameters in force (``configs``: ``params.configs.ParamConfigs``)."""
        from . import registry
        from .registry import member_of

        name = configs.controller
        params = getattr(configs, member_of(registry.entry(name).table))
        self.controller = registry.rebuild(self.controller, name, params, view.model, configs.box, switched)
