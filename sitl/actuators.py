"""The vessel's actuator, as the SITL simulates it: commands in, generalised forces out.

One stage, two models, chosen by the vessel file (``core.vessel``, ``VesselModel.actuator``):

* ``ThrusterActuator`` (``[[thrusters]]``): the ESCs and propellers of ``sitl/thrusters.py``
  (RawCommand int14 values, deadband, propeller lag, thrust curves, command timeout) and
  the generalised forces of the thrusts (``core.thrusters.generalised_forces``);
* ``IdealActuator`` (``[actuator] type = "generalised_force"``): the paper's plant, where the
  commanded ``(tau_u, tau_r)`` enters eq (4) at once, saturated by eq (2) (the vessel's
  ``[limits]``), with the same command timeout (zero force when commands stop).

Both: ``command(decoded, now_s)`` takes a decoded CAN command (``drivers.dronecan_codec``:
``RawCommand`` for thrusters, ``GeneralisedForceCommand`` for the ideal actuator; other
kinds are not theirs), ``step(now_s, dt_s)`` advances over one control period and returns
the forces held over it, ``power_W()`` the electrical load on the battery. Pure cores: no
bus, no clock.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Sequence

from core.interface import ForceBox
from core.thrusters import ThrusterSpec, generalised_forces
from drivers.dronecan_codec import GeneralisedForceCommand, RawCommand

from .battery import propulsion_power_W
from .thrusters import EscEmulator


class ThrusterActuator:
    """ESCs + propellers (``EscEmulator``) and their generalised forces."""

    kind: ClassVar[str] = "thrusters"
    command_type: ClassVar[type] = RawCommand

    def __init__(self, specs: Sequence[ThrusterSpec], command_timeout_s: float) -> None:
        self.specs = tuple(specs)
        self.esc = EscEmulator(self.specs, command_timeout_s=command_timeout_s)

    def command(self, values: Sequence[int], now_s: float) -> bool:
        return self.esc.command(values, now_s)

    def step(self, now_s: float, dt_s: float) -> tuple[float, float]:
        self.esc.step(now_s, dt_s)
        return generalised_forces(self.esc.thrusts_N(), self.specs)

    def thrusts_N(self) -> tuple[float, ...]:
        return self.esc.thrusts_N()

    def power_W(self) -> float:
        return propulsion_power_W(self.esc.thrusts_N(), self.specs)

    @property
    def timed_out(self) -> bool:
        return self.esc.timed_out

    @property
    def last_command_s(self) -> float | None:
        return self.esc.last_command_s

    def summary(self) -> dict[str, int]:
        return {"accepted": self.esc.accepted_count, "rejected": self.esc.rejected_count,
                "timeouts": self.esc.timeout_count}


class IdealActuator:
    """The commanded generalised forces at once, within the force box (eq 2); zero after
    ``command_timeout_s`` without a command (or before the first)."""

    kind: ClassVar[str] = "generalised_force"
    command_type: ClassVar[type] = GeneralisedForceCommand
    specs: tuple = ()

    def __init__(self, box: ForceBox, command_timeout_s: float) -> None:
        if not command_timeout_s > 0.0:
            raise ValueError("command_timeout_s must be > 0")
        self.box = box
        self.command_timeout_s = float(command_timeout_s)
        self._cmd = (0.0, 0.0)
        self._last_cmd_s: float | None = None
        self.timed_out = True
        self.accepted = self.rejected = self.timeouts = 0

    def command(self, forces: Sequence[float], now_s: float) -> bool:
        """``(tau_u_N, tau_r_Nm)``, finite, or the command is refused (the last one stays)."""
        try:
            tu, tr = (float(f) for f in forces)
            ok = math.isfinite(tu) and math.isfinite(tr) and math.isfinite(now_s)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            self.rejected += 1
            return False
        self._cmd = self.box.saturate(tu, tr)
        self._last_cmd_s = float(now_s)
        self.accepted += 1
        return True

    def step(self, now_s: float, dt_s: float) -> tuple[float, float]:
        stale = self._last_cmd_s is None or now_s - self._last_cmd_s > self.command_timeout_s
        if stale and not self.timed_out:
            self.timeouts += 1
        self.timed_out = stale
        return (0.0, 0.0) if stale else self._cmd

    def thrusts_N(self) -> tuple[float, ...]:
        return ()

    def power_W(self) -> float:
        return 0.0   # an ideal actuator draws nothing (the battery sees the hotel load alone)

    @property
    def last_command_s(self) -> float | None:
        return self._last_cmd_s

    def summary(self) -> dict[str, int]:
        return {"accepted": self.accepted, "rejected": self.rejected, "timeouts": self.timeouts}


def make_actuator(vessel: Any, command_timeout_s: float) -> ThrusterActuator | IdealActuator:
    """The vessel's declared actuator (``VesselModel.actuator``)."""
    if vessel.actuator == IdealActuator.kind:
        return IdealActuator(vessel.force_box(), command_timeout_s)
    if not vessel.thrusters:
        raise ValueError(f"vessel {vessel.name} has no [[thrusters]]: the SITL drives the hull through its ESCs")
    return ThrusterActuator(vessel.thrusters, command_timeout_s)
