"""What the boat does in each mode: a pure core between the ground station and the
trajectory-tracking controller.

``Pilot.decide(now_s, position, mode, armed)`` returns one ``Demand`` per control step:
``idle`` (zero thrust) when disarmed or in a mode this vehicle has not, else the mode's
own ``update`` (``autopilot/modes/``: what each mode tracks). The pilot holds what the
modes share: the limits, the mission, and the reference being tracked, which is rebuilt
only when what defines it changes (mode, mission, target: ``replan``).
"""

from __future__ import annotations

import math

from autopilot.guidance.path import ProfiledPath, WaypointPath
from autopilot.guidance.trajectory import StraightLine, Trajectory
from autopilot.modes import IDLE, Demand, ModeInputs, mode as find_mode

__all__ = ["Demand", "Pilot"]


class Pilot:
    def __init__(self, scenario_trajectory: Trajectory, home, *, speed_mps: float, turn_radius_m: float,
                 accel_mps2: float = 0.5, acceptance_radius_m: float = 2.0, loiter_radius_m: float = 20.0,
                 manual_thrust_N: float = 100.0, manual_yaw_Nm: float = 50.0, hold_heading_deg: float = -1.0) -> None:
        self.scenario_trajectory = scenario_trajectory
        self.home = home
        self.speed_mps = speed_mps
        self.turn_radius_m = turn_radius_m
        self.accel_mps2 = accel_mps2
        self.acceptance_radius_m = acceptance_radius_m
        self.loiter_radius_m = loiter_radius_m
        self.manual_thrust_N = manual_thrust_N
        self.manual_yaw_Nm = manual_yaw_Nm
        #: NAV_HOLD_HDG: < 0 weathervane on station, else the fixed heading [deg]
        self.hold_heading_deg = hold_heading_deg
        self.mission: tuple = ()
        self.start_seq = 0
        #: home (NED): where a mission's NAV_RETURN_TO_LAUNCH ends (the vehicle's, MAV_CMD_DO_SET_HOME)
        self.home_xy: tuple[float, float] = (0.0, 0.0)
        self.scenario_t0: float | None = None
        #: the reference being tracked, what defines it (``replan``) and when it started
        self.reference: Trajectory | None = None
        self._key: tuple | None = None
        self.t0 = 0.0
        self.mission_ref = None
        self.mission_complete = False
        #: HOLD's virtual mooring (``guidance/station_keeping.py``) and the time of its last step
        self.mooring = None
        self.mooring_t_s = 0.0
        #: MAV_CMD_DO_CHANGE_SPEED in force (None: ``speed_mps``); AUTO's next plan starts at
        #: ``start_speed_mps`` when set (a re-plan while moving)
        self.commanded_speed_mps: float | None = None
        self.start_speed_mps: float | None = None
        self._reached: tuple[object, int] = (None, 0)    # (mission_ref, steps reported)
        self.events: list[tuple[float, str]] = []
        #: (mode, reason) a mode asks the vehicle to change to (AUTO's mission complete -> HOLD)
        self.mode_request: tuple[str, str] | None = None

    def set_mission(self, items, start_seq: int = 0) -> None:
        """A new mission, or the same one restarted at item ``start_seq`` (set current, mission
        start): AUTO re-plans from the boat's position at its next step."""
        self.mission = tuple(items)
        self.start_seq = int(start_seq)
        self.mission_complete = False
        self._key = None  # rebuild at the next AUTO step

    def plan_mission(self, start_xy, start_seq: int | None = None, start_speed_mps: float | None = None,
                     items=None):
        """The mission (``items``, default the pilot's) as AUTO flies it from ``start_xy`` (item
        ``start_seq``, default the current one): a ``MissionReference`` with the pilot's
        guidance settings."""
        from autopilot.guidance.mission import MissionReference

        return MissionReference(
            self.mission if items is None else tuple(items), self.home, speed_mps=self.cruise_speed_mps, min_turn_radius_m=self.turn_radius_m,
            accel_mps2=self.accel_mps2, default_acceptance_radius_m=self.acceptance_radius_m,
            default_loiter_radius_m=self.loiter_radius_m, start_xy_m=tuple(start_xy), home_xy_m=self.home_xy,
            start_seq=self.start_seq if start_seq is None else int(start_seq), start_speed_mps=start_speed_mps)

    @property
    def cruise_speed_mps(self) -> float:
        """The speed the tracking modes plan with: a commanded one, else ``speed_mps``."""
        return self.speed_mps if self.commanded_speed_mps is None else self.commanded_speed_mps

    def command_speed(self, speed_mps: float | None, now_s: float) -> None:
        """MAV_CMD_DO_CHANGE_SPEED (None: back to the default): the reference in force is
        re-planned from where the boat is at its current speed; a mission in progress resumes
        from the item being executed."""
        if speed_mps == self.commanded_speed_mps:
            return
        self.commanded_speed_mps = speed_mps
        if self.reference is None or self._key is None:
            return
        r = self.reference.sample(now_s - self.t0)
        self.start_speed_mps = math.hypot(r.vx_mps, r.vy_mps)
        if self._key[0] == "AUTO" and self.mission_ref is not None and not self.mission_complete:
            self.start_seq = self.current_item(now_s)
        self._key = None

    # -- for the modes ----------------------------------------------------------------------

    def replan(self, key: tuple, now_s: float) -> bool:
        """True (and the reference's clock restarts at ``now_s``) when ``key``, what defines
        the reference, changed: the mode then sets ``reference``."""
        if key == self._key:
            return False
        self._key, self.t0 = key, now_s
        return True

    def forget_reference(self) -> None:
        """The next tracking mode plans afresh."""
        self._key = None

    def track(self, now_s: float, t0: float | None = None) -> Demand:
        """Track ``reference`` at ``now_s`` on its clock (started at ``t0``, default ``self.t0``)."""
        return Demand("track", self.reference.sample(now_s - (self.t0 if t0 is None else t0)))

    def path(self, start, end, speed_mps: float = 0.0) -> Trajectory:
        """A straight path from ``start`` to ``end`` (a point when they meet), from the boat's
        ``speed_mps`` to ``cruise_speed_mps`` and braking to rest at ``end`` at ``accel_mps2``."""
        if math.hypot(end[0] - start[0], end[1] - start[1]) < 1e-3:
            return StraightLine(end[0], end[1], 0.0, 0.0)
        return ProfiledPath(WaypointPath([start, end], self.cruise_speed_mps, self.turn_radius_m), self.accel_mps2,
                            speed_mps)

    # -- every step -------------------------------------------------------------------------

    def decide(self, now_s: float, position, mode: str, armed: bool, *, hold_xy=None, guided_xy=None,
               rtl_xy=(0.0, 0.0), manual=(0.0, 0.0), psi_rad: float = 0.0, speed_mps: float = 0.0,
               surge_N: float = 0.0, station_heading_rad: float = math.nan) -> Demand:
        if not armed:
            self._key = None
            return IDLE
        m = find_mode(mode)
        if m is None:
            return IDLE
        inputs = ModeInputs(tuple(position), hold_xy, guided_xy, rtl_xy, manual, psi_rad, speed_mps, surge_N,
                            station_heading_rad)
        return m.update(self, now_s, inputs)

    def station_heading(self, inputs: ModeInputs) -> float:
        """The heading to keep on station [rad]: the ground station's (CONDITION_YAW), else
        NAV_HOLD_HDG's fixed one, else NaN (weathervane)."""
        if inputs.station_heading_rad == inputs.station_heading_rad:
            return inputs.station_heading_rad
        h = self.hold_heading_deg
        return math.atan2(math.sin(math.radians(h)), math.cos(math.radians(h))) if h >= 0.0 else math.nan

    def current_item(self, now_s: float) -> int | None:
        """The mission item being executed (AUTO with a mission), else None."""
        if self.mission_ref is None or self._key is None or self._key[0] != "AUTO":
            return None
        return self.mission_ref.item_at(now_s - self.t0)

    def take_reached(self, now_s: float) -> list[int]:
        """The seqs of the mission items reached (done) since the last call, in order."""
        ref = self.mission_ref
        if ref is None or self._key is None or self._key[0] != "AUTO":
            return []
        seen_ref, n = self._reached
        if seen_ref is not ref:
            n = 0
        t = now_s - self.t0
        out = []
        while n < len(ref.steps) and ref.steps[n].done_time_s <= t:
            out.append(ref.steps[n].seq)
            n += 1
        self._reached = (ref, n)
        return out

    def take_mode_request(self) -> tuple[str, str] | None:
        """The mode change a mode asked for (once), else None."""
        req, self.mode_request = self.mode_request, None
        return req

    def drain_events(self) -> list[tuple[float, str]]:
        ev, self.events = self.events, []
        return ev
