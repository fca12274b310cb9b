"""Allocation and the CAN command: a control step's forces to what goes on the thruster bus.
A pure core: no bus, no clock.

One stage per actuator kind (the vessel file's, ``core.vessel``), the same calls:

* ``ThrusterCommand`` (``[[thrusters]]``): ``allocate(tau_u, tau_r)`` inverts the geometry
  and thrust curves (``allocation.TwinThrusterAllocator``: yaw priority, deadband, int14
  quantisation) into one RawCommand value per ESC; ``guard`` applies the reversal guard
  (``reversal_guard``: HOLD asks for one); ``publication`` is the
  ``uavcan.equipment.esc.RawCommand`` the autopilot's node sends;
* ``ForceCommand`` (``[actuator] type = "generalised_force"``, the paper's plant): the
  forces themselves (``usv.actuator.GeneralisedForceCommand``, float64), nothing to
  allocate or guard.

``allocate`` also returns the surge force the actuator will realise (HOLD's station keeping
measures it); ``zero`` is the all-stop command. A non-finite demand never reaches the bus
(the allocator maps it to zero).
"""

from __future__ import annotations

from typing import ClassVar

from drivers.dronecan_codec import FORCE_COMMAND_DTID, RAW_COMMAND_DTID, Publication

from .allocation import TwinThrusterAllocator
from .reversal_guard import ReversalGuard


class ThrusterCommand:
    kind: ClassVar[str] = "thrusters"

    def __init__(self, thrusters, node_id: int) -> None:
        if not thrusters:
            raise ValueError("no [[thrusters]] to allocate to")
        self.allocator = TwinThrusterAllocator(thrusters)
        self.reversal_guard = ReversalGuard(len(thrusters))
        self.node_id = int(node_id)
        self.n_esc = len(thrusters)
        self.zero = (0,) * self.n_esc

    def allocate(self, tau_u_N: float, tau_r_Nm: float) -> tuple[tuple[int, ...], float]:
        return self.allocator.raw_and_surge(tau_u_N, tau_r_Nm)

    def guard(self, values: tuple[int, ...], now_s: float, interval_s: float) -> tuple[int, ...]:
        return self.reversal_guard.apply(values, now_s, interval_s)

    def publication(self, values) -> Publication:
        return Publication(RAW_COMMAND_DTID, (values,), self.node_id)


class ForceCommand:
    kind: ClassVar[str] = "generalised_force"
    n_esc = 0
    zero = (0.0, 0.0)

    def __init__(self, node_id: int) -> None:
        self.node_id = int(node_id)

    def allocate(self, tau_u_N: float, tau_r_Nm: float) -> tuple[tuple[float, float], float]:
        tu = tau_u_N if tau_u_N == tau_u_N and abs(tau_u_N) != float("inf") else 0.0
        tr = tau_r_Nm if tau_r_Nm == tau_r_Nm and abs(tau_r_Nm) != float("inf") else 0.0
        return (tu, tr), tu

    def guard(self, values, now_s: float, interval_s: float):
        return values

    def publication(self, values) -> Publication:
        return Publication(FORCE_COMMAND_DTID, (values[0], values[1]), self.node_id)


def make_command(view, node_id: int) -> ThrusterCommand | ForceCommand:
    """The command stage of the vessel's actuator (``AutopilotView.actuator``)."""
    if view.actuator == ForceCommand.kind:
        return ForceCommand(node_id)
    if not view.thrusters:
        raise ValueError(f"vessel {view.vessel_name} has no [[thrusters]] to allocate to")
    return ThrusterCommand(view.thrusters, node_id)
