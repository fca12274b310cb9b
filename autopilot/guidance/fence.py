"""A geofence as plain geometry in the NED plane at home (x north, y east, metres).

ArduPilot's semantics (``AC_PolyFence_loader``): the boat is inside the fence when it is
inside **every** inclusion zone and outside **every** exclusion zone; zones are polygons
(at least 3 vertices, not self-intersecting) and circles (radius > 0). A point on a
boundary is inside (no breach).

``Fence.clearance_m(x, y)`` is the signed distance to the nearest boundary that limits
the boat: positive on the allowed side, negative outside (a breach), the worst zone's.
``breach(x, y)`` names the zone breached (or None); ``first_closer(points, margin_m)`` is
the first sampled point of a path closer than ``margin_m`` to the fence (or outside it).
Reasoning, conventions and the protocol: ``docs/fence.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

Vec = tuple[float, float]


def point_in_polygon(p: Vec, poly: Sequence[Vec]) -> bool:
    """Even-odd crossing test (a point exactly on an edge may go either way: use
    ``polygon_signed_distance`` when the boundary matters)."""
    x, y = p
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < xc:
                inside = not inside
    return inside


def segment_distance(p: Vec, a: Vec, b: Vec) -> float:
    """Distance from ``p`` to the segment ``a``-``b``."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0.0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
    return math.hypot(p[0] - (ax + t * dx), p[1] - (ay + t * dy))


def polygon_signed_distance(p: Vec, poly: Sequence[Vec]) -> float:
    """Distance to the polygon's boundary, positive inside, negative outside (0 on it)."""
    n = len(poly)
    d = min(segment_distance(p, poly[i], poly[(i + 1) % n]) for i in range(n))
    return d if d == 0.0 or point_in_polygon(p, poly) else -d


def _cross(o: Vec, a: Vec, b: Vec) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(a: Vec, b: Vec, c: Vec, d: Vec) -> bool:
    """Whether the closed segments a-b and c-d share a point."""
    d1, d2, d3, d4 = _cross(c, d, a), _cross(c, d, b), _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0) != (d2 > 0) and d1 != 0 and d2 != 0) and ((d3 > 0) != (d4 > 0) and d3 != 0 and d4 != 0):
        return True

    def on(p: Vec, q: Vec, r: Vec, cr: float) -> bool:     # r on segment p-q, given collinear
        return cr == 0 and min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    return on(c, d, a, d1) or on(c, d, b, d2) or on(a, b, c, d3) or on(a, b, d, d4)


def self_intersection(poly: Sequence[Vec]) -> tuple[int, int] | None:
    """The first pair of non-adjacent edges ``(i, j)`` (edge i joins vertex i to i+1) that
    touch or cross, or None for a simple polygon. O(n^2): fences have tens of vertices."""
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue                         # adjacent edges share a vertex
            if _segments_cross(a, b, poly[j], poly[(j + 1) % n]):
                return i, j
    return None


@dataclass(frozen=True, slots=True)
class Zone:
    """One fence zone: a polygon (``vertices``) or a circle (``centre``, ``radius_m``);
    ``inclusion`` True: the boat must stay inside, False: outside. ``first_seq`` is the
    fence item it came from (named in messages)."""

    inclusion: bool
    vertices: tuple[Vec, ...] = ()
    centre: Vec = (0.0, 0.0)
    radius_m: float = 0.0
    first_seq: int = 0

    @property
    def kind(self) -> str:
        shape = "polygon" if self.vertices else "circle"
        return f"{'inclusion' if self.inclusion else 'exclusion'} {shape}"

    def inside_distance_m(self, p: Vec) -> float:
        """Signed distance to the zone's boundary, positive inside it."""
        if self.vertices:
            return polygon_signed_distance(p, self.vertices)
        return self.radius_m - math.hypot(p[0] - self.centre[0], p[1] - self.centre[1])

    def clearance_m(self, p: Vec) -> float:
        """Signed distance to this zone's boundary, positive on the allowed side."""
        d = self.inside_distance_m(p)
        return d if self.inclusion else -d


@dataclass(frozen=True, slots=True)
class Fence:
    """Zones and an optional return point (MAV_CMD_NAV_FENCE_RETURN_POINT; stored and served,
    not used by a boat: RTL goes to a rally point or home). Without zones nothing is breached."""

    zones: tuple[Zone, ...] = ()
    return_point: Vec | None = None

    def __bool__(self) -> bool:
        return bool(self.zones)

    def worst(self, p: Vec) -> tuple[float, Zone | None]:
        """``(clearance_m, zone)`` of the zone that limits ``p`` most (inf, None without zones)."""
        best, which = math.inf, None
        for z in self.zones:
            c = z.clearance_m(p)
            if c < best:
                best, which = c, z
        return best, which

    def clearance_m(self, x_m: float, y_m: float) -> float:
        return self.worst((x_m, y_m))[0]

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.clearance_m(x_m, y_m) >= 0.0

    def breach(self, x_m: float, y_m: float) -> str | None:
        """Why ``(x_m, y_m)`` is outside the fence (the worst zone and how far), or None."""
        c, z = self.worst((x_m, y_m))
        if z is None or c >= 0.0:
            return None
        side = "outside" if z.inclusion else "inside"
        return f"fence breach: {-c:.1f} m {side} the {z.kind} of fence item {z.first_seq}"

    def first_closer(self, points: Iterable[tuple[int, float, float]], margin_m: float = 0.0
                     ) -> tuple[int, float, float, float] | None:
        """The first of ``points`` (``(tag, x_m, y_m)``) whose clearance is below ``margin_m``:
        ``(tag, x_m, y_m, clearance_m)``, or None when all keep it."""
        for tag, x, y in points:
            c = self.clearance_m(x, y)
            if c < margin_m:
                return tag, x, y, c
        return None


__all__ = ["Fence", "Vec", "Zone", "point_in_polygon", "polygon_signed_distance", "segment_distance",
           "self_intersection"]
