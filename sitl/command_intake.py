"""The SITL's CAN intake: decoded commands to the actuator. A pure core (no bus).

``CommandIntake.take(decoded, t_s)`` hands a decoded transfer (``drivers.dronecan_codec``,
from a Decoder or an in-process link) to the actuator when it is the actuator's kind of
command (``RawCommand`` for ESCs, ``GeneralisedForceCommand`` for an ideal actuator). The
actuator obeys every such command, whoever sent it, as real DroneCAN ESCs do (they do not
filter by source node); one from another node than the autopilot's is counted in
``foreign_commands`` and is not the autopilot's lockstep reply. Returns True for the
autopilot's command.
"""

from __future__ import annotations


class CommandIntake:
    def __init__(self, actuator, autopilot_node_id: int) -> None:
        self.actuator = actuator
        self.autopilot_node_id = int(autopilot_node_id)
        self.counters = {"commands": 0, "foreign_commands": 0}

    def take(self, decoded, t_s: float) -> bool:
        if not isinstance(decoded, self.actuator.command_type):
            return False
        self.actuator.command(decoded.cmd, t_s)
        if decoded.source_node_id != self.autopilot_node_id:
            self.counters["foreign_commands"] += 1
            return False
        self.counters["commands"] += 1
        return True
