"""What the simulated boat's CAN nodes publish, and when: a pure core (no bus).

At step ``k`` (time ``t_k``) ``Feedback.due(k, t_s)`` lists the transfers due, as
``drivers.dronecan_codec.Publication`` (a bus frames them, an in-process link hands on what
they decode to):

* the ESC node (``[sitl] esc_node_id``): ``esc.Status`` of each thruster every
  ``1 / esc_status_rate_hz`` (from the actuator's present state) and its ``NodeStatus``
  every ``1 / node_status_rate_hz`` (health WARNING while the actuator is in its command
  timeout); an ideal actuator has no ESCs and sends its NodeStatus only;
* the power module (``battery_node_id``), with a vessel ``[battery]``: ``BatteryInfo``
  every ``1 / battery_info_rate_hz`` and its own ``NodeStatus``.
"""

from __future__ import annotations

from core.scheduler import steps_per_period
from core.thrusters import AMBIENT_K
from drivers.dronecan_codec import (BATTERY_INFO_DTID, BATTERY_STATUS_FLAG_IN_USE, BATTERY_STATUS_FLAG_OVERLOAD,
                                    ESC_STATUS_DTID, HEALTH_OK, HEALTH_WARNING, MODE_OPERATIONAL, NODE_STATUS_DTID,
                                    Publication)


class Feedback:
    def __init__(self, cfg, dt_s: float, actuator, battery=None) -> None:
        self.cfg = cfg
        self.actuator = actuator
        self.battery = battery
        self._esc_every = steps_per_period(1.0 / cfg.esc_status_rate_hz, dt_s)
        self._node_every = steps_per_period(1.0 / cfg.node_status_rate_hz, dt_s)
        self._battery_every = steps_per_period(1.0 / cfg.battery_info_rate_hz, dt_s)

    def due(self, k: int, t_s: float) -> list[Publication]:
        cfg, act = self.cfg, self.actuator
        node = cfg.esc_node_id
        out = []
        esc = getattr(act, "esc", None)
        if esc is not None and k % self._esc_every == 0:
            for i in range(len(act.specs)):
                st = esc.status(i)
                out.append(Publication(ESC_STATUS_DTID, (i, st.rpm, st.voltage_V, st.current_A, st.temperature_K,
                                                         st.power_rating_pct, st.error_count), node))
        if k % self._node_every == 0:
            health = HEALTH_WARNING if act.timed_out else HEALTH_OK  # while the actuator is in timeout
            out.append(Publication(NODE_STATUS_DTID, (int(t_s), health, MODE_OPERATIONAL, 0), node))
        bat = self.battery
        if bat is not None:
            node = cfg.battery_node_id
            if k % self._battery_every == 0:
                flags = BATTERY_STATUS_FLAG_IN_USE | (BATTERY_STATUS_FLAG_OVERLOAD if bat.limited_steps else 0)
                out.append(Publication(
                    BATTERY_INFO_DTID, (bat.voltage_V, bat.current_A, AMBIENT_K, bat.remaining_Wh, bat.spec.energy_Wh,
                                        100.0 * bat.soc, flags, 0, 0), node,
                    {"average_power_10sec_W": bat.average_power_W,
                     "model_name": f"SITL {bat.spec.cells_series}S Li-ion"}))
            if k % self._node_every == 0:
                out.append(Publication(NODE_STATUS_DTID, (int(t_s), HEALTH_OK, MODE_OPERATIONAL, 0), node))
        return out
