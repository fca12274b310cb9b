"""Who is on the thruster bus. Pure core: fed decoded DroneCAN transfers
(``drivers.dronecan_codec.Decoder`` output, read by duck typing: ``kind`` and
``source_node_id``) and the caller's time; no bus, no clock.

* ESC feedback (``esc.Status``) is used only from the configured ESC node ids
  (``feed`` returns True); from any other node it is counted in ``foreign_esc_status``;
  likewise the power module's ``BatteryInfo``, only from the battery node ids (others:
  ``foreign_battery_info``).
* A transfer carrying the autopilot's own node id is a node-id conflict: the autopilot
  never receives what it sends (python-can's socketcan, virtual and can_remote buses do
  not echo a bus's own frames unless ``receive_own_messages``, which the autopilot leaves
  off), so another node uses its id.
* A ``RawCommand`` from any other node is a second publisher: the ESCs obey every
  ``RawCommand`` on the bus, so someone else is driving the thrusters.

Either is a condition once confirmed: a node sends two such transfers with consecutive
transfer ids (as every DroneCAN publisher numbers its transfers), or three of any ids,
within ``hold_s``; a lone well-formed frame in random garbage does not disarm the boat
(docs/trust.md). ``condition(now_s)`` is its reason while such transfers keep arriving
(the latest within ``hold_s``), else None; ``take_new()`` gives each new one once (the
runner's event, STATUSTEXT and action).
"""

from __future__ import annotations

from collections import deque
from typing import Any, Iterable

#: a node's transfers of a suspicious kind within ``hold_s`` that confirm it, whatever their ids
_CONFIRM_ANY = 3


class CanMonitor:
    """The thruster bus's trust checks (module doc). ``stats`` counts what was seen."""

    def __init__(self, own_node_id: int, esc_node_ids: Iterable[int], hold_s: float = 1.0,
                 battery_node_ids: Iterable[int] = ()) -> None:
        if not hold_s > 0.0:
            raise ValueError(f"can monitor: hold_s must be > 0, got {hold_s!r}")
        self.own_node_id = int(own_node_id)
        self.esc_node_ids = frozenset(int(n) for n in esc_node_ids)
        if self.own_node_id in self.esc_node_ids:
            raise ValueError(f"can monitor: node id {self.own_node_id} is both the autopilot's and an ESC's")
        self.battery_node_ids = frozenset(int(n) for n in battery_node_ids)
        if self.own_node_id in self.battery_node_ids:
            raise ValueError(f"can monitor: node id {self.own_node_id} is both the autopilot's and a battery's")
        self.hold_s = float(hold_s)
        self.stats: dict[str, int] = {"esc_status": 0, "foreign_esc_status": 0, "node_id_conflicts": 0,
                                      "foreign_raw_commands": 0, "battery_info": 0, "foreign_battery_info": 0}
        #: node ids seen publishing RawCommand (the autopilot's own id when it was a conflict)
        self.publishers: set[int] = set()
        self._seen: dict[tuple[str, int], deque[tuple[float, int]]] = {}  # (kind, node) -> (t, tid)
        self._active: dict[str, tuple[str, float]] = {}   # kind -> (reason, time of its latest transfer)
        self._new: list[tuple[float, str]] = []

    def feed(self, msg: Any, now_s: float) -> bool:
        """Take one decoded transfer at ``now_s``; True if it is ESC or battery feedback to use."""
        kind = getattr(msg, "kind", None)
        src = getattr(msg, "source_node_id", None)
        if src == self.own_node_id:
            self.stats["node_id_conflicts"] += 1
            if kind == "raw_command":
                self.publishers.add(src)
            self._note("conflict", msg, now_s, f"CAN node-id conflict: node {src} (this autopilot's id) sent a "
                                               f"{_NAMES.get(kind, kind)} it did not send")
            return False
        if kind == "raw_command":
            self.stats["foreign_raw_commands"] += 1
            self.publishers.add(src)
            self._note("publisher", msg, now_s, f"second RawCommand publisher on CAN: node {src}")
            return False
        if kind == "esc_status":
            if src in self.esc_node_ids:
                self.stats["esc_status"] += 1
                return True
            self.stats["foreign_esc_status"] += 1
        elif kind == "battery_info":
            if src in self.battery_node_ids:
                self.stats["battery_info"] += 1
                return True
            self.stats["foreign_battery_info"] += 1
        return False

    def _note(self, kind: str, msg: Any, now_s: float, reason: str) -> None:
        if kind in self._active:   # confirmed already: it goes on (one trip, the first reason)
            self._active[kind] = (self._active[kind][0], now_s)
            return
        tid = getattr(msg, "transfer_id", -1)
        seen = self._seen.setdefault((kind, msg.source_node_id), deque())
        while seen and now_s - seen[0][0] > self.hold_s:
            seen.popleft()
        confirmed = len(seen) + 1 >= _CONFIRM_ANY or any(prev == (tid - 1) & 0x1F for _, prev in seen)
        seen.append((now_s, tid))
        if confirmed:
            self._active[kind] = (reason, now_s)
            self._new.append((now_s, reason))

    def condition(self, now_s: float) -> str | None:
        """The reason of the earliest condition still active at ``now_s``, else None."""
        for kind, (_, last) in list(self._active.items()):
            if now_s - last > self.hold_s:
                del self._active[kind]
        return next((reason for reason, _ in self._active.values()), None)

    def take_new(self) -> list[tuple[float, str]]:
        """The conditions that began since the last call, as (time, reason), once each."""
        new, self._new = self._new, []
        return new

    def summary(self) -> dict:
        return {**self.stats, "publishers": sorted(self.publishers), "esc_node_ids": sorted(self.esc_node_ids),
                "battery_node_ids": sorted(self.battery_node_ids)}


_NAMES = {"raw_command": "RawCommand", "esc_status": "esc.Status", "node_status": "NodeStatus",
          "battery_info": "BatteryInfo"}
