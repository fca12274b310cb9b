"""CAN intake: decoded transfers from the thruster bus (ESC feedback, the power module's
battery reports, other nodes). A pure core: fed decoded messages (``drivers.dronecan_codec``,
from a Decoder or an in-process link), the autopilot's time and a wall time.

Every transfer goes through the bus's trust (``can_monitor``: only the configured ESC and
battery nodes are used; a node-id conflict or a second RawCommand publisher is a
conflict, given once by ``take_conflicts``); the ESC node's ``esc.Status`` gives the
propellers' rpm (``esc_rpm``) and the time ESC feedback last came (the pre-arm check
"ESCs reporting"); the battery node's ``BatteryInfo`` feeds the ``battery_monitor``.
"""

from __future__ import annotations

import math

from drivers.dronecan_codec import BatteryInfo, EscStatus

from .battery_monitor import BatteryMonitor
from .can_monitor import CanMonitor

#: ESC feedback older than this (wall s) is "not reporting" (the pre-arm check)
ESC_REPORT_TIMEOUT_S = 2.0


class CanIntake:
    def __init__(self, cfg, n_esc: int) -> None:
        self.monitor = CanMonitor(cfg.node_id, (cfg.esc_node_id,), battery_node_ids=(cfg.battery_node_id,))
        self.battery = BatteryMonitor()   # BatteryInfo from the battery node; the BATT_* check
        self.n_esc = int(n_esc)
        self.esc_rpm = [0] * self.n_esc
        self._esc_status_wall = -math.inf
        self.esc_status = 0

    def feed(self, dec, now_s: float, wall_s: float) -> None:
        """One decoded transfer (None: a frame that completed nothing) at ``now_s``."""
        if dec is None or not self.monitor.feed(dec, now_s):
            return
        if isinstance(dec, EscStatus) and dec.esc_index < self.n_esc:
            self.esc_rpm[dec.esc_index] = dec.rpm
            self._esc_status_wall = wall_s
            self.esc_status += 1
        elif isinstance(dec, BatteryInfo):
            self.battery.feed(dec, now_s)

    def escs_reporting(self, wall_s: float) -> bool:
        """ESC feedback within ``ESC_REPORT_TIMEOUT_S`` of wall time (always, for an actuator
        without ESCs: nothing to wait for)."""
        return self.n_esc == 0 or wall_s - self._esc_status_wall < ESC_REPORT_TIMEOUT_S

    def take_conflicts(self) -> list[tuple[float, str]]:
        return self.monitor.take_new()
