"""Speed along a path with bounded acceleration: knots of ``v^2(s)`` and their timing.

A speed profile is piecewise linear in ``v^2`` over arc length ``s`` (constant acceleration
between knots): ``forward_knots`` ramps at ``accel`` from a start speed to each target speed
from where it is set, ``braked`` caps it by the braking curve ``2 a (s_b - s)`` to a stop at
``s_b``. ``SpeedProfile.build`` runs the stretches between stops (each held for its hold
time) into timed segments of constant acceleration; ``state(t)`` gives ``(s, v, a)`` at a
time, ``time_at(s)`` the first time at an arc length. Numbers only (docs/guidance.md).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

Knots = list[tuple[float, float]]          # (s_m, v^2 in m^2/s^2), s increasing


@dataclass(frozen=True, slots=True)
class ProfileSegment:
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


def eval_knots(knots: Knots, s: float) -> float:
    """``v^2`` at ``s`` (constant before the first knot and after the last)."""
    if s <= knots[0][0]:
        return knots[0][1]
    for (sa, ga), (sb, gb) in zip(knots, knots[1:]):
        if s <= sb:
            return ga if sb - sa <= 0.0 else ga + (gb - ga) * (s - sa) / (sb - sa)
    return knots[-1][1]


def forward_knots(s_a: float, v0: float, target0: float, changes: Sequence[tuple[float, float]],
                  accel: float) -> Knots:
    """v^2(s) from ``s_a``: start at ``v0``, ramp at ``accel`` to ``target0``, then to each
    later target ``(s, v)`` from where it is set; constant after the last knot."""
    knots = [(s_a, v0 * v0)]

    def ramp(s: float, vt: float) -> None:
        g = eval_knots(knots, s)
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


def braked(knots: Knots, s_b: float, accel: float) -> Knots:
    """``min(f, 2 a (s_b - s))`` on [start, s_b] as knots (f from :func:`forward_knots`)."""
    pts = [k for k in knots if k[0] < s_b] + [(s_b, eval_knots(knots, s_b))]
    out: Knots = []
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


def timed_segments(knots: Knots, t0: float) -> tuple[list[ProfileSegment], float]:
    """The knots run from time ``t0``: constant-acceleration segments and the end time."""
    segs = []
    t = t0
    for (sa, ga), (sb, gb) in zip(knots, knots[1:]):
        ds = sb - sa
        if ds <= 0.0:
            continue
        va, vb = math.sqrt(max(ga, 0.0)), math.sqrt(max(gb, 0.0))
        dt = 2.0 * ds / (va + vb)
        segs.append(ProfileSegment(t, dt, sa, va, (vb - va) / dt))
        t += dt
    return segs, t


def distance_in(knots: Knots, s0: float, duration_s: float) -> float:
    """Distance travelled in ``duration_s`` from ``s0`` along the profile ``knots``."""
    s, g, left = s0, eval_knots(knots, s0), duration_s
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


class SpeedProfile:
    """Timed constant-acceleration segments along arc length (:meth:`build`)."""

    def __init__(self, segments: list[ProfileSegment], stop_done_s: list[float]) -> None:
        self.segments = segments
        self.stop_done_s = stop_done_s               # when each stop's hold ends
        self._t0 = [sg.t0_s for sg in segments]
        self._s1 = [sg.s1_m if sg.v0_mps > 0.0 or sg.a_mps2 > 0.0 else sg.s0_m for sg in segments]

    @classmethod
    def build(cls, stops_s: Sequence[float], holds_s: Sequence[float], open_end: bool,
              changes: Sequence[tuple[float, float]], v0: float, target0: float, accel: float,
              t0: float) -> "SpeedProfile":
        """Start at ``v0`` (target ``target0``), change target at each ``(s, v)`` of
        ``changes`` (sorted), brake to rest at each stop ``stops_s[i]`` and hold
        ``holds_s[i]``; after the last stop at rest for good, unless ``open_end`` (the
        path goes on for ever after it)."""
        segs: list[ProfileSegment] = []
        stop_done: list[float] = []
        t = t0
        bounds = list(stops_s)
        s_a = 0.0
        change_s = [c[0] for c in changes]
        j = 0                                        # changes[:j] are at or before s_a
        for i, s_b in enumerate(bounds + ([math.inf] if open_end else [])):
            while j < len(changes) and changes[j][0] <= s_a:
                target0 = changes[j][1]
                j += 1
            inside = changes[j:bisect.bisect_left(change_s, s_b, lo=j)]
            knots = forward_knots(s_a, v0, target0, inside, accel)
            if math.isinf(s_b):
                part, t = timed_segments(knots, t)
                last_s, last_g = knots[-1]
                segs += part + [ProfileSegment(t, math.inf, last_s, math.sqrt(last_g), 0.0)]
                break
            part, t = timed_segments(braked(knots, s_b, accel), t)
            hold = holds_s[i]
            final = i == len(bounds) - 1 and not open_end
            segs += part + [ProfileSegment(t, math.inf if final else hold, s_b, 0.0, 0.0)]
            t += hold
            stop_done.append(t)
            s_a, v0 = s_b, 0.0
        return cls(segs, stop_done)

    def time_at(self, s: float) -> float:
        """The first time at arc length ``s``."""
        i = bisect.bisect_left(self._s1, s - 1e-9)
        i = min(i, len(self.segments) - 1)
        sg = self.segments[i]
        ds = max(0.0, s - sg.s0_m)
        if ds == 0.0:
            return sg.t0_s
        if abs(sg.a_mps2) < 1e-15:
            return sg.t0_s + (ds / sg.v0_mps if sg.v0_mps > 0.0 else 0.0)
        disc = max(0.0, sg.v0_mps * sg.v0_mps + 2.0 * sg.a_mps2 * ds)
        return sg.t0_s + (math.sqrt(disc) - sg.v0_mps) / sg.a_mps2

    def state(self, t_s: float) -> tuple[float, float, float]:
        """``(s_m, v_mps, a_mps2)`` at ``t_s`` (not before the first segment)."""
        i = bisect.bisect_right(self._t0, t_s) - 1
        sg = self.segments[i]
        tau = min(t_s - sg.t0_s, sg.dt_s)
        s = sg.s0_m + sg.v0_mps * tau + 0.5 * sg.a_mps2 * tau * tau
        v = sg.v0_mps + sg.a_mps2 * tau
        a = sg.a_mps2 if tau < sg.dt_s else 0.0
        if v <= 0.0 and a <= 0.0:
            v, a = 0.0, 0.0
        return s, v, a
