"""The scenario's ``[trajectory]`` table into a reference trajectory."""

from __future__ import annotations

from typing import Any

from core.fields import ConfigError, is_integer
from core.fields import number_field as _num

from .path import WaypointPath, lawnmower
from .trajectory import Circle, StraightLine, Trajectory, paper_circle

_FIELDS = {
    "paper_circle": set(),
    "circle": {"radius_m", "omega_radps", "speed_mps", "clockwise", "centre_x_m", "centre_y_m", "phase_rad"},
    "line": {"x0_m", "y0_m", "vx_mps", "vy_mps"},
    "lawnmower": {"origin_x_m", "origin_y_m", "leg_length_m", "spacing_m", "n_legs", "heading_rad",
                  "first_turn", "speed_mps", "turn_radius_m", "start_time_s"},
    "waypoints": {"points_ned_m", "speed_mps", "turn_radius_m", "start_time_s"},
}

#: one line per ``[trajectory] type`` (``usv list``); a type without one is a test failure
DESCRIPTIONS = {
    "paper_circle": "the paper's reference (Section 5): 300 m circle at 9 m/s, x_d = 300 sin(0.03 t)",
    "circle": "a circle of radius_m run at speed_mps (or omega_radps) about a centre, either way round",
    "line": "a straight line from (x0_m, y0_m) at the constant velocity (vx_mps, vy_mps)",
    "lawnmower": "a survey pattern: n_legs parallel legs of leg_length_m, spacing_m apart, filleted turns",
    "waypoints": "a path through points_ned_m at speed_mps, corners filleted at turn_radius_m",
}


def trajectory_types() -> dict[str, tuple[str, tuple[str, ...]]]:
    """``type -> (description, its fields)`` for every ``[trajectory] type``."""
    return {kind: (DESCRIPTIONS.get(kind, ""), tuple(sorted(fields))) for kind, fields in _FIELDS.items()}


def build_trajectory(table: dict[str, Any], where: str = "trajectory") -> Trajectory:
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    kind = table.get("type", "paper_circle")
    if not isinstance(kind, str) or kind not in _FIELDS:
        raise ConfigError(f"[{where}].type must be one of {', '.join(_FIELDS)}, got {kind!r}")
    for key in table:
        if key != "type" and key not in _FIELDS[kind]:
            known = f"known: {', '.join(sorted(_FIELDS[kind]))}" if _FIELDS[kind] else "it takes no other field"
            raise ConfigError(f"unknown field [{where}].{key} for type {kind!r} ({known})")
    try:
        if kind == "paper_circle":
            return paper_circle()
        if kind == "circle":
            centre = (_num(table, "centre_x_m", where, 0.0), _num(table, "centre_y_m", where, 0.0))
            phase = _num(table, "phase_rad", where, 0.0)
            radius = _num(table, "radius_m", where, gt=0.0, unit="m")
            if "speed_mps" in table:
                if "omega_radps" in table:
                    raise ConfigError(f"[{where}]: give omega_radps or speed_mps, not both")
                cw = table.get("clockwise", True)
                if not isinstance(cw, bool):
                    raise ConfigError(f"[{where}].clockwise must be true or false, got {cw!r}")
                speed = _num(table, "speed_mps", where, gt=0.0, unit="m/s", hint="the direction is clockwise = "
                             "true or false")
                return Circle.from_speed(radius, speed, cw, centre[0], centre[1], phase)
            omega = _num(table, "omega_radps", where, nonzero=True, hint="its sign is the direction: > 0 clockwise")
            return Circle(radius, omega, centre[0], centre[1], phase)
        if kind == "line":
            return StraightLine(_num(table, "x0_m", where, 0.0), _num(table, "y0_m", where, 0.0),
                                _num(table, "vx_mps", where), _num(table, "vy_mps", where))
        speed = _num(table, "speed_mps", where, gt=0.0, unit="m/s")
        radius = _num(table, "turn_radius_m", where, gt=0.0, unit="m")
        start = _num(table, "start_time_s", where, 0.0, ge=0.0, unit="s")
        if kind == "lawnmower":
            n_legs = table.get("n_legs", 4)
            if not is_integer(n_legs) or n_legs < 1:
                raise ConfigError(f"[{where}].n_legs must be an integer >= 1, got {n_legs!r}")
            turn = table.get("first_turn", "starboard")
            if turn not in ("starboard", "port"):
                raise ConfigError(f"[{where}].first_turn must be 'starboard' or 'port', got {turn!r}")
            pts = lawnmower(_num(table, "origin_x_m", where, 0.0), _num(table, "origin_y_m", where, 0.0),
                            _num(table, "leg_length_m", where, gt=0.0, unit="m"),
                            _num(table, "spacing_m", where, gt=0.0, unit="m"), n_legs,
                            _num(table, "heading_rad", where, 0.0), turn)
            return WaypointPath(pts, speed, radius, start)
        raw = table.get("points_ned_m")
        if not isinstance(raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in raw):
            raise ConfigError(f"[{where}].points_ned_m must be a list of [x_m, y_m] pairs, got {raw!r}"[:300])
        pts = [(_num({"x": p[0]}, "x", f"{where}.points_ned_m"), _num({"y": p[1]}, "y", f"{where}.points_ned_m")) for p in raw]
        return WaypointPath(pts, speed, radius, start)
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(f"[{where}]: {exc}") from None
