"""Fence and rally plans: the items of MAV_MISSION_TYPE_FENCE (1) and MAV_MISSION_TYPE_RALLY (2),
their checks and their geometry at home.

Fence items (ArduPilot's and the MAVLink standard's encoding), each in a global frame
(latitude / longitude in x / y, as mission items: ``mission_items.POSITION_FRAMES``):

=====================================  ====  =============================================
NAV_FENCE_RETURN_POINT                 5000  at most one; stored and served (not used by a boat)
NAV_FENCE_POLYGON_VERTEX_INCLUSION     5001  p1 vertex count (integer >= 3), on every vertex
NAV_FENCE_POLYGON_VERTEX_EXCLUSION     5002  as above
NAV_FENCE_CIRCLE_INCLUSION             5003  p1 radius m (finite, > 0), the centre in x / y
NAV_FENCE_CIRCLE_EXCLUSION             5004  as above
=====================================  ====  =============================================

A polygon is ``p1`` consecutive vertex items of the same command, each with the same ``p1``.
Rally items: NAV_RALLY_POINT (5100), a position in a global frame.

Refusals (``MAV_MISSION_RESULT``, the first failure): an unsupported command UNSUPPORTED, a
frame UNSUPPORTED_FRAME, latitude / longitude INVALID_PARAM5_X / PARAM6_Y, a vertex count
below 3 or beyond the upload, a polygon cut short or whose vertices disagree on the count
INVALID_PARAM1, a radius <= 0 INVALID_PARAM1, a self-intersecting polygon or a second return
point MAV_MISSION_INVALID. Messages name the item (``item 4 (NAV_FENCE_...)``).
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from core.geodesy import Home
from core.geodesy import ned_from_geodetic as _geodesy_ned

from autopilot.guidance.fence import Fence, Vec, Zone, self_intersection

from autopilot.mavlink.enums import MavMissionResult, mavlink
from autopilot.mavlink.mission_items import POSITION_FRAMES, MissionItem, Verdict, _OK, _is_integer

R = MavMissionResult

MISSION_TYPE_FENCE = mavlink.MAV_MISSION_TYPE_FENCE
MISSION_TYPE_RALLY = mavlink.MAV_MISSION_TYPE_RALLY

FENCE_RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT
POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT

POLYGON_COMMANDS = frozenset({POLYGON_INCLUSION, POLYGON_EXCLUSION})
CIRCLE_COMMANDS = frozenset({CIRCLE_INCLUSION, CIRCLE_EXCLUSION})
FENCE_COMMANDS = POLYGON_COMMANDS | CIRCLE_COMMANDS | {FENCE_RETURN_POINT}
INCLUSION_COMMANDS = frozenset({POLYGON_INCLUSION, CIRCLE_INCLUSION})
RALLY_COMMANDS = frozenset({RALLY_POINT})

NAMES = {cmd: mavlink.enums["MAV_CMD"][cmd].name.removeprefix("MAV_CMD_")
         for cmd in sorted(FENCE_COMMANDS | {RALLY_POINT})}


def _bad(code: R, item: MissionItem, text: str) -> Verdict:
    name = NAMES.get(item.command, f"MAV_CMD {item.command}")
    return (False, int(code), f"item {item.seq} ({name}): {text}")


def _position(item: MissionItem) -> Verdict:
    if item.frame not in POSITION_FRAMES:
        return _bad(R.MAV_MISSION_UNSUPPORTED_FRAME, item, f"frame {item.frame} not supported (accepted: "
                    f"{', '.join(map(str, sorted(POSITION_FRAMES)))})")
    if not (math.isfinite(item.x) and abs(item.x) <= 90.0):
        return _bad(R.MAV_MISSION_INVALID_PARAM5_X, item, f"latitude {item.x!r} deg is not in [-90, 90]")
    if not (math.isfinite(item.y) and abs(item.y) <= 180.0):
        return _bad(R.MAV_MISSION_INVALID_PARAM6_Y, item, f"longitude {item.y!r} deg is not in [-180, 180]")
    return _OK


def _seq_and_type(item: MissionItem, count: int, mission_type: int) -> Verdict:
    if item.mission_type != mission_type:
        return _bad(R.MAV_MISSION_UNSUPPORTED, item, f"mission_type {item.mission_type} in a plan of type "
                    f"{mission_type}")
    if not 0 <= item.seq < count:
        return _bad(R.MAV_MISSION_INVALID_SEQUENCE, item, f"seq {item.seq} outside 0..{count - 1}")
    return _OK


def _checked_head(item: MissionItem, count: int, mission_type: int, commands: frozenset, plan: str) -> Verdict:
    """What every item of a fence or rally plan must pass: type, seq, command, frame, position."""
    verdict = _seq_and_type(item, count, mission_type)
    if not verdict[0]:
        return verdict
    if item.command not in commands:
        return _bad(R.MAV_MISSION_UNSUPPORTED, item, f"command not supported in {plan} (supported: "
                    + ", ".join(f"{NAMES[c]} {c}" for c in sorted(commands)) + ")")
    return _position(item)


def validate_fence_item(item: MissionItem, count: int, **_limits) -> Verdict:
    """One fence item of a plan of ``count`` items (module doc)."""
    verdict = _checked_head(item, count, MISSION_TYPE_FENCE, FENCE_COMMANDS, "a fence")
    if not verdict[0]:
        return verdict
    p1 = item.param1
    if item.command in POLYGON_COMMANDS and not (_is_integer(p1) and 3 <= p1 <= count):
        return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"vertex count {p1!r} must be an integer in 3..{count}")
    if item.command in CIRCLE_COMMANDS and not (math.isfinite(p1) and p1 > 0.0):
        return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"radius {p1!r} m must be > 0")
    return _OK


def validate_rally_item(item: MissionItem, count: int, **_limits) -> Verdict:
    """One rally item of a plan of ``count`` items (module doc)."""
    return _checked_head(item, count, MISSION_TYPE_RALLY, RALLY_COMMANDS, "a rally plan")


def _each(items: Sequence[MissionItem], check: Callable[..., Verdict], max_items: int) -> Verdict:
    n = len(items)
    if n > max_items:
        return (False, int(R.MAV_MISSION_NO_SPACE), f"{n} items exceed the maximum of {max_items}")
    for i, item in enumerate(items):
        if item.seq != i:
            return (False, int(R.MAV_MISSION_INVALID_SEQUENCE), f"item at position {i} has seq {item.seq}")
        verdict = check(item, n)
        if not verdict[0]:
            return verdict
    return _OK


def polygons(items: Sequence[MissionItem]) -> list[tuple[int, int]]:
    """``(first index, vertex count)`` of each polygon of a fence whose items passed
    ``validate_fence_item`` and whose groups are consistent (``validate_fence``)."""
    out, i = [], 0
    while i < len(items):
        if items[i].command in POLYGON_COMMANDS:
            n = int(items[i].param1)
            out.append((i, n))
            i += n
        else:
            i += 1
    return out


def validate_fence(items: Sequence[MissionItem], *, max_items: int = 1000, **_limits) -> Verdict:
    """A whole fence plan: each item, then the polygons' groups (count, command, p1), at most
    one return point, no self-intersecting polygon (tested on latitude / longitude: the local
    tangent plane is an affine image of them at fence scales, which keeps crossings). Empty:
    valid (clears)."""
    verdict = _each(items, validate_fence_item, max_items)
    if not verdict[0]:
        return verdict
    returns = [it for it in items if it.command == FENCE_RETURN_POINT]
    if len(returns) > 1:
        return _bad(R.MAV_MISSION_INVALID, returns[1], f"a second return point (the first is item {returns[0].seq})")
    i = 0
    while i < len(items):
        first = items[i]
        if first.command not in POLYGON_COMMANDS:
            i += 1
            continue
        n = int(first.param1)
        group = items[i:i + n]
        if len(group) < n:
            return _bad(R.MAV_MISSION_INVALID_PARAM1, first, f"polygon of {n} vertices, but the fence ends after "
                        f"{len(group)}")
        for v in group[1:]:
            if v.command != first.command or v.param1 != first.param1:
                return _bad(R.MAV_MISSION_INVALID_PARAM1, v, f"vertex {v.seq - i} of the polygon starting at item "
                            f"{i} ({n} vertices) has command {v.command}, vertex count {v.param1:g}")
        crossing = self_intersection([(v.x, v.y) for v in group])
        if crossing is not None:
            a, b = crossing
            return _bad(R.MAV_MISSION_INVALID, first, f"polygon is self-intersecting (its edges from item "
                        f"{i + a} and from item {i + b} cross)")
        i += n
    return _OK


def validate_rally(items: Sequence[MissionItem], *, max_items: int = 1000, **_limits) -> Verdict:
    """A whole rally plan: each item. Empty: valid (clears)."""
    return _each(items, validate_rally_item, max_items)


def _ned_points(items: Sequence[MissionItem], home: Home,
                ned: Callable[..., tuple[float, float, float]] = _geodesy_ned) -> list[Vec]:
    out = []
    for it in items:
        n, e, _ = ned(it.x, it.y, home.h0_m, home)
        out.append((n, e))
    return out


def fence_from_items(items: Sequence[MissionItem], home: Home) -> Fence:
    """The fence of a validated plan, in NED metres at ``home``."""
    zones: list[Zone] = []
    ret: Vec | None = None
    for first, n in polygons(items):
        zones.append(Zone(items[first].command in INCLUSION_COMMANDS, tuple(_ned_points(items[first:first + n], home)),
                          first_seq=first))
    for i, it in enumerate(items):
        if it.command in CIRCLE_COMMANDS:
            zones.append(Zone(it.command in INCLUSION_COMMANDS, centre=_ned_points([it], home)[0],
                              radius_m=float(it.param1), first_seq=i))
        elif it.command == FENCE_RETURN_POINT:
            ret = _ned_points([it], home)[0]
    zones.sort(key=lambda z: z.first_seq)
    return Fence(tuple(zones), ret)


def rally_from_items(items: Sequence[MissionItem], home: Home) -> tuple[Vec, ...]:
    """The rally points of a validated plan, in NED metres at ``home``."""
    return tuple(_ned_points(items, home))
