"""Inputs from outside a run, and what they changed: the evidence ``summary.json`` gives.

A headless run's figures depend on nothing outside it unless something on its ground-station
link changes the vehicle. Two records, both pure (fed messages and marks, no clock):

- :class:`GcsSeen`: every system heard on the link, with the first and last time it was
  heard (simulated time of the autopilot), its HEARTBEATs as a ground station and its
  messages: ``summary.json`` ``gcs.seen``;
- :class:`OutsideChanges`: each change an outside message or a ground-station-link
  failsafe made to the vehicle (mode, arming, mission, fence and rally, parameters, guided
  target, speed, signing, manual input), found by comparing a :class:`VehicleMark` taken
  before and after the message (or the failsafe check): ``summary.json`` ``outside_inputs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

MAV_TYPE_GCS = 6
#: at most this many changes are listed one by one (the counts go on)
MAX_LISTED = 100


@dataclass(frozen=True, slots=True)
class VehicleMark:
    """What an outside input can change, at one moment (counters and states)."""

    mode: str
    armed: bool
    mission_changes: int
    parameter_sets: int
    guided_targets: int
    speed_changes: int
    signing: bool
    manual_inputs: int | None  # None outside a mode that flies on the sticks
    link_failsafes: int


_WHAT = {
    "mode": "mode",
    "armed": "arming",
    "mission_changes": "mission",
    "parameter_sets": "parameters",
    "guided_targets": "guided target",
    "speed_changes": "speed",
    "signing": "signing",
    "manual_inputs": "manual input",
    "link_failsafes": "link failsafe",
}


class GcsSeen:
    """Systems heard on the ground-station link (module doc)."""

    def __init__(self) -> None:
        self._seen: dict[int, dict[str, Any]] = {}

    def heard(self, msg: Any, now_s: float) -> None:
        sysid = int(msg.get_srcSystem())
        t = float(now_s) if math.isfinite(now_s) else 0.0
        row = self._seen.get(sysid)
        if row is None:
            row = self._seen[sysid] = {
                "system_id": sysid,
                "first_seen_s": t,
                "last_seen_s": t,
                "gcs_heartbeats": 0,
                "messages": 0,
            }
        row["last_seen_s"] = t
        row["messages"] += 1
        if msg.get_type() == "HEARTBEAT" and int(getattr(msg, "type", -1)) == MAV_TYPE_GCS:
            row["gcs_heartbeats"] += 1

    def summary(self) -> list[dict[str, Any]]:
        """One row per system id, in the order they were first heard."""
        return [dict(row) for row in self._seen.values()]


class OutsideChanges:
    """Changes made from outside the run (module doc)."""

    def __init__(self) -> None:
        self.changes: list[dict[str, Any]] = []
        self.counts: dict[str, int] = {}

    def compare(self, before: VehicleMark, after: VehicleMark, now_s: float, by: str) -> list[str]:
        """Record what differs between the marks, caused by ``by`` ("system 255 (COMMAND_LONG)",
        "ground-station link failsafe"); returns the kinds that changed."""
        if before == after:
            return []
        kinds = []
        for f in fields(VehicleMark):
            old, new = getattr(before, f.name), getattr(after, f.name)
            if old == new or old is None or new is None:  # None: not counted then (manual input)
                continue
            what = _WHAT[f.name]
            kinds.append(what)
            self.counts[what] = self.counts.get(what, 0) + 1
            if len(self.changes) < MAX_LISTED:
                detail = f"{old} -> {new}" if f.name in ("mode", "armed", "signing") else None
                self.changes.append(
                    {
                        "t_s": float(now_s) if math.isfinite(now_s) else 0.0,
                        "what": what,
                        "by": by,
                        **({"change": detail} if detail else {}),
                    }
                )
        return kinds

    def summary(self) -> dict[str, Any]:
        return {
            "changed_run": bool(self.counts),
            "counts": dict(self.counts),
            "changes": list(self.changes),
            "changes_not_listed": max(0, sum(self.counts.values()) - len(self.changes)),
        }
