"""The vehicle's geofence and rally points: the plans installed, the FENCE_* settings, and
what the rest of the autopilot asks of them (``docs/fence.md``).

``Geofence`` is a pure core fed the mission service's plans (``sync``: the FENCE and RALLY
plans, converted to NED at home when they change) and positions; it answers

- ``breach(position)``: why the boat is outside the fence (the ``fence_breach`` failsafe's
  input, ``autopilot/failsafe.py``), None inside, without a fence or with ``FENCE_ENABLE`` 0;
- ``mission_refusal(reference)``: the item whose leg of the planned reference
  (``MissionReference.planned_points``) leaves the fence or comes closer than
  ``FENCE_MARGIN``; checked when AUTO is entered and at MISSION_START (``modes/auto.py``);
- ``goal_refusal(start, goal)``: why a Go-to goal (MAV_CMD_DO_REPOSITION, the guided mission
  item, SET_POSITION_TARGET_*) may not be taken: the goal closer than ``FENCE_MARGIN`` to the
  fence (or outside it), or the straight path there leaving the fence;
- ``rally_xy``: the rally points, for RTL (``modes/rtl.py``: the nearest one, or home when it
  is not farther and ``RALLY_INCL_HOME``, ``rally.include_home``);
- ``sys_status_bits(breached)``: SYS_STATUS's MAV_SYS_STATUS_GEOFENCE present / enabled / health.

``fence_response`` is what the vehicle does once per breach (``FENCE_ACTION``, ArduPilot
Rover's values: 0 report only, 1 RTL, 2 HOLD); a breach ends when the boat is back inside.
"""

from __future__ import annotations

import math
from pathlib import Path

from core.geodesy import Home

from .gcs.fence_items import (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, fence_from_items, rally_from_items,
                              validate_fence, validate_rally)
from autopilot.mavlink.enums import Severity, mavlink
from autopilot.mavlink.mission_items import MissionItem, command_name
from .guidance.fence import Fence
from .params.settings import FENCE_ACTIONS, FenceSettings, RallySettings  # noqa: F401  (declared with the parameters)

#: the FENCE_ACTION parameter's values as the vehicle's actions (``VehicleModes.fence_action``)
FENCE_ACTION_OF_PARAM = {"report": "report", "rtl": "RTL", "hold": "HOLD"}
GEOFENCE_BIT = mavlink.MAV_SYS_STATUS_GEOFENCE


def fence_response(action: str, armed: bool, mode, reason: str) -> tuple[str, Severity, str | None]:
    """(text, severity, mode to change to or None) for a breach in ``mode`` (a ``Mode``)."""
    if not armed:
        return f"Fence: {reason} (disarmed): no action", Severity.WARNING, None
    if action == "report":
        return f"Fence: {reason}: report only", Severity.CRITICAL, None
    if mode.name == action:
        return f"Fence: {reason}: staying in {action}", Severity.CRITICAL, None
    return f"Fence: {reason}: {action}", Severity.CRITICAL, action


class Geofence:
    def __init__(self, home: Home, settings: FenceSettings | None = None, *, step_m: float = 0.5,
                 rally: RallySettings | None = None) -> None:
        self.home = home
        self.settings = settings if settings is not None else FenceSettings()
        self.rally = rally if rally is not None else RallySettings()
        self.step_m = float(step_m)
        self.fence = Fence()
        self.fence_items: tuple[MissionItem, ...] = ()
        self.rally_xy: tuple[tuple[float, float], ...] = ()
        self._revisions: tuple[int, int] | None = None

    @property
    def active(self) -> bool:
        """``FENCE_ENABLE`` and a fence with at least one zone."""
        return bool(self.settings.enable and self.fence)

    def install(self, fence_items=(), rally_items=()) -> None:
        self.fence_items = tuple(fence_items)
        self.fence = fence_from_items(self.fence_items, self.home)
        self.rally_xy = rally_from_items(tuple(rally_items), self.home)

    def sync(self, missions) -> list[str]:
        """Take the FENCE and RALLY plans of ``missions`` (a ``MissionService``) when they
        changed; returns the texts to log."""
        rev = (missions.revisions[MISSION_TYPE_FENCE], missions.revisions[MISSION_TYPE_RALLY])
        if rev == self._revisions:
            return []
        old, self._revisions = self._revisions, rev
        fence, rally = missions.plan(MISSION_TYPE_FENCE), missions.plan(MISSION_TYPE_RALLY)
        self.install(fence, rally)
        if old is None:
            return []
        texts = []
        if old[0] != rev[0]:
            texts.append(f"fence of {len(fence)} items accepted ({len(self.fence.zones)} zones)")
        if old[1] != rev[1]:
            texts.append(f"{len(rally)} rally points accepted")
        return texts

    def breach(self, x_m: float, y_m: float) -> str | None:
        if not self.active or x_m != x_m or y_m != y_m:        # NaN: position unknown
            return None
        return self.fence.breach(x_m, y_m)

    def goal_refusal(self, start_xy: tuple[float, float], goal_xy: tuple[float, float]) -> str | None:
        """Why the boat at ``start_xy`` may not be sent to ``goal_xy`` (module doc); None when
        the goal keeps ``FENCE_MARGIN`` inside and the straight path stays inside (checked only
        from a start inside the fence), or the fence is off."""
        if not self.active:
            return None
        margin = self.settings.margin_m
        c = self.fence.clearance_m(*goal_xy)
        if c < margin:
            return (f"goal N {goal_xy[0]:.1f} E {goal_xy[1]:.1f} m is {-c:.1f} m outside the fence" if c < 0.0 else
                    f"goal N {goal_xy[0]:.1f} E {goal_xy[1]:.1f} m is {c:.1f} m from the fence (FENCE_MARGIN {margin:g} m)")
        sx, sy = start_xy
        if not (math.isfinite(sx) and math.isfinite(sy)) or self.fence.clearance_m(sx, sy) < 0.0:
            return None
        length = math.hypot(goal_xy[0] - sx, goal_xy[1] - sy)
        n = max(1, int(math.ceil(length / self.step_m)))
        leg = ((0, sx + (goal_xy[0] - sx) * k / n, sy + (goal_xy[1] - sy) * k / n) for k in range(1, n + 1))
        hit = self.fence.first_closer(leg, 0.0)
        if hit is not None:
            return f"the path to the goal leaves the fence at N {hit[1]:.1f} E {hit[2]:.1f} m"
        return None

    def mission_refusal(self, reference, seq_offset: int = 0) -> str | None:
        """Why the planned ``reference`` (a ``MissionReference``) may not be flown, naming the
        item whose leg leaves the fence (or comes within ``FENCE_MARGIN``) by its wire seq
        (its index plus ``seq_offset``: 1 with home as item 0); None when it keeps inside, or
        the fence is off."""
        if not self.active:
            return None
        margin = self.settings.margin_m
        hit = self.fence.first_closer(reference.planned_points(self.step_m), margin)
        why = None
        if hit is not None:
            seq, x, y, c = hit
            name = command_name(reference.items[seq].command) if 0 <= seq < len(reference.items) else "start"
            where = (f"leaves the fence ({-c:.1f} m outside)" if c < 0.0
                     else f"passes {c:.1f} m from the fence (FENCE_MARGIN {margin:g} m)")
            why = f"mission item {seq + seq_offset} ({name}): its leg {where} at N {x:.1f} E {y:.1f} m"
        return why

    def trajectory_refusal(self, trajectory, t_final_s: float, step_s: float = 0.1) -> str | None:
        """Why the scenario's ``trajectory`` (AUTO without a mission) may not be flown over
        ``[0, t_final_s]``: where it first leaves the fence or comes within ``FENCE_MARGIN``
        (sampled every ``step_s``, at most 100 000 times); None inside, or with the fence off."""
        if not self.active:
            return None
        n = min(int(t_final_s / step_s) + 1, 100_000)
        dt = t_final_s / max(n - 1, 1)
        points = ((k, r.x_m, r.y_m) for k, r in ((k, trajectory.sample(k * dt)) for k in range(n)))
        hit = self.fence.first_closer(points, self.settings.margin_m)
        if hit is None:
            return None
        k, x, y, c = hit
        where = (f"leaves the fence ({-c:.1f} m outside)" if c < 0.0
                 else f"passes {c:.1f} m from the fence (FENCE_MARGIN {self.settings.margin_m:g} m)")
        return f"the scenario's trajectory {where} at t = {k * dt:.1f} s, N {x:.1f} E {y:.1f} m"

    def sys_status_bits(self, breached: bool) -> tuple[int, int, int]:
        """(present, enabled, health) of MAV_SYS_STATUS_GEOFENCE: present with a fence,
        enabled when ``FENCE_ENABLE`` too, healthy unless breached."""
        present = GEOFENCE_BIT if self.fence else 0
        enabled = present if self.settings.enable else 0
        health = present if not (enabled and breached) else 0
        return present, enabled, health


def load_fence_file(path: Path) -> tuple[tuple[MissionItem, ...], tuple[MissionItem, ...]]:
    """The fence and rally plans of a ``.plan`` file (``geoFence``, ``rallyPoints``), validated
    as an upload would be; other files have none. A bad one is a ValueError naming the file."""
    from .gcs.mission_files import MissionFileError, load_mission

    try:
        f = load_mission(path)
    except (MissionFileError, OSError) as exc:
        raise ValueError(f"mission {path}: {exc}") from None
    for kind, items, check in (("geoFence", f.fence, validate_fence), ("rallyPoints", f.rally, validate_rally)):
        ok, _code, message = check(items)
        if not ok:
            raise ValueError(f"mission {path}: {kind}: {message}")
    return f.fence, f.rally


__all__ = ["FENCE_ACTIONS", "FENCE_ACTION_OF_PARAM", "FenceSettings", "Geofence", "RallySettings", "fence_response",
           "load_fence_file"]
