"""A validated mission as a reference for the trajectory-tracking controller.

``MissionReference(items, home, speed_mps=..., min_turn_radius_m=...)`` compiles mission
items (``mission_items.MissionItem``, already accepted by ``validate_mission``) into a smooth
time-parameterised reference: ``sample(t_s) -> Reference`` (NED at ``home``: position,
velocity, acceleration, jerk), ``item_at(t_s)`` (the seq of the item being executed, what
MISSION_CURRENT reports), ``steps`` (each executed item with its start and done times) and
``complete_time_s`` (when the last item is done; ``None`` if the mission ends in an
unlimited loiter).

A geometric path parameterised by arc length (``WaypointPath`` runs with fillets of
``min_turn_radius_m``, ``Circle`` arcs for loiters and their entries and exits, stops where
a fillet does not fit) run with a speed profile of ``accel_mps2`` (``speed_profile``).
NAV_WAYPOINT (hold time, acceptance radius), NAV_LOITER_UNLIM / TURNS / TIME, NAV_RETURN_TO_LAUNCH,
DO_CHANGE_SPEED and DO_JUMP are executed; the rules, the bounds on speed and acceleration
and the paper's circle as a one-item mission are in ``docs/guidance.md``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

from autopilot.mavlink.mission_items import (
    DEFAULT_MAX_STEPS,
    DO_CHANGE_SPEED,
    LOITER_COMMANDS,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    MissionItem,
    execution_order,
)
from core.interface import Reference
from core.geodesy import Home
from core.geodesy import ned_from_geodetic as _geodesy_ned

from .geometry import TAU, Loop, Vec, distance, fillet_cut_m, fillet_miss_m, heading, starboard_normal, tangent, turn_angle
from .path import WaypointPath
from .speed_profile import SpeedProfile, distance_in, eval_knots, forward_knots
from .trajectory import Circle

_EPS_M = 1e-6


@dataclass(slots=True)
class _Prim:
    sampler: WaypointPath | Circle
    length_m: float
    s0_m: float = 0.0
    is_run: bool = False
    loop: Loop | None = None


@dataclass(slots=True)
class _Event:
    """Where an executed item is done: at ``local_s`` along primitive ``prim`` (-1: the
    start), or at the end of the hold of stop number ``stop``; ``never`` for an unlimited
    loiter; ``alias``: when another event is."""

    prim: int = -1
    local_s: float = 0.0
    stop: int | None = None
    never: bool = False
    alias: "_Event | None" = None

    def resolved(self) -> "_Event":
        ev = self
        while ev.alias is not None:
            ev = ev.alias
        return ev


@dataclass(slots=True)
class _Stop:
    prim: int                          # the stop is at the end of this primitive (-1: the start)
    hold_s: float


@dataclass(frozen=True, slots=True)
class MissionStep:
    """One executed mission item (an item appears once per execution when DO_JUMP repeats it)."""

    seq: int
    command: int
    start_time_s: float
    done_time_s: float                 # inf: never (unlimited loiter)


# --- the reference ------------------------------------------------------------------------

class MissionReference:
    """A mission as a time-parameterised reference (module doc)."""

    def __init__(self, items: Sequence[MissionItem], home: Home, *, speed_mps: float, min_turn_radius_m: float,
                 accel_mps2: float = 0.5, default_acceptance_radius_m: float = 2.0,
                 default_loiter_radius_m: float = 20.0, start_xy_m: Vec = (0.0, 0.0),
                 start_speed_mps: float | None = None, start_time_s: float = 0.0, home_xy_m: Vec = (0.0, 0.0),
                 ned_from_geodetic: Callable[[float, float, float, Home], tuple[float, float, float]] = _geodesy_ned,
                 max_steps: int = DEFAULT_MAX_STEPS, start_seq: int = 0) -> None:
        for name, val in (("speed_mps", speed_mps), ("min_turn_radius_m", min_turn_radius_m),
                          ("accel_mps2", accel_mps2), ("default_loiter_radius_m", default_loiter_radius_m)):
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"mission reference: {name} must be a finite number > 0, got {val!r}")
        if not (math.isfinite(default_acceptance_radius_m) and default_acceptance_radius_m >= 0.0):
            raise ValueError("mission reference: default_acceptance_radius_m must be >= 0")
        if start_speed_mps is not None and not (math.isfinite(start_speed_mps) and start_speed_mps >= 0.0):
            raise ValueError("mission reference: start_speed_mps must be >= 0")
        self.items = tuple(items)
        self.home = home
        self.speed_mps = float(speed_mps)
        self.min_turn_radius_m = float(min_turn_radius_m)
        self.accel_mps2 = float(accel_mps2)
        self.start_time_s = float(start_time_s)
        self._acceptance_m = float(default_acceptance_radius_m)
        self._loiter_radius_m = max(float(default_loiter_radius_m), self.min_turn_radius_m)
        self._ned = ned_from_geodetic
        start = (float(start_xy_m[0]), float(start_xy_m[1]))
        self._start = start
        #: where NAV_RETURN_TO_LAUNCH goes (the vehicle's home, NED)
        self._home_xy = (float(home_xy_m[0]), float(home_xy_m[1]))

        # construction state
        self._prims: list[_Prim] = []
        self._run: list[Vec] = [start]
        self._run_heading_in: float | None = None     # heading arriving at run[0] (after an arc)
        self._pending: list[tuple[int, _Event, float]] = []   # (run index, event, acceptance radius)
        self._loop: Loop | None = None               # on a loiter circle (the last primitive)
        self._loop_done_s = 0.0                       # local s of the loiter's done point
        self._stops: list[_Stop] = []
        self._changes: list[tuple[_Event, float]] = []   # (where, new target speed)
        self._anchor: tuple[int, float] | None = None    # last LOITER_TIME done point (prim, local s)
        self._start_speed = start_speed_mps
        self._open_end = False

        order = execution_order(self.items, max_steps=max_steps, start_seq=start_seq)
        self._build(order)
        self._layout()
        self._time()

    # --- construction -------------------------------------------------------------------

    def _xy(self, item: MissionItem) -> Vec:
        n, e, _ = self._ned(item.x, item.y, self.home.h0_m, self.home)
        return (n, e)

    def _end_s(self) -> float:
        if not self._prims:
            return 0.0
        p = self._prims[-1]
        return p.s0_m + p.length_m

    def _append_prim(self, prim: _Prim) -> int:
        prim.s0_m = self._end_s()
        self._prims.append(prim)
        return len(self._prims) - 1

    def _build(self, order: list[int]) -> None:
        events: list[tuple[MissionItem, _Event]] = []
        last_nav = _Event()                           # the start
        for idx in order:
            item = self.items[idx]
            cmd = item.command
            if cmd == NAV_WAYPOINT:
                accept = item.param2 if item.param2 > 0.0 else self._acceptance_m
                ev = self._goto(self._xy(item), accept, hold_s=item.param1)
            elif cmd in LOITER_COMMANDS:
                ev = self._loiter(item)
            elif cmd == NAV_RETURN_TO_LAUNCH:
                ev = self._goto(self._home_xy, self._acceptance_m, hold_s=0.0, final=True)
            else:
                if cmd == DO_CHANGE_SPEED and item.param2 != -1.0:
                    self._changes.append((last_nav, self.speed_mps if item.param2 == -2.0 else item.param2))
                events.append((item, _Event(alias=last_nav)))
                continue
            events.append((item, ev))
            last_nav = ev
            if cmd == NAV_RETURN_TO_LAUNCH or ev.never:
                break
        else:
            self._finish()
        self._events = events

    def _finish(self) -> None:
        """The mission ran out of items: come to rest (on a loiter circle: braking along it
        from its done point)."""
        loop = self._loop
        if loop is not None:
            prim = self._prims[-1]
            v2 = eval_knots(self._stretch_knots(), prim.s0_m + self._loop_done_s)
            self._set_exit(loop.point(self._done_phase() + loop.turn * v2 / (2.0 * self.accel_mps2) / loop.radius_m))
            prim.length_m = self._loop_done_s + v2 / (2.0 * self.accel_mps2)
        self._close_run()
        self._stop(0.0)

    def _goto(self, target: Vec, accept_m: float, hold_s: float, final: bool = False) -> _Event:
        if self._loop is not None:
            self._leave_loop_to(target)
        if distance(self._run[-1], target) < _EPS_M:     # a repeated waypoint, or reached on the loop
            ev = self._current_point_event(accept_m)
        else:
            ev = _Event()
            self._append_point(target, ev, accept_m)
        if hold_s > 0.0 or final:
            self._close_run()
            self._stop(hold_s)
            ev = _Event(stop=len(self._stops) - 1)
        return ev

    def _current_point_event(self, accept_m: float) -> _Event:
        """The event of being at the current point (the end of the open run)."""
        last = len(self._run) - 1
        for run_idx, ev, _ in reversed(self._pending):
            if run_idx == last:
                return _Event(alias=ev)
        if last >= 1:                              # a point of the open run: resolved with it
            ev = _Event()
            self._pending.append((last, ev, accept_m))
            return ev
        if self._stops and self._stops[-1].prim == len(self._prims) - 1:
            return _Event(stop=len(self._stops) - 1)
        return _Event(prim=len(self._prims) - 1, local_s=self._prims[-1].length_m if self._prims else 0.0)

    def _append_point(self, x: Vec, ev: _Event | None, accept_m: float) -> bool:
        """Extend the open run to ``x`` (a corner that cannot take the fillet becomes a stop).
        False if ``x`` is the current point."""
        run = self._run
        p = run[-1]
        if distance(p, x) < _EPS_M:
            return False
        if len(run) >= 2:
            prev = run[-2]
            turn = turn_angle(heading(prev, p), heading(p, x))
            cut = fillet_cut_m(self.min_turn_radius_m, turn)
            accept = self._acceptance_at(len(run) - 1)
            if cut > min(distance(prev, p), distance(p, x)) / 2.0 \
                    or (accept is not None and fillet_miss_m(self.min_turn_radius_m, turn) > accept):
                # the fillet does not fit, or would pass the waypoint outside its acceptance
                # radius: stop on the waypoint and turn there
                self._close_run()
                self._stop(0.0)
        elif self._run_heading_in is not None:
            if abs(turn_angle(self._run_heading_in, heading(p, x))) > 1e-6:                      # leaving an arc with a corner: stop first
                self._stop(0.0)
        self._run.append(x)
        if ev is not None:
            self._pending.append((len(self._run) - 1, ev, accept_m))
        return True

    def _acceptance_at(self, run_idx: int) -> float | None:
        """The smallest acceptance radius of the waypoints at point ``run_idx`` of the open
        run (None: no waypoint is reached there)."""
        radii = [accept for k, _, accept in self._pending if k == run_idx]
        return min(radii) if radii else None

    def _run_heading_out(self) -> float | None:
        """The heading at the current point of the open run (None if free)."""
        if len(self._run) >= 2:
            return heading(self._run[-2], self._run[-1])
        return self._run_heading_in

    def _close_run(self) -> None:
        run = self._run
        if len(run) >= 2:
            path = WaypointPath(run, speed_mps=1.0, turn_radius_m=self.min_turn_radius_m)
            idx = self._append_prim(_Prim(path, path.duration_s, is_run=True))
            self._resolve_run_events(path, run, idx)
        self._pending = []
        if len(run) >= 2:
            self._run = [run[-1]]
            self._run_heading_in = heading(run[-2], run[-1])

    def _resolve_run_events(self, path: WaypointPath, run: list[Vec], prim: int) -> None:
        """Where each waypoint of a run is reached (docs/guidance.md), from the path's fillets."""
        fillets = path.fillets_m
        total = path.duration_s
        for k, ev, accept in self._pending:
            if k == len(run) - 1:
                ev.prim, ev.local_s = prim, total
                continue
            lo = fillets[k - 1][0] + fillets[k - 1][1]     # the previous fillet's end
            mid = fillets[k][0] + fillets[k][1] / 2.0
            ev.prim, ev.local_s = prim, self._first_within(path, run[k], accept, lo, mid)

    @staticmethod
    def _first_within(path: WaypointPath, p: Vec, radius: float, lo: float, hi: float) -> float:
        """First s in [lo, hi] within ``radius`` of ``p`` (distance decreases on [lo, hi]), else hi."""
        def dist(s: float) -> float:
            r = path.sample(s)
            return math.hypot(r.x_m - p[0], r.y_m - p[1])
        if dist(hi) > radius:
            return hi
        if dist(lo) <= radius:
            return lo
        for _ in range(60):
            m = 0.5 * (lo + hi)
            if dist(m) <= radius:
                hi = m
            else:
                lo = m
        return hi

    def _stop(self, hold_s: float) -> None:
        """A stop at the current end of the path (the run must be closed)."""
        self._check_anchor()
        self._stops.append(_Stop(len(self._prims) - 1, hold_s))
        self._anchor = None
        self._run_heading_in = None                # leaving a stop, any heading will do

    # --- loiters ------------------------------------------------------------------------

    def _loop_of(self, item: MissionItem) -> Loop:
        r = abs(item.param3) if item.param3 != 0.0 else self._loiter_radius_m
        return Loop(self._xy(item), max(r, self.min_turn_radius_m), 1.0 if item.param3 >= 0.0 else -1.0)

    def _loiter(self, item: MissionItem) -> _Event:
        loop = self._loop_of(item)
        if self._loop is not None:
            start = self._loop_to_loop(loop)
        else:
            start = self._enter_from_point(loop)
        # the loiter itself, from the entry point
        self._close_run()
        if item.command == NAV_LOITER_UNLIM:
            length, never = math.inf, True
        elif item.command == NAV_LOITER_TURNS:
            length, never = item.param1 * TAU * loop.radius_m, False
        else:
            s_entry = self._end_s()
            length, never = distance_in(self._stretch_knots(), s_entry, item.param1), False
        circle = Circle.from_speed(loop.radius_m, 1.0, loop.turn > 0, loop.centre[0], loop.centre[1],
                                   loop.phase(start))
        idx = self._append_prim(_Prim(circle, length, loop=loop))
        self._loop, self._loop_done_s = loop, length
        if item.command == NAV_LOITER_TIME:
            self._anchor = (idx, length)
        if never:
            self._open_end = True
        return _Event(prim=idx, local_s=length, never=never)

    def _enter_from_point(self, loop: Loop) -> Vec:
        """Join the circle from the current point; returns the entry point."""
        p = self._run[-1]
        d = distance(p, loop.centre)
        rr = loop.radius_m
        if d > rr + _EPS_M:
            line = tangent(p, 0.0, 0.0, loop.centre, rr, loop.turn)
            assert line is not None
            self._append_point(line[2], None, 0.0)
            return self._run[-1]
        if d >= rr - _EPS_M:                       # on the circle
            self._join_curve(loop.heading_at(loop.phase(p)))
            return p
        rho = max(rr / 2.0, self.min_turn_radius_m)
        h_ref = self._run_heading_out()
        if d > _EPS_M:
            u = ((loop.centre[0] - p[0]) / d, (loop.centre[1] - p[1]) / d)
        else:
            nn = starboard_normal(0.0 if h_ref is None else h_ref)
            u = (loop.turn * nn[0], loop.turn * nn[1])
        small = Loop((loop.centre[0] + (rr - rho) * u[0], loop.centre[1] + (rr - rho) * u[1]), rho, loop.turn)
        gap = distance(p, small.centre)
        if gap < rho - _EPS_M or rho >= rr:
            # no internally tangent arc fits: go out beyond the circle first
            out = (loop.centre[0] + (rr + 2.0 * self.min_turn_radius_m) * u[0],
                   loop.centre[1] + (rr + 2.0 * self.min_turn_radius_m) * u[1])
            self._append_point(out, None, 0.0)
            return self._enter_from_point(loop)
        if gap > rho + _EPS_M:
            line = tangent(p, 0.0, 0.0, small.centre, rho, loop.turn)
            assert line is not None
            self._append_point(line[2], None, 0.0)
            q = self._run[-1]
        else:
            q = p
            self._join_curve(small.heading_at(small.phase(p)))
        entry = loop.point(loop.phase((small.centre[0] + u[0] * rho, small.centre[1] + u[1] * rho)))
        self._close_run()
        self._append_arc(small, q, small.sweep(small.phase(q), small.phase(entry)))
        return entry

    def _join_curve(self, heading_rad: float) -> None:
        """A curve starts at the current point with ``heading_rad``: stop first if that is a corner."""
        h_in = self._run_heading_out()
        if h_in is not None and abs(turn_angle(h_in, heading_rad)) > 1e-6:
            self._close_run()
            self._stop(0.0)

    def _append_arc(self, loop: Loop, start: Vec, length: float) -> None:
        if length <= _EPS_M:
            return
        circle = Circle.from_speed(loop.radius_m, 1.0, loop.turn > 0, loop.centre[0], loop.centre[1],
                                   loop.phase(start))
        self._append_prim(_Prim(circle, length, loop=loop))
        end = loop.point(loop.phase(start) + loop.turn * length / loop.radius_m)
        self._run = [end]
        self._run_heading_in = loop.heading_at(loop.phase(end))

    def _done_phase(self) -> float:
        prim = self._prims[-1]
        loop = prim.loop
        assert loop is not None
        return prim.sampler.phase_rad + loop.turn * self._loop_done_s / loop.radius_m  # type: ignore[union-attr]

    def _set_exit(self, exit_point: Vec) -> None:
        """End the open loiter at ``exit_point`` (after its done point)."""
        loop = self._loop
        assert loop is not None
        prim = self._prims[-1]
        prim.length_m = self._loop_done_s + loop.sweep(self._done_phase(), loop.phase(exit_point))
        self._loop = None
        self._run = [exit_point]
        self._run_heading_in = loop.heading_at(loop.phase(exit_point))
        self._pending = []

    def _leave_loop_to(self, target: Vec) -> None:
        """Leave the loiter towards the point ``target``; the open run then ends at ``target``
        only if the loop passes through it (else the caller appends it)."""
        loop = self._loop
        assert loop is not None
        d = distance(target, loop.centre)
        rr = loop.radius_m
        if d > rr + _EPS_M:
            line = tangent(loop.centre, rr, loop.turn, target, 0.0, 0.0)
            assert line is not None
            self._set_exit(line[1])
            return
        if d >= rr - _EPS_M:                       # the target is on the circle: go round to it, stop
            self._set_exit(target)
            self._stop(0.0)
            return
        # inside: the mirror image of entering from the target in the other direction
        mirror = Loop(loop.centre, rr, -loop.turn)
        rho = max(rr / 2.0, self.min_turn_radius_m)
        u = ((loop.centre[0] - target[0]) / d, (loop.centre[1] - target[1]) / d) if d > _EPS_M else (1.0, 0.0)
        small_c = (loop.centre[0] + (rr - rho) * u[0], loop.centre[1] + (rr - rho) * u[1])
        if rho >= rr or distance(target, small_c) < rho - _EPS_M:
            out = (loop.centre[0] + (rr + 2.0 * self.min_turn_radius_m) * u[0],
                   loop.centre[1] + (rr + 2.0 * self.min_turn_radius_m) * u[1])
            self._leave_loop_to(out)
            self._append_point(out, None, 0.0)
            return
        small = Loop(small_c, rho, loop.turn)
        exit_point = mirror.point(mirror.phase((small_c[0] + u[0] * rho, small_c[1] + u[1] * rho)))
        if distance(target, small_c) > rho + _EPS_M:
            line = tangent(target, 0.0, 0.0, small_c, rho, mirror.turn)
            assert line is not None
            q = line[2]
        else:
            q = target
        self._set_exit(exit_point)
        self._append_arc(small, exit_point, small.sweep(small.phase(exit_point), small.phase(q)))

    def _loop_to_loop(self, nxt: Loop) -> Vec:
        cur = self._loop
        assert cur is not None
        if distance(cur.centre, nxt.centre) < _EPS_M and abs(cur.radius_m - nxt.radius_m) < _EPS_M and \
                cur.turn == nxt.turn:
            done = cur.point(self._done_phase())
            self._set_exit(done)
            return done
        line = tangent(cur.centre, cur.radius_m, cur.turn, nxt.centre, nxt.radius_m, nxt.turn)
        if line is None:                        # no common tangent: through the next centre
            self._leave_loop_to(nxt.centre)
            self._append_point(nxt.centre, None, 0.0)
            return self._enter_from_point(nxt)
        self._set_exit(line[1])
        self._append_point(line[2], None, 0.0)
        return self._run[-1]

    # --- speed profile ------------------------------------------------------------------

    def _initial_speed(self) -> float:
        return self._target_at(0.0) if self._start_speed is None else float(self._start_speed)

    def _stretch_start_s(self) -> tuple[float, float]:
        """(start s, initial speed) of the stretch now being built."""
        if not self._stops:
            return 0.0, self._initial_speed()
        return self._stop_s(self._stops[-1]), 0.0

    def _stop_s(self, st: _Stop) -> float:
        if st.prim < 0:
            return 0.0
        p = self._prims[st.prim]
        return p.s0_m + p.length_m

    def _event_s(self, ev: _Event) -> float:
        ev = ev.resolved()
        if ev.stop is not None:
            return self._stop_s(self._stops[ev.stop])
        if ev.prim < 0:
            return 0.0
        return self._prims[ev.prim].s0_m + ev.local_s

    def _target_at(self, s: float) -> float:
        v = self.speed_mps
        for ev, vt in self._changes:
            if self._event_s(ev) <= s:
                v = vt
        return v

    def _stretch_knots(self) -> list[tuple[float, float]]:
        s_a, v0 = self._stretch_start_s()
        later = sorted(((self._event_s(ev), vt) for ev, vt in self._changes if self._event_s(ev) > s_a),
                       key=lambda c: c[0])
        return forward_knots(s_a, v0, self._target_at(s_a), later, self.accel_mps2)

    def _check_anchor(self) -> None:
        """Before a stop: braking must not begin before the last LOITER_TIME is done."""
        if self._anchor is None:
            return
        prim_idx, local = self._anchor
        loop = self._prims[prim_idx].loop
        assert loop is not None
        for _ in range(1000):
            s_anchor = self._prims[prim_idx].s0_m + local
            knots = self._stretch_knots()
            s_b = self._end_s()
            if eval_knots(knots, s_anchor) <= 2.0 * self.accel_mps2 * (s_b - s_anchor) * (1.0 + 1e-9) and \
                    all(g <= 2.0 * self.accel_mps2 * (s_b - s) * (1.0 + 1e-9) + 1e-9
                        for s, g in knots if s_anchor < s < s_b):
                return
            self._prims[prim_idx].length_m += TAU * loop.radius_m   # one more turn before leaving
            for later in self._prims[prim_idx + 1:]:
                later.s0_m += TAU * loop.radius_m

    def _layout(self) -> None:
        s = 0.0
        for p in self._prims:
            p.s0_m = s
            s += p.length_m
        self._prim_starts = [p.s0_m for p in self._prims]
        self.path_length_m = s

    def _time(self) -> None:
        changes = sorted(((self._event_s(ev), vt) for ev, vt in self._changes), key=lambda c: c[0])
        self._profile = profile = SpeedProfile.build(
            [self._stop_s(st) for st in self._stops], [st.hold_s for st in self._stops], self._open_end,
            changes, self._initial_speed(), self.speed_mps, self.accel_mps2, self.start_time_s)
        stop_done = profile.stop_done_s
        # the executed items
        steps = []
        t_prev = self.start_time_s
        for item, ev in self._events:
            base = ev.resolved()
            if base.never:
                done = math.inf
            elif base.stop is not None:
                done = stop_done[base.stop]
            else:
                done = profile.time_at(self._event_s(base))
            done = max(t_prev, done)
            steps.append(MissionStep(item.seq, item.command, t_prev, done))
            t_prev = done
        self.steps: tuple[MissionStep, ...] = tuple(steps)
        self._done_times = [st.done_time_s for st in steps]
        self.complete_time_s: float | None = (self.start_time_s if not steps else
                                              None if math.isinf(steps[-1].done_time_s) else steps[-1].done_time_s)

    # --- queries ------------------------------------------------------------------------

    def _geometry(self, s: float) -> Reference:
        """Unit-speed sample at arc length ``s``: position, tangent, curvature vector, its rate."""
        if not self._prims:
            return Reference(self._start[0], self._start[1], 0.0, 0.0, 0.0, 0.0)
        i = max(0, bisect.bisect_right(self._prim_starts, s) - 1)
        p = self._prims[i]
        local = min(max(s - p.s0_m, 0.0), p.length_m)
        if p.is_run:
            local = min(local, max(p.length_m - 1e-9, 0.0))
        return p.sampler.sample(local)

    def sample(self, t_s: float) -> Reference:
        if t_s < self.start_time_s:
            g = self._geometry(0.0)
            v = self._profile.segments[0].v0_mps
            dt = t_s - self.start_time_s
            return Reference(g.x_m + g.vx_mps * v * dt, g.y_m + g.vy_mps * v * dt, g.vx_mps * v, g.vy_mps * v, 0.0, 0.0)
        s, v, a = self._profile.state(t_s)
        g = self._geometry(s)
        v2 = v * v
        return Reference(g.x_m, g.y_m, g.vx_mps * v, g.vy_mps * v,
                         g.ax_mps2 * v2 + g.vx_mps * a, g.ay_mps2 * v2 + g.vy_mps * a,
                         g.jx_mps3 * v2 * v + 3.0 * g.ax_mps2 * v * a, g.jy_mps3 * v2 * v + 3.0 * g.ay_mps2 * v * a)

    def item_at(self, t_s: float) -> int | None:
        """The seq of the item being executed at ``t_s`` (the last one once all are done;
        None for a mission without items)."""
        if not self.steps:
            return None
        i = bisect.bisect_right(self._done_times, t_s)
        return self.steps[min(i, len(self.steps) - 1)].seq

    def done(self, t_s: float) -> bool:
        return self.complete_time_s is not None and t_s >= self.complete_time_s

    def planned_points(self, step_m: float = 0.5) -> Iterator[tuple[int, float, float]]:
        """The planned path (what ``sample`` runs along) every ``step_m`` of arc length or
        less, each point with the seq of the item being executed there: ``(seq, x_m, y_m)``,
        from the start; an unlimited loiter's circle once round."""
        if not self._prims:
            yield (self.steps[0].seq if self.steps else 0), self._start[0], self._start[1]
            return
        for p in self._prims:
            length = p.length_m if math.isfinite(p.length_m) else TAU * p.loop.radius_m
            n = max(1, int(math.ceil(length / step_m)))
            for k in range(n + 1):
                s = p.s0_m + length * k / n
                g = self._geometry(s)
                seq = self.item_at(self._profile.time_at(s))
                yield (seq if seq is not None else 0), g.x_m, g.y_m

    @property
    def max_speed_mps(self) -> float:
        return max([self.speed_mps, self._initial_speed()] + [vt for _, vt in self._changes])
