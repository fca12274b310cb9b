"""A validated mission as a reference for the trajectory-tracking controller.

``MissionReference(items, home, speed_mps=..., min_turn_radius_m=...)`` turns mission items
(``mission_items.MissionItem``, already accepted by ``validate_mission``) into a smooth
time-parameterised reference: ``sample(t_s) -> Reference`` (NED at ``home``: position,
velocity, acceleration, jerk), ``item_at(t_s)`` (the seq of the item being executed, what
MISSION_CURRENT reports), ``steps`` (each executed item with its start and done times) and
``complete_time_s`` (when the last item is done; ``None`` if the mission ends in an
unlimited loiter).

How it is built: a geometric path parameterised by arc length, run with a speed profile.

* Geometry. NAV_WAYPOINT legs are ``WaypointPath`` runs (straight legs, fillet arcs of
  ``min_turn_radius_m``), built at unit speed so that their time is arc length; loiters,
  and the arcs joining them, are ``Circle`` arcs (also at unit speed). A corner whose
  fillet of ``min_turn_radius_m`` does not fit in half of each adjacent leg (short legs,
  a near U-turn) becomes a *stop*: the reference slows to rest there and leaves along the
  new leg, rather than turning tighter than the vessel can.
* Loiters (NAV_LOITER_UNLIM / TURNS / TIME): a circle about the item's position with radius
  ``|param3|`` (0: ``default_loiter_radius_m``; below ``min_turn_radius_m``: that), clockwise
  for ``param3 >= 0`` and anticlockwise for ``param3 < 0`` (MAVLink's convention), entered
  tangentially: from outside along the tangent line; from inside (the paper's case, starting
  at the centre) along an arc of radius ``max(R/2, min_turn_radius_m)`` internally tangent
  to the circle (from the centre with ``R/2``: a half circle). LOITER_TURNS is done after
  ``param1`` turns, LOITER_TIME after ``param1`` seconds on the circle, LOITER_UNLIM never.
  It is left along the tangent towards what follows (loiter to loiter along the common
  tangent), after completing the turn to the exit point.
* NAV_RETURN_TO_LAUNCH: a leg back to home (the NED origin) and a stop there, for good; the
  mission is complete on arrival (later items are not executed, as in ArduPilot Rover).
* NAV_WAYPOINT ``param1 > 0`` (hold time): the reference stops at the waypoint for that long.
  ``param2`` is the acceptance radius (0: ``default_acceptance_radius_m``): a waypoint
  passed by a fillet is *reached* when the reference first comes within that radius of it,
  or at its closest approach (the fillet's middle) if it never does; a waypoint where the
  reference stops is reached on arrival (plus the hold time).
* DO_CHANGE_SPEED sets the speed from the point where the preceding NAV item was reached
  (``-1``: no change, ``-2``: back to ``speed_mps``); DO_JUMP is expanded with its repeat
  counts (``mission_items.execution_order``, bounded by ``max_steps``).
* Speed profile. Speed changes are ramps of ``accel_mps2``; the reference brakes at
  ``accel_mps2`` to each stop and starts again from rest (initially from
  ``start_speed_mps``; by default directly at the speed in force, as ``WaypointPath`` and
  the paper's reference do; lowered if the first stop is nearer than the braking distance
  from it). So the reference speed never exceeds the largest mission speed
  ``v_max`` and ``|acceleration| <= sqrt((v_max^2 / min_turn_radius_m)^2 + accel_mps2^2)``;
  position and velocity are continuous everywhere.
* LOITER_TIME seconds are counted with the speed profile; if braking for a stop that follows
  would have to begin before the loiter time is over, the exit is delayed by whole turns.
* Altitudes are not used (a surface vessel); positions are the WGS-84 tangent-plane NED of
  ``ned_from_geodetic(lat, lon, home.h0_m, home)``.

The paper's 300 m circle is the one-item mission ``NAV_LOITER_UNLIM`` at home with
``param3 = -300`` at 9 m/s: with ``start_xy_m=(0, 300)`` the reference is exactly
``trajectory.paper_circle()``; from the centre it first runs a 150 m half circle out to it.

``autocontinue = 0`` is not honoured (each item continues to the next). Rare geometries with
no tangent path (loiter circles that overlap with opposite directions, or nested ones) are
joined through the next circle's centre.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Callable, Sequence

from core.interface import Reference
from autopilot.guidance.path import WaypointPath
from autopilot.guidance.trajectory import Circle
from core.geodesy import Home
from core.geodesy import ned_from_geodetic as _geodesy_ned

from .mission_items import (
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

Vec = tuple[float, float]
_EPS_M = 1e-6
_TAU = 2.0 * math.pi


def _dist(a: Vec, b: Vec) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _normal(h: float) -> Vec:
    """The unit vector 90 degrees to starboard of heading ``h`` (NED)."""
    return (-math.sin(h), math.cos(h))


def _heading(a: Vec, b: Vec) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def _tangent(c1: Vec, r1: float, s1: float, c2: Vec, r2: float, s2: float) -> tuple[float, Vec, Vec] | None:
    """The line leaving circle 1 (centre, radius, turn +1 clockwise / -1) and arriving on
    circle 2 tangentially, both in their turning directions (radius 0: a point).
    ``(heading, departure point, arrival point)`` or None if there is none.

    A point ``p`` on a circle travelled with heading ``h`` has its centre at
    ``p + s r n(h)`` (``n`` to starboard), so the line's heading solves
    ``(c2 - c1) . n(h) = s2 r2 - s1 r1``."""
    dx, dy = c2[0] - c1[0], c2[1] - c1[1]
    span = math.hypot(dx, dy)
    k = s2 * r2 - s1 * r1
    if span < 1e-9 or abs(k) > span * (1.0 + 1e-12):
        return None
    h = math.atan2(dy, dx) - math.asin(max(-1.0, min(1.0, k / span)))
    n = _normal(h)
    return h, (c1[0] - s1 * r1 * n[0], c1[1] - s1 * r1 * n[1]), (c2[0] - s2 * r2 * n[0], c2[1] - s2 * r2 * n[1])


@dataclass(frozen=True, slots=True)
class _Loop:
    centre: Vec
    radius_m: float
    turn: float                      # +1 clockwise, -1 anticlockwise

    def phase(self, p: Vec) -> float:
        return math.atan2(p[1] - self.centre[1], p[0] - self.centre[0])

    def point(self, phase: float) -> Vec:
        return (self.centre[0] + self.radius_m * math.cos(phase), self.centre[1] + self.radius_m * math.sin(phase))

    def heading_at(self, phase: float) -> float:
        return phase + self.turn * math.pi / 2.0

    def sweep(self, from_phase: float, to_phase: float) -> float:
        """Arc length from one phase to another in the turning direction, in [0, 2 pi R)."""
        ang = (to_phase - from_phase) * self.turn % _TAU
        if ang > _TAU - 1e-12:
            ang = 0.0
        return ang * self.radius_m


@dataclass(slots=True)
class _Prim:
    sampler: WaypointPath | Circle
    length_m: float
    s0_m: float = 0.0
    is_run: bool = False
    loop: _Loop | None = None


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


@dataclass(frozen=True, slots=True)
class _Segment:
    t0_s: float
    dt_s: float                        # inf for the last one
    s0_m: float
    v0_mps: float
    a_mps2: float

    @property
    def s1_m(self) -> float:
        if math.isinf(self.dt_s):
            return math.inf
        return self.s0_m + self.v0_mps * self.dt_s + 0.5 * self.a_mps2 * self.dt_s * self.dt_s


# --- speed profiles: piecewise-linear v^2(s) ---------------------------------------------

def _eval(knots: list[tuple[float, float]], s: float) -> float:
    if s <= knots[0][0]:
        return knots[0][1]
    for (sa, ga), (sb, gb) in zip(knots, knots[1:]):
        if s <= sb:
            return ga if sb - sa <= 0.0 else ga + (gb - ga) * (s - sa) / (sb - sa)
    return knots[-1][1]


def _forward_knots(s_a: float, v0: float, target0: float, changes: list[tuple[float, float]],
                   accel: float) -> list[tuple[float, float]]:
    """v^2(s) from ``s_a``: start at ``v0``, ramp at ``accel`` to ``target0``, then to each
    later target from where it is set; constant after the last knot."""
    knots = [(s_a, v0 * v0)]

    def ramp(s: float, vt: float) -> None:
        g = _eval(knots, s)
        while knots and knots[-1][0] > s:
            knots.pop()
        if not knots or knots[-1][0] < s:
            knots.append((s, g))
        knots.append((s + abs(vt * vt - g) / (2.0 * accel), vt * vt))

    ramp(s_a, target0)
    for s_c, vt in changes:
        if s_c > s_a:
            ramp(s_c, vt)
    return knots


def _braked(knots: list[tuple[float, float]], s_b: float, accel: float) -> list[tuple[float, float]]:
    """``min(f, 2 a (s_b - s))`` on [start, s_b] as knots (f from :func:`_forward_knots`)."""
    pts = [k for k in knots if k[0] < s_b] + [(s_b, _eval(knots, s_b))]
    out: list[tuple[float, float]] = []
    brake = lambda s: 2.0 * accel * (s_b - s)  # noqa: E731
    for i, (s, g) in enumerate(pts):
        if i > 0:
            sp, gp = pts[i - 1]
            hp, h = gp - brake(sp), g - brake(s)
            if hp * h < 0.0:                         # f crosses the braking curve inside
                sx = sp + (s - sp) * hp / (hp - h)
                out.append((sx, brake(sx)))
        out.append((s, min(g, brake(s))))
    return out


def _segments(knots: list[tuple[float, float]], t0: float) -> tuple[list[_Segment], float]:
    segs = []
    t = t0
    for (sa, ga), (sb, gb) in zip(knots, knots[1:]):
        ds = sb - sa
        if ds <= 0.0:
            continue
        va, vb = math.sqrt(max(ga, 0.0)), math.sqrt(max(gb, 0.0))
        dt = 2.0 * ds / (va + vb)
        segs.append(_Segment(t, dt, sa, va, (vb - va) / dt))
        t += dt
    return segs, t


def _distance_in(knots: list[tuple[float, float]], s0: float, duration_s: float) -> float:
    """Distance travelled in ``duration_s`` from ``s0`` along the profile ``knots``."""
    s, g, left = s0, _eval(knots, s0), duration_s
    for sb, gb in knots:
        if sb <= s:
            continue
        va, vb = math.sqrt(max(g, 0.0)), math.sqrt(max(gb, 0.0))
        dt = 2.0 * (sb - s) / (va + vb)
        if dt >= left:
            a = (vb - va) / dt
            return s + va * left + 0.5 * a * left * left - s0
        left -= dt
        s, g = sb, gb
    return s - s0 + math.sqrt(max(g, 0.0)) * left


# --- the reference ------------------------------------------------------------------------

class MissionReference:
    """A mission as a time-parameterised reference (module doc)."""

    def __init__(self, items: Sequence[MissionItem], home: Home, *, speed_mps: float, min_turn_radius_m: float,
                 accel_mps2: float = 0.5, default_acceptance_radius_m: float = 2.0,
                 default_loiter_radius_m: float = 20.0, start_xy_m: Vec = (0.0, 0.0),
                 start_speed_mps: float | None = None, start_time_s: float = 0.0,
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

        # construction state
        self._prims: list[_Prim] = []
        self._run: list[Vec] = [start]
        self._run_heading_in: float | None = None     # heading arriving at run[0] (after an arc)
        self._pending: list[tuple[int, _Event, float]] = []   # (run index, event, acceptance radius)
        self._loop: _Loop | None = None               # on a loiter circle (the last primitive)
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
                ev = self._goto((0.0, 0.0), self._acceptance_m, hold_s=0.0, final=True)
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
            v2 = _eval(self._stretch_knots(), prim.s0_m + self._loop_done_s)
            self._set_exit(loop.point(self._done_phase() + loop.turn * v2 / (2.0 * self.accel_mps2) / loop.radius_m))
            prim.length_m = self._loop_done_s + v2 / (2.0 * self.accel_mps2)
        self._close_run()
        self._stop(0.0)

    def _goto(self, target: Vec, accept_m: float, hold_s: float, final: bool = False) -> _Event:
        if self._loop is not None:
            self._leave_loop_to(target)
        if _dist(self._run[-1], target) < _EPS_M:     # a repeated waypoint, or reached on the loop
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
        if _dist(p, x) < _EPS_M:
            return False
        if len(run) >= 2:
            prev = run[-2]
            d = math.remainder(_heading(p, x) - _heading(prev, p), _TAU)
            cut = self.min_turn_radius_m * math.tan(abs(d) / 2.0) if abs(d) < math.pi - 1e-9 else math.inf
            if cut > min(_dist(prev, p), _dist(p, x)) / 2.0:
                self._close_run()
                self._stop(0.0)
        elif self._run_heading_in is not None:
            d = math.remainder(_heading(p, x) - self._run_heading_in, _TAU)
            if abs(d) > 1e-6:                      # leaving an arc with a corner: stop first
                self._stop(0.0)
        self._run.append(x)
        if ev is not None:
            self._pending.append((len(self._run) - 1, ev, accept_m))
        return True

    def _run_heading_out(self) -> float | None:
        """The heading at the current point of the open run (None if free)."""
        if len(self._run) >= 2:
            return _heading(self._run[-2], self._run[-1])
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
            self._run_heading_in = _heading(run[-2], run[-1])

    def _resolve_run_events(self, path: WaypointPath, run: list[Vec], prim: int) -> None:
        """Where each waypoint of a run is reached (module doc), from the fillet geometry:
        cut ``r tan(|d|/2)``, arc ``r |d|`` at a corner turning by ``d``."""
        r = self.min_turn_radius_m
        n = len(run)
        legs = [_dist(run[i], run[i + 1]) for i in range(n - 1)]
        s_in = [0.0] * n
        arc = [0.0] * n
        s = 0.0          # where the path would be at run[k - 1] if the leg after it began there
        for k in range(1, n):
            cut = 0.0
            if k < n - 1:
                d = math.remainder(_heading(run[k], run[k + 1]) - _heading(run[k - 1], run[k]), _TAU)
                if abs(d) >= 1e-9:
                    cut, arc[k] = r * math.tan(abs(d) / 2.0), r * abs(d)
            s_in[k] = s + legs[k - 1] - cut       # the fillet at run[k] begins
            s = s_in[k] + arc[k] - cut
        total = path.duration_s
        for k, ev, accept in self._pending:
            if k == n - 1:
                ev.prim, ev.local_s = prim, total
                continue
            lo = s_in[k - 1] + arc[k - 1]         # the previous fillet's end
            mid = s_in[k] + arc[k] / 2.0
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

    def _loop_of(self, item: MissionItem) -> _Loop:
        r = abs(item.param3) if item.param3 != 0.0 else self._loiter_radius_m
        return _Loop(self._xy(item), max(r, self.min_turn_radius_m), 1.0 if item.param3 >= 0.0 else -1.0)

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
            length, never = item.param1 * _TAU * loop.radius_m, False
        else:
            s_entry = self._end_s()
            length, never = _distance_in(self._stretch_knots(), s_entry, item.param1), False
        circle = Circle.from_speed(loop.radius_m, 1.0, loop.turn > 0, loop.centre[0], loop.centre[1],
                                   loop.phase(start))
        idx = self._append_prim(_Prim(circle, length, loop=loop))
        self._loop, self._loop_done_s = loop, length
        if item.command == NAV_LOITER_TIME:
            self._anchor = (idx, length)
        if never:
            self._open_end = True
        return _Event(prim=idx, local_s=length, never=never)

    def _enter_from_point(self, loop: _Loop) -> Vec:
        """Join the circle from the current point; returns the entry point."""
        p = self._run[-1]
        d = _dist(p, loop.centre)
        rr = loop.radius_m
        if d > rr + _EPS_M:
            tangent = _tangent(p, 0.0, 0.0, loop.centre, rr, loop.turn)
            assert tangent is not None
            self._append_point(tangent[2], None, 0.0)
            return self._run[-1]
        if d >= rr - _EPS_M:                       # on the circle
            self._join_curve(loop.heading_at(loop.phase(p)))
            return p
        rho = max(rr / 2.0, self.min_turn_radius_m)
        h_ref = self._run_heading_out()
        if d > _EPS_M:
            u = ((loop.centre[0] - p[0]) / d, (loop.centre[1] - p[1]) / d)
        else:
            nn = _normal(0.0 if h_ref is None else h_ref)
            u = (loop.turn * nn[0], loop.turn * nn[1])
        small = _Loop((loop.centre[0] + (rr - rho) * u[0], loop.centre[1] + (rr - rho) * u[1]), rho, loop.turn)
        gap = _dist(p, small.centre)
        if gap < rho - _EPS_M or rho >= rr:
            # no internally tangent arc fits: go out beyond the circle first
            out = (loop.centre[0] + (rr + 2.0 * self.min_turn_radius_m) * u[0],
                   loop.centre[1] + (rr + 2.0 * self.min_turn_radius_m) * u[1])
            self._append_point(out, None, 0.0)
            return self._enter_from_point(loop)
        if gap > rho + _EPS_M:
            tangent = _tangent(p, 0.0, 0.0, small.centre, rho, loop.turn)
            assert tangent is not None
            self._append_point(tangent[2], None, 0.0)
            q = self._run[-1]
        else:
            q = p
            self._join_curve(small.heading_at(small.phase(p)))
        entry = loop.point(loop.phase((small.centre[0] + u[0] * rho, small.centre[1] + u[1] * rho)))
        self._close_run()
        self._append_arc(small, q, small.sweep(small.phase(q), small.phase(entry)))
        return entry

    def _join_curve(self, heading: float) -> None:
        """A curve starts at the current point with ``heading``: stop first if that is a corner."""
        h_in = self._run_heading_out()
        if h_in is not None and abs(math.remainder(heading - h_in, _TAU)) > 1e-6:
            self._close_run()
            self._stop(0.0)

    def _append_arc(self, loop: _Loop, start: Vec, length: float) -> None:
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
        d = _dist(target, loop.centre)
        rr = loop.radius_m
        if d > rr + _EPS_M:
            tangent = _tangent(loop.centre, rr, loop.turn, target, 0.0, 0.0)
            assert tangent is not None
            self._set_exit(tangent[1])
            return
        if d >= rr - _EPS_M:                       # the target is on the circle: go round to it, stop
            self._set_exit(target)
            self._stop(0.0)
            return
        # inside: the mirror image of entering from the target in the other direction
        mirror = _Loop(loop.centre, rr, -loop.turn)
        rho = max(rr / 2.0, self.min_turn_radius_m)
        u = ((loop.centre[0] - target[0]) / d, (loop.centre[1] - target[1]) / d) if d > _EPS_M else (1.0, 0.0)
        small_c = (loop.centre[0] + (rr - rho) * u[0], loop.centre[1] + (rr - rho) * u[1])
        if rho >= rr or _dist(target, small_c) < rho - _EPS_M:
            out = (loop.centre[0] + (rr + 2.0 * self.min_turn_radius_m) * u[0],
                   loop.centre[1] + (rr + 2.0 * self.min_turn_radius_m) * u[1])
            self._leave_loop_to(out)
            self._append_point(out, None, 0.0)
            return
        small = _Loop(small_c, rho, loop.turn)
        exit_point = mirror.point(mirror.phase((small_c[0] + u[0] * rho, small_c[1] + u[1] * rho)))
        if _dist(target, small_c) > rho + _EPS_M:
            tangent = _tangent(target, 0.0, 0.0, small_c, rho, mirror.turn)
            assert tangent is not None
            q = tangent[2]
        else:
            q = target
        self._set_exit(exit_point)
        self._append_arc(small, exit_point, small.sweep(small.phase(exit_point), small.phase(q)))

    def _loop_to_loop(self, nxt: _Loop) -> Vec:
        cur = self._loop
        assert cur is not None
        if _dist(cur.centre, nxt.centre) < _EPS_M and abs(cur.radius_m - nxt.radius_m) < _EPS_M and \
                cur.turn == nxt.turn:
            done = cur.point(self._done_phase())
            self._set_exit(done)
            return done
        tangent = _tangent(cur.centre, cur.radius_m, cur.turn, nxt.centre, nxt.radius_m, nxt.turn)
        if tangent is None:                        # no common tangent: through the next centre
            self._leave_loop_to(nxt.centre)
            self._append_point(nxt.centre, None, 0.0)
            return self._enter_from_point(nxt)
        self._set_exit(tangent[1])
        self._append_point(tangent[2], None, 0.0)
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
        return _forward_knots(s_a, v0, self._target_at(s_a), later, self.accel_mps2)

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
            if _eval(knots, s_anchor) <= 2.0 * self.accel_mps2 * (s_b - s_anchor) * (1.0 + 1e-9) and \
                    all(g <= 2.0 * self.accel_mps2 * (s_b - s) * (1.0 + 1e-9) + 1e-9
                        for s, g in knots if s_anchor < s < s_b):
                return
            self._prims[prim_idx].length_m += _TAU * loop.radius_m   # one more turn before leaving
            for later in self._prims[prim_idx + 1:]:
                later.s0_m += _TAU * loop.radius_m

    def _layout(self) -> None:
        s = 0.0
        for p in self._prims:
            p.s0_m = s
            s += p.length_m
        self._prim_starts = [p.s0_m for p in self._prims]
        self.path_length_m = s

    def _time(self) -> None:
        segs: list[_Segment] = []
        stop_done: list[float] = []                  # when each stop's hold ends
        t = self.start_time_s
        bounds = [self._stop_s(st) for st in self._stops]
        s_a, v0 = 0.0, self._initial_speed()
        changes = sorted(((self._event_s(ev), vt) for ev, vt in self._changes), key=lambda c: c[0])
        change_s = [c[0] for c in changes]
        target0 = self.speed_mps
        j = 0                                        # changes[:j] are at or before s_a
        for i, s_b in enumerate(bounds + ([math.inf] if self._open_end else [])):
            while j < len(changes) and changes[j][0] <= s_a:
                target0 = changes[j][1]
                j += 1
            inside = changes[j:bisect.bisect_left(change_s, s_b, lo=j)]
            knots = _forward_knots(s_a, v0, target0, inside, self.accel_mps2)
            if math.isinf(s_b):
                part, t = _segments(knots, t)
                last_s, last_g = knots[-1]
                segs += part + [_Segment(t, math.inf, last_s, math.sqrt(last_g), 0.0)]
                break
            part, t = _segments(_braked(knots, s_b, self.accel_mps2), t)
            hold = self._stops[i].hold_s
            final = i == len(bounds) - 1 and not self._open_end
            segs += part + [_Segment(t, math.inf if final else hold, s_b, 0.0, 0.0)]
            t += hold
            stop_done.append(t)
            s_a, v0 = s_b, 0.0
        self._segs = segs
        self._seg_t0 = [sg.t0_s for sg in segs]
        self._seg_s1 = [sg.s1_m if sg.v0_mps > 0.0 or sg.a_mps2 > 0.0 else sg.s0_m for sg in segs]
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
                done = self._time_at(self._event_s(base))
            done = max(t_prev, done)
            steps.append(MissionStep(item.seq, item.command, t_prev, done))
            t_prev = done
        self.steps: tuple[MissionStep, ...] = tuple(steps)
        self._done_times = [st.done_time_s for st in steps]
        self.complete_time_s: float | None = (self.start_time_s if not steps else
                                              None if math.isinf(steps[-1].done_time_s) else steps[-1].done_time_s)

    def _time_at(self, s: float) -> float:
        """The first time the reference is at arc length ``s``."""
        i = bisect.bisect_left(self._seg_s1, s - 1e-9)
        i = min(i, len(self._segs) - 1)
        sg = self._segs[i]
        ds = max(0.0, s - sg.s0_m)
        if ds == 0.0:
            return sg.t0_s
        if abs(sg.a_mps2) < 1e-15:
            return sg.t0_s + (ds / sg.v0_mps if sg.v0_mps > 0.0 else 0.0)
        disc = max(0.0, sg.v0_mps * sg.v0_mps + 2.0 * sg.a_mps2 * ds)
        return sg.t0_s + (math.sqrt(disc) - sg.v0_mps) / sg.a_mps2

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
            v = self._segs[0].v0_mps
            dt = t_s - self.start_time_s
            return Reference(g.x_m + g.vx_mps * v * dt, g.y_m + g.vy_mps * v * dt, g.vx_mps * v, g.vy_mps * v, 0.0, 0.0)
        i = bisect.bisect_right(self._seg_t0, t_s) - 1
        sg = self._segs[i]
        tau = min(t_s - sg.t0_s, sg.dt_s)
        s = sg.s0_m + sg.v0_mps * tau + 0.5 * sg.a_mps2 * tau * tau
        v = sg.v0_mps + sg.a_mps2 * tau
        a = sg.a_mps2 if tau < sg.dt_s else 0.0
        if v <= 0.0 and a <= 0.0:
            v, a = 0.0, 0.0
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

    @property
    def max_speed_mps(self) -> float:
        return max([self.speed_mps, self._initial_speed()] + [vt for _, vt in self._changes])
