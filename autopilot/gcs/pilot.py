"""What the boat does in each mode: a pure core between the ground station and the
trajectory-tracking controller.

``Pilot.decide(now_s, position, mode, armed)`` returns one ``Demand`` per control step:

- disarmed: ``idle`` (zero thrust on the bus);
- MANUAL: ``manual`` forces, the stick demands (in [-1, 1]) times ``MAN_THR_MAX`` /
  ``MAN_YAW_MAX``;
- AUTO: ``track`` a reference: the uploaded mission (``MissionReference``, built from where
  the boat is when AUTO starts), or, with no mission, the scenario's trajectory on a clock
  that starts at the first AUTO entry; "Mission Complete", then HOLD, when the mission ends;
- HOLD: ``track`` the fixed point where HOLD was entered (station keeping);
- GUIDED: ``track`` a straight path at ``NAV_SPEED`` from where the target was set to the
  target, then hold there;
- RTL: the same to home (the NED origin).

The references are rebuilt only when what defines them changes (mode, mission, target).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.interface import Reference
from autopilot.guidance.path import WaypointPath
from autopilot.guidance.trajectory import StraightLine, Trajectory


@dataclass(frozen=True, slots=True)
class Demand:
    kind: str                        # "idle" | "manual" | "track"
    reference: Reference | None = None
    tau_u_N: float = 0.0
    tau_r_Nm: float = 0.0


class Pilot:
    def __init__(self, scenario_trajectory: Trajectory, home, *, speed_mps: float, turn_radius_m: float,
                 accel_mps2: float = 0.5, acceptance_radius_m: float = 2.0, loiter_radius_m: float = 20.0,
                 manual_thrust_N: float = 100.0, manual_yaw_Nm: float = 50.0) -> None:
        self.scenario_trajectory = scenario_trajectory
        self.home = home
        self.speed_mps = speed_mps
        self.turn_radius_m = turn_radius_m
        self.accel_mps2 = accel_mps2
        self.acceptance_radius_m = acceptance_radius_m
        self.loiter_radius_m = loiter_radius_m
        self.manual_thrust_N = manual_thrust_N
        self.manual_yaw_Nm = manual_yaw_Nm
        self.mission: tuple = ()
        self.start_seq = 0
        self.scenario_t0: float | None = None
        self._key: tuple | None = None
        self._traj: Trajectory | None = None
        self._t0 = 0.0
        self._mission_ref = None
        self.mission_complete = False
        self.events: list[tuple[float, str]] = []

    def set_mission(self, items, start_seq: int = 0) -> None:
        """A new mission, or the same one restarted at item ``start_seq`` (set current, mission
        start): AUTO re-plans from the boat's position at its next step."""
        self.mission = tuple(items)
        self.start_seq = int(start_seq)
        self._key = None  # rebuild at the next AUTO step

    def _path(self, start, end) -> Trajectory:
        if math.hypot(end[0] - start[0], end[1] - start[1]) < 1e-3:
            return StraightLine(end[0], end[1], 0.0, 0.0)
        return WaypointPath([start, end], self.speed_mps, self.turn_radius_m)

    def decide(self, now_s: float, position, mode: str, armed: bool, *, hold_xy=None, guided_xy=None,
               rtl_xy=(0.0, 0.0), manual=(0.0, 0.0)) -> Demand:
        if not armed:
            self._key = None
            return Demand("idle")
        if mode == "MANUAL":
            self._key = None
            return Demand("manual", tau_u_N=manual[0] * self.manual_thrust_N, tau_r_Nm=manual[1] * self.manual_yaw_Nm)
        pos = tuple(position)
        if mode == "AUTO":
            key = ("AUTO", id(self.mission))
            if key != self._key:
                self._key = key
                self._t0 = now_s
                self.mission_complete = False
                if self.mission:
                    from autopilot.guidance.mission import MissionReference

                    self._mission_ref = MissionReference(
                        self.mission, self.home, speed_mps=self.speed_mps, min_turn_radius_m=self.turn_radius_m,
                        accel_mps2=self.accel_mps2, default_acceptance_radius_m=self.acceptance_radius_m,
                        default_loiter_radius_m=self.loiter_radius_m, start_xy_m=pos, start_seq=self.start_seq)
                    self._traj = self._mission_ref
                else:
                    self._mission_ref = None
                    if self.scenario_t0 is None:
                        self.scenario_t0 = now_s
                    self._traj = self.scenario_trajectory
            t = now_s - (self._t0 if self._mission_ref is not None else self.scenario_t0)
            if self._mission_ref is not None and not self.mission_complete and self._mission_ref.done(t):
                self.mission_complete = True
                self.events.append((now_s, "Mission Complete"))
            return Demand("track", self._traj.sample(t))
        if mode == "HOLD":
            target = tuple(hold_xy) if hold_xy is not None else pos
            key = ("HOLD", target)
            if key != self._key:
                self._key, self._traj, self._t0 = key, StraightLine(target[0], target[1], 0.0, 0.0), now_s
        elif mode in ("GUIDED", "RTL"):
            goal = rtl_xy if mode == "RTL" else guided_xy
            target = tuple(goal) if goal is not None else pos   # GUIDED without a target: stay
            key = (mode, target)
            if key != self._key:
                self._key, self._traj, self._t0 = key, self._path(pos, target), now_s
        else:
            return Demand("idle")
        return Demand("track", self._traj.sample(now_s - self._t0))

    def current_item(self, now_s: float) -> int | None:
        """The mission item being executed (AUTO with a mission), else None."""
        if self._mission_ref is None or self._key is None or self._key[0] != "AUTO":
            return None
        return self._mission_ref.item_at(now_s - self._t0)

    def drain_events(self) -> list[tuple[float, str]]:
        ev, self.events = self.events, []
        return ev
