"""PLACEHOLDER: replaced by the LOS + PID baseline."""
from __future__ import annotations
from dataclasses import dataclass
from .interface import ControlOutput, ForceBox, Measurement, NominalModel, Reference


@dataclass(frozen=True, slots=True)
class LosPidParams:
    @classmethod
    def from_model(cls, model: NominalModel) -> "LosPidParams":
        return cls()


class LosPid:
    name = "los_pid"

    def __init__(self, params, model, box, dt_s):
        self.params, self.model, self.box, self.dt_s = params, model, box, dt_s

    def reset(self) -> None:
        pass

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        return ControlOutput(0.0, 0.0, 0.0, 0.0)
