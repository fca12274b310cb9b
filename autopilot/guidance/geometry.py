"""Plane geometry of paths (NED ``(north, east)`` points in metres, headings in radians from north).

Points and headings (``distance``, ``heading``, ``starboard_normal``, ``turn_angle``), the
fillet of a corner (``fillet_cut_m``: how far before the corner a fillet arc of a given
radius begins), tangent lines between turning circles (``tangent``) and a turning circle
(``Loop``: centre, radius, direction). Used by ``path.WaypointPath`` and the mission
compiler (``mission.MissionReference``); the constructions are in ``docs/guidance.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec = tuple[float, float]
TAU = 2.0 * math.pi


def distance(a: Vec, b: Vec) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def heading(a: Vec, b: Vec) -> float:
    """The heading of the line from ``a`` to ``b``."""
    return math.atan2(b[1] - a[1], b[0] - a[0])


def starboard_normal(h: float) -> Vec:
    """The unit vector 90 degrees to starboard of heading ``h`` (NED)."""
    return (-math.sin(h), math.cos(h))


def turn_angle(h_in: float, h_out: float) -> float:
    """The turn from heading ``h_in`` to ``h_out``, in [-pi, pi] (> 0: to starboard)."""
    return math.remainder(h_out - h_in, TAU)


def fillet_cut_m(radius_m: float, turn_rad: float) -> float:
    """Distance from a corner turning by ``turn_rad`` to where its fillet arc of ``radius_m``
    begins (and ends): ``r tan(|d| / 2)``; infinite for a U-turn."""
    return radius_m * math.tan(abs(turn_rad) / 2.0) if abs(turn_rad) < math.pi - 1e-9 else math.inf


def fillet_miss_m(radius_m: float, turn_rad: float) -> float:
    """How far a fillet arc of ``radius_m`` passes from the corner it rounds (turning by
    ``turn_rad``): ``r (1 / cos(|d| / 2) - 1)``, at the arc's middle; infinite for a U-turn."""
    half = abs(turn_rad) / 2.0
    return radius_m * (1.0 / math.cos(half) - 1.0) if half < math.pi / 2.0 - 1e-9 else math.inf


def tangent(c1: Vec, r1: float, s1: float, c2: Vec, r2: float, s2: float) -> tuple[float, Vec, Vec] | None:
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
    n = starboard_normal(h)
    return h, (c1[0] - s1 * r1 * n[0], c1[1] - s1 * r1 * n[1]), (c2[0] - s2 * r2 * n[0], c2[1] - s2 * r2 * n[1])


@dataclass(frozen=True, slots=True)
class Loop:
    """A turning circle: ``centre``, ``radius_m``, ``turn`` +1 clockwise / -1 anticlockwise."""

    centre: Vec
    radius_m: float
    turn: float

    def phase(self, p: Vec) -> float:
        return math.atan2(p[1] - self.centre[1], p[0] - self.centre[0])

    def point(self, phase: float) -> Vec:
        return (self.centre[0] + self.radius_m * math.cos(phase), self.centre[1] + self.radius_m * math.sin(phase))

    def heading_at(self, phase: float) -> float:
        return phase + self.turn * math.pi / 2.0

    def sweep(self, from_phase: float, to_phase: float) -> float:
        """Arc length from one phase to another in the turning direction, in [0, 2 pi R)."""
        ang = (to_phase - from_phase) * self.turn % TAU
        if ang > TAU - 1e-12:
            ang = 0.0
        return ang * self.radius_m
