"""Waypoint paths as smooth time-parameterised references.

``WaypointPath`` joins straight legs between waypoints with circular fillet arcs of radius
``turn_radius_m`` and runs the resulting curve at constant ``speed_mps``. The reference
velocity is continuous and bounded by ``speed_mps``; the acceleration is zero on the legs
and ``speed^2 / radius`` (pointing to the arc's centre) on the arcs: a vessel that can hold
that lateral acceleration can follow it exactly. After the last waypoint the reference
stops there (velocity and acceleration zero).

``lawnmower`` builds the waypoints of a survey pattern (parallel legs joined by short
cross legs), the standard coverage pattern of hydrographic USVs.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

from core.interface import Reference

from .geometry import distance, heading, turn_angle


@dataclass(frozen=True, slots=True)
class _Segment:
    t0_s: float
    length_m: float
    kind: str                      # "line" or "arc"
    x0_m: float
    y0_m: float
    heading_rad: float             # course at the start of the segment (NED, from north)
    centre_x_m: float = 0.0
    centre_y_m: float = 0.0
    turn: float = 0.0              # +1 clockwise (to starboard), -1 anticlockwise


class WaypointPath:
    """A path through ``waypoints_ned`` [(x_m, y_m), ...] at ``speed_mps``."""

    def __init__(self, waypoints_ned: Sequence[tuple[float, float]], speed_mps: float, turn_radius_m: float,
                 start_time_s: float = 0.0) -> None:
        pts = [(float(x), float(y)) for x, y in waypoints_ned]
        if len(pts) < 2:
            raise ValueError("path: needs at least two waypoints")
        if not all(math.isfinite(c) for p in pts for c in p):
            raise ValueError("path: waypoints must be finite")
        if not (speed_mps > 0.0 and math.isfinite(speed_mps)):
            raise ValueError("path: speed_mps must be a finite number > 0")
        if not (turn_radius_m > 0.0 and math.isfinite(turn_radius_m)):
            raise ValueError("path: turn_radius_m must be a finite number > 0")
        # drop repeated points
        clean = [pts[0]]
        for p in pts[1:]:
            if distance(p, clean[-1]) > 1e-9:
                clean.append(p)
        if len(clean) < 2:
            raise ValueError("path: waypoints must not all coincide")
        self.speed_mps = float(speed_mps)
        self.turn_radius_m = float(turn_radius_m)
        self.start_time_s = float(start_time_s)
        self.waypoints = tuple(clean)
        #: per waypoint, (arc length where its fillet begins, the fillet's length); (s, 0) where
        #: the path goes straight through (the first: (0, 0); the last: (its length, 0))
        self.fillets_m: tuple[tuple[float, float], ...] = ()
        self._segments = self._build(clean, turn_radius_m)
        self._starts = [s.t0_s for s in self._segments]
        last = self._segments[-1]
        self.duration_s = last.t0_s + last.length_m / self.speed_mps

    def _build(self, pts: list[tuple[float, float]], radius: float) -> list[_Segment]:
        n = len(pts)
        headings = [heading(pts[i], pts[i + 1]) for i in range(n - 1)]
        lengths = [distance(pts[i + 1], pts[i]) for i in range(n - 1)]
        # tangent distance of the fillet at each interior waypoint, limited by half the legs
        cut = [0.0] * n
        turn = [0.0] * n
        for i in range(1, n - 1):
            d = turn_angle(headings[i - 1], headings[i])
            if abs(d) < 1e-9:
                continue
            r_max = min(lengths[i - 1], lengths[i]) / 2.0 / math.tan(abs(d) / 2.0) if abs(d) < math.pi - 1e-9 else 0.0
            rr = min(radius, r_max)
            cut[i] = rr * math.tan(abs(d) / 2.0)
            turn[i] = d
        segs: list[_Segment] = []
        fillets = [(0.0, 0.0)]
        s = 0.0
        v = self.speed_mps
        for i in range(n - 1):
            h = headings[i]
            start_cut = cut[i]
            end_cut = cut[i + 1]
            line_len = lengths[i] - start_cut - end_cut
            lx = pts[i][0] + start_cut * math.cos(h)
            ly = pts[i][1] + start_cut * math.sin(h)
            if line_len > 1e-9:
                segs.append(_Segment(s / v, line_len, "line", lx, ly, h))
                s += line_len
            if i + 1 < n - 1:
                fillets.append((s, 0.0))
            if i + 1 < n - 1 and turn[i + 1] != 0.0:
                d = turn[i + 1]
                rr = cut[i + 1] / math.tan(abs(d) / 2.0)
                side = 1.0 if d > 0 else -1.0
                ax = pts[i + 1][0] - end_cut * math.cos(h)
                ay = pts[i + 1][1] - end_cut * math.sin(h)
                # centre is to starboard (side > 0) or port of the course
                cx = ax + rr * math.cos(h + side * math.pi / 2.0)
                cy = ay + rr * math.sin(h + side * math.pi / 2.0)
                arc_len = rr * abs(d)
                if arc_len > 1e-9:
                    segs.append(_Segment(s / v, arc_len, "arc", ax, ay, h, cx, cy, side))
                    fillets[-1] = (s, arc_len)
                    s += arc_len
        fillets.append((s, 0.0))
        self.fillets_m = tuple(fillets)
        return segs

    def sample(self, t_s: float) -> Reference:
        t = t_s - self.start_time_s
        v = self.speed_mps
        if t <= 0.0:
            seg = self._segments[0]
            c, s = math.cos(seg.heading_rad), math.sin(seg.heading_rad)
            return Reference(seg.x0_m + v * t * c, seg.y0_m + v * t * s, v * c, v * s, 0.0, 0.0)
        if t >= self.duration_s:
            x, y = self.waypoints[-1]
            return Reference(x, y, 0.0, 0.0, 0.0, 0.0)
        i = bisect.bisect_right(self._starts, t) - 1
        seg = self._segments[i]
        dist = (t - seg.t0_s) * v
        if seg.kind == "line":
            c, s = math.cos(seg.heading_rad), math.sin(seg.heading_rad)
            return Reference(seg.x0_m + dist * c, seg.y0_m + dist * s, v * c, v * s, 0.0, 0.0)
        rr = math.hypot(seg.x0_m - seg.centre_x_m, seg.y0_m - seg.centre_y_m)
        course = seg.heading_rad + seg.turn * dist / rr
        c, s = math.cos(course), math.sin(course)
        # position: centre minus the radius vector pointing from the boat to the centre
        nx = math.cos(course + seg.turn * math.pi / 2.0)
        ny = math.sin(course + seg.turn * math.pi / 2.0)
        a = v * v / rr
        w = seg.turn * v / rr
        # jerk: the unit normal n turns at w, so d(a n)/dt = a w (-n_y, n_x)
        return Reference(seg.centre_x_m - rr * nx, seg.centre_y_m - rr * ny, v * c, v * s, a * nx, a * ny,
                         -a * w * ny, a * w * nx)


def lawnmower(origin_x_m: float, origin_y_m: float, leg_length_m: float, spacing_m: float, n_legs: int,
              heading_rad: float = 0.0, first_turn: str = "starboard") -> list[tuple[float, float]]:
    """Waypoints of a survey pattern: ``n_legs`` parallel legs of ``leg_length_m`` along
    ``heading_rad``, ``spacing_m`` apart, alternating direction."""
    if n_legs < 1 or leg_length_m <= 0 or spacing_m <= 0:
        raise ValueError("lawnmower: n_legs >= 1, leg_length_m > 0 and spacing_m > 0 are required")
    if first_turn not in ("starboard", "port"):
        raise ValueError("lawnmower: first_turn must be 'starboard' or 'port'")
    side = 1.0 if first_turn == "starboard" else -1.0
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    px, py = -s * side, c * side  # unit vector to starboard (or port) of the legs
    pts = []
    for k in range(n_legs):
        a = (0.0, leg_length_m) if k % 2 == 0 else (leg_length_m, 0.0)
        for along in a:
            pts.append((origin_x_m + along * c + k * spacing_m * px, origin_y_m + along * s + k * spacing_m * py))
    return pts


class ProfiledPath:
    """``path``'s curve run at a speed profile instead of its constant speed: from ``v0_mps``
    towards ``path.speed_mps`` at ``accel_mps2`` and braking at it to rest at the end
    (``speed_profile.SpeedProfile``): the reference velocity is continuous from the start to
    the stop (GUIDED and RTL: no step in the command when the boat arrives)."""

    def __init__(self, path: WaypointPath, accel_mps2: float, v0_mps: float = 0.0) -> None:
        from .speed_profile import SpeedProfile

        if not (accel_mps2 > 0.0 and math.isfinite(accel_mps2)):
            raise ValueError("path: accel_mps2 must be a finite number > 0")
        self.path = path
        self.speed_mps = path.speed_mps
        self.turn_radius_m = path.turn_radius_m
        self.waypoints = path.waypoints
        self.start_time_s = path.start_time_s
        self.length_m = path.duration_s * path.speed_mps
        v0 = min(max(float(v0_mps), 0.0), path.speed_mps)
        self.profile = SpeedProfile.build([self.length_m], [0.0], False, (), v0, path.speed_mps, accel_mps2, 0.0)
        self.duration_s = self.profile.stop_done_s[-1]

    def sample(self, t_s: float) -> Reference:
        s, v, a_t = self.profile.state(max(0.0, t_s - self.start_time_s))      # before the start: there
        if s >= self.length_m:
            x, y = self.waypoints[-1]
            return Reference(x, y, 0.0, 0.0, 0.0, 0.0)
        g = self.path.sample(self.path.start_time_s + s / self.speed_mps)
        ux, uy = g.vx_mps / self.speed_mps, g.vy_mps / self.speed_mps
        k = (v / self.speed_mps) ** 2                    # the arc's centripetal part scales with v^2
        return Reference(g.x_m, g.y_m, v * ux, v * uy, a_t * ux + k * g.ax_mps2, a_t * uy + k * g.ay_mps2)
