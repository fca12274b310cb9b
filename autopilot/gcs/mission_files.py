"""Mission files: QGC WPL 110 text and QGroundControl ``.plan`` JSON.

Both read into (and write from) the normalised :class:`~autopilot.mavlink.mission_items.MissionItem`
(degrees, items numbered 0..n-1) plus an optional planned home. Reading checks the format
only; whether the vehicle can fly the items is ``validate_mission``'s business. Every error
is a :class:`MissionFileError` naming the file and the line (WPL) or item (``.plan``).

QGC WPL 110 (https://mavlink.io/en/file_formats/): a header line ``QGC WPL 110``, then one
item a line, tab-separated (any whitespace is accepted on reading, as pymavlink does)::

    seq  current  frame  command  p1  p2  p3  p4  lat/x  lon/y  alt/z  autocontinue

Lines starting with ``#`` are comments. Latitude / longitude are plain degrees whatever the
frame. **Home as item 0**: Mission Planner, MAVProxy (``wp save``) and QGroundControl's WPL
export write the home position as item 0 (ArduPilot's seq-0-is-home convention, which this
vehicle's mission protocol follows on the wire too, ``mission_numbering.py``); a mission here
is the flown items only, so the file's home line is not one of them. :func:`load_wpl` takes
``home_is_item0``: ``True`` / ``False`` decide; ``None`` (default) detects it -- item 0 is
taken for home when it has the signature those tools write (seq 0, current 1, frame
MAV_FRAME_GLOBAL 0, command NAV_WAYPOINT 16 (or 0, Mission Planner), params 1-4 zero) and a
later item uses another frame (their missions use relative altitude, frame 3). The result
says which was chosen (``MissionFile.home_is_item0``). :func:`save_wpl` writes a home line
when given ``home``, so the file reads back the same in those tools.

The format is the one ``pymavlink.mavwp.MAVWPLoader`` reads and writes (the tests check both
directions against it), but it is parsed here: MAVWPLoader's errors carry no line number,
its writer rounds latitude / longitude to 1e-6 degree (0.11 m; MISSION_ITEM_INT carries
1e-7), it renumbers items and rewrites a command 0 at seq 0, and it builds messages through
pymavlink's process-wide dialect. Numbers are written here in the shortest form that reads
back exactly.

QGroundControl ``.plan`` (https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html):
JSON with ``fileType "Plan"`` and ``mission.items``, each a ``SimpleItem`` with ``command``,
``frame``, ``params`` (params 1-7; ``null`` is NaN), ``autoContinue`` and ``doJumpId``
(numbered from 1); ``mission.plannedHomePosition`` is ``[lat, lon, alt]`` and is not an
item. A DO_JUMP's param1 names its target by ``doJumpId`` (QGC converts it to a sequence
number when uploading); it is converted to the item index here (and back on writing).
``ComplexItem`` entries (survey, corridor and structure scans) are refused with an error
naming their type and index: QGC expands them into simple items only when uploading.
A ``.plan``'s ``geoFence`` (``polygons`` of ``[lat, lon]`` with ``inclusion``, ``circles``
with ``center`` and ``radius``, optional ``breachReturn``) and ``rallyPoints.points``
(``[lat, lon, alt]``) are read as the fence and rally plans QGC uploads (polygons, circles,
return point; ``fence_items``), in ``MissionFile.fence`` / ``rally``; ``save_plan`` writes them.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, replace
from typing import Any, Sequence

from core.fields import is_number

from . import identity
from .fence_items import (CIRCLE_EXCLUSION, CIRCLE_INCLUSION, FENCE_RETURN_POINT, MISSION_TYPE_FENCE,
                          MISSION_TYPE_RALLY, POLYGON_EXCLUSION, POLYGON_INCLUSION, RALLY_POINT,
                          polygons)
from autopilot.mavlink.mission_items import (
    DO_JUMP,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    NAV_WAYPOINT,
    POSITION_COMMANDS,
    MissionItem,
    renumbered,
)

WPL_HEADER = "QGC WPL 110"
#: what ``save_plan`` declares: the vehicle's own identity (MAV_TYPE, MAV_AUTOPILOT)
PLAN_VEHICLE_TYPE = identity.VEHICLE_TYPE
PLAN_FIRMWARE_TYPE = identity.AUTOPILOT


class MissionFileError(ValueError):
    """A mission file that cannot be read (the message names file and line or item)."""


@dataclass(frozen=True, slots=True)
class PlannedHome:
    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


@dataclass(frozen=True, slots=True)
class MissionFile:
    """What a mission file holds: the items (numbered 0..n-1) and the planned home."""

    items: tuple[MissionItem, ...]
    home: PlannedHome | None = None
    #: WPL: whether item 0 of the file was read as home (None for .plan)
    home_is_item0: bool | None = None
    #: .plan ``mission.cruiseSpeed`` [m/s], when present
    cruise_speed_mps: float | None = None
    #: .plan ``geoFence`` and ``rallyPoints`` as fence and rally plans (items numbered 0..n-1)
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()


def load_mission(path: str | os.PathLike) -> MissionFile:
    """``.plan`` files by :func:`load_plan`, anything else by :func:`load_wpl`."""
    return load_plan(path) if str(path).lower().endswith(".plan") else load_wpl(path)


# --- QGC WPL 110 --------------------------------------------------------------------------

def _fmt(v: float) -> str:
    if isinstance(v, int) or (math.isfinite(v) and float(v).is_integer() and abs(v) < 1e15):
        return str(int(v))
    return repr(float(v))


def _looks_like_home(row: MissionItem, later: Sequence[MissionItem]) -> bool:
    return (row.seq == 0 and row.current == 1 and row.frame == FRAME_GLOBAL and row.command in (0, NAV_WAYPOINT)
            and (row.param1, row.param2, row.param3, row.param4) == (0.0, 0.0, 0.0, 0.0)
            and any(it.frame != FRAME_GLOBAL for it in later))


def load_wpl(path: str | os.PathLike, home_is_item0: bool | None = None) -> MissionFile:
    """Read a QGC WPL 110 file (module doc, home handling included)."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{name}: cannot read: {getattr(exc, 'strerror', None) or exc}") from exc
    if not lines or lines[0].strip() != WPL_HEADER:
        got = lines[0].strip() if lines else ""
        raise MissionFileError(f"{name}:1: not a QGC WPL 110 file (first line {got!r}, expected {WPL_HEADER!r})")
    rows: list[tuple[int, MissionItem]] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        where = f"{name}:{lineno}"
        if len(fields) != 12:
            raise MissionFileError(f"{where}: expected 12 fields (seq current frame command p1 p2 p3 p4 "
                                   f"lat lon alt autocontinue), got {len(fields)}")
        ints = [_wpl_int(fields[i], where, label) for i, label in
                ((0, "seq"), (1, "current"), (2, "frame"), (3, "command"), (11, "autocontinue"))]
        nums = [_wpl_float(fields[i], where, label) for i, label in
                ((4, "param1"), (5, "param2"), (6, "param3"), (7, "param4"), (8, "latitude/x"),
                 (9, "longitude/y"), (10, "altitude/z"))]
        expected = len(rows)
        if ints[0] != expected:
            raise MissionFileError(f"{where}: seq {ints[0]}, expected {expected} (items must be numbered "
                                   "0, 1, 2, ... in order)")
        rows.append((lineno, MissionItem(seq=ints[0], current=ints[1], frame=ints[2], command=ints[3],
                                         autocontinue=ints[4], param1=nums[0], param2=nums[1], param3=nums[2],
                                         param4=nums[3], x=nums[4], y=nums[5], z=nums[6])))
    items = [it for _, it in rows]
    if home_is_item0 is None:
        home_is_item0 = bool(items) and _looks_like_home(items[0], items[1:])
    home = None
    if home_is_item0:
        if not items:
            raise MissionFileError(f"{name}: home_is_item0 is set but the file has no items")
        h = items[0]
        home = PlannedHome(h.x, h.y, h.z)
        items = items[1:]
    return MissionFile(renumbered(items), home, bool(home_is_item0))


def _wpl_int(text: str, where: str, label: str) -> int:
    v = _wpl_float(text, where, label)
    if not (math.isfinite(v) and v.is_integer()):
        raise MissionFileError(f"{where}: {label} {text!r} is not an integer")
    return int(v)


def _wpl_float(text: str, where: str, label: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise MissionFileError(f"{where}: {label} {text!r} is not a number") from None


def save_wpl(path: str | os.PathLike, items: Sequence[MissionItem], home: PlannedHome | None = None) -> None:
    """Write ``items`` as QGC WPL 110; with ``home``, as item 0 first (the tools' convention)."""
    rows = []
    if home is not None:
        rows.append((0, 1, FRAME_GLOBAL, NAV_WAYPOINT, 0.0, 0.0, 0.0, 0.0, home.lat_deg, home.lon_deg, home.alt_m, 1))
    for it in renumbered(items):
        rows.append((len(rows), it.current, it.frame, it.command, it.param1, it.param2, it.param3, it.param4,
                     it.x, it.y, it.z, it.autocontinue))
    text = WPL_HEADER + "\n" + "".join("\t".join(_fmt(v) for v in row) + "\n" for row in rows)
    with open(os.fspath(path), "w", encoding="utf-8") as f:
        f.write(text)


# --- QGroundControl .plan -----------------------------------------------------------------

def _plan_num(v: Any, where: str, label: str, *, allow_null: bool = False) -> float:
    if v is None and allow_null:
        return math.nan
    if not is_number(v):
        raise MissionFileError(f"{where}: {label} must be a number, got {v!r}")
    return float(v)


def _plan_int(v: Any, where: str, label: str) -> int:
    num = _plan_num(v, where, label)
    if not num.is_integer():
        raise MissionFileError(f"{where}: {label} must be an integer, got {v!r}")
    return int(num)


def load_plan(path: str | os.PathLike) -> MissionFile:
    """Read a QGroundControl ``.plan`` file (module doc)."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as f:
            doc = json.load(f)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{name}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{name}: cannot read: {getattr(exc, 'strerror', None) or exc}") from exc
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError(f"{name}: not a QGroundControl plan (fileType must be \"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionFileError(f"{name}: mission.items must be a list")
    raw_items = mission["items"]
    parsed: list[tuple[MissionItem, int | None]] = []
    for idx, raw in enumerate(raw_items):
        where = f"{name}: mission.items[{idx}]"
        if not isinstance(raw, dict):
            raise MissionFileError(f"{where}: must be an object")
        kind = raw.get("type")
        if kind == "ComplexItem":
            raise MissionFileError(f"{name}: unsupported item type ComplexItem ({raw.get('complexItemType', '?')}) "
                                   f"at index {idx}")
        if kind != "SimpleItem":
            raise MissionFileError(f"{name}: unsupported item type {kind!r} at index {idx}")
        for key in ("command", "frame", "params"):
            if key not in raw:
                raise MissionFileError(f"{where}: missing {key!r}")
        params = raw["params"]
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{where}: params must be a list of 7 values (param1..param7)")
        p = [_plan_num(v, where, f"params[{i}]", allow_null=True) for i, v in enumerate(params)]
        auto = raw.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise MissionFileError(f"{where}: autoContinue must be true or false, got {auto!r}")
        jump_id = raw.get("doJumpId")
        jump_id = None if jump_id is None else _plan_int(jump_id, where, "doJumpId")
        item = MissionItem(seq=idx, frame=_plan_int(raw["frame"], where, "frame"),
                           command=_plan_int(raw["command"], where, "command"), current=1 if idx == 0 else 0,
                           autocontinue=int(auto), param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                           x=p[4], y=p[5], z=p[6])
        parsed.append((item, jump_id))
    by_jump_id = {jid: i for i, (_, jid) in enumerate(parsed) if jid is not None}
    items = []
    for idx, (item, _) in enumerate(parsed):
        if item.command == DO_JUMP:
            target = item.param1
            if by_jump_id:
                if not (math.isfinite(target) and target.is_integer() and int(target) in by_jump_id):
                    raise MissionFileError(f"{name}: mission.items[{idx}]: DO_JUMP target doJumpId {target!r} "
                                           "is not the doJumpId of any item")
                index = by_jump_id[int(target)]
            else:
                index = target - 1.0   # no doJumpIds: QGC numbers the items from 1
            item = replace(item, param1=float(index))
        items.append(item)
    home = None
    planned = mission.get("plannedHomePosition")
    if planned is not None:
        if not isinstance(planned, list) or len(planned) != 3:
            raise MissionFileError(f"{name}: mission.plannedHomePosition must be [lat, lon, alt]")
        vals = [_plan_num(v, f"{name}: mission.plannedHomePosition", f"[{i}]", allow_null=True)
                for i, v in enumerate(planned)]
        home = PlannedHome(*vals)
    cruise = mission.get("cruiseSpeed")
    cruise = None if cruise is None else _plan_num(cruise, f"{name}: mission", "cruiseSpeed")
    return MissionFile(tuple(items), home, None, cruise, _plan_fence(doc.get("geoFence"), name),
                       _plan_rally(doc.get("rallyPoints"), name))


def _plan_latlon(v: Any, where: str, n: int = 2) -> list[float]:
    if not (isinstance(v, list) and len(v) in (2, n)):
        raise MissionFileError(f"{where}: must be [lat, lon]" + (", alt]" if n == 3 else "]"))
    return [_plan_num(x, where, f"[{i}]") for i, x in enumerate(v)]


def _plan_fence(fence: Any, name: str) -> tuple[MissionItem, ...]:
    if fence is None:
        return ()
    if not isinstance(fence, dict):
        raise MissionFileError(f"{name}: geoFence must be an object")
    items: list[MissionItem] = []

    def add(command: int, p1: float, lat: float, lon: float) -> None:
        items.append(MissionItem(seq=len(items), frame=FRAME_GLOBAL, command=command, param1=p1, x=lat, y=lon,
                                 mission_type=MISSION_TYPE_FENCE))

    for idx, poly in enumerate(fence.get("polygons") or []):
        where = f"{name}: geoFence.polygons[{idx}]"
        if not (isinstance(poly, dict) and isinstance(poly.get("polygon"), list)):
            raise MissionFileError(f"{where}: must be an object with a polygon list")
        cmd = POLYGON_INCLUSION if poly.get("inclusion", True) else POLYGON_EXCLUSION
        verts = [_plan_latlon(v, f"{where}.polygon[{i}]") for i, v in enumerate(poly["polygon"])]
        for lat, lon in verts:
            add(cmd, float(len(verts)), lat, lon)
    for idx, circ in enumerate(fence.get("circles") or []):
        where = f"{name}: geoFence.circles[{idx}]"
        c = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(c, dict):
            raise MissionFileError(f"{where}: must be an object with a circle")
        lat, lon = _plan_latlon(c.get("center"), f"{where}.circle.center")
        cmd = CIRCLE_INCLUSION if circ.get("inclusion", True) else CIRCLE_EXCLUSION
        add(cmd, _plan_num(c.get("radius"), where, "circle.radius"), lat, lon)
    ret = fence.get("breachReturn")
    if ret is not None:
        lat, lon = _plan_latlon(ret, f"{name}: geoFence.breachReturn", 3)[:2]
        add(FENCE_RETURN_POINT, 0.0, lat, lon)
    return tuple(items)


def _plan_rally(rally: Any, name: str) -> tuple[MissionItem, ...]:
    if rally is None:
        return ()
    if not (isinstance(rally, dict) and isinstance(rally.get("points", []), list)):
        raise MissionFileError(f"{name}: rallyPoints.points must be a list")
    out = []
    for idx, p in enumerate(rally.get("points", [])):
        v = _plan_latlon(p, f"{name}: rallyPoints.points[{idx}]", 3) + [0.0]
        out.append(MissionItem(seq=idx, frame=FRAME_GLOBAL_RELATIVE_ALT, command=RALLY_POINT, x=v[0], y=v[1], z=v[2],
                               mission_type=MISSION_TYPE_RALLY))
    return tuple(out)


def _plan_geofence_doc(fence: Sequence[MissionItem]) -> dict[str, Any]:
    out: dict[str, Any] = {"circles": [], "polygons": [], "version": 2}
    for first, n in polygons(fence):
        out["polygons"].append({"inclusion": fence[first].command == POLYGON_INCLUSION, "version": 1,
                                "polygon": [[_json_num(v.x), _json_num(v.y)] for v in fence[first:first + n]]})
    for it in fence:
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            out["circles"].append({"circle": {"center": [_json_num(it.x), _json_num(it.y)],
                                              "radius": _json_num(it.param1)},
                                   "inclusion": it.command == CIRCLE_INCLUSION, "version": 1})
        elif it.command == FENCE_RETURN_POINT:
            out["breachReturn"] = [_json_num(it.x), _json_num(it.y), _json_num(it.z)]
    return out


def _json_num(v: float) -> float | int | None:
    if not math.isfinite(v):
        return None
    return int(v) if float(v).is_integer() and abs(v) < 1e15 else float(v)


def save_plan(path: str | os.PathLike, items: Sequence[MissionItem], home: PlannedHome | None = None, *,
              cruise_speed_mps: float | None = None, fence: Sequence[MissionItem] = (),
              rally: Sequence[MissionItem] = ()) -> None:
    """Write ``items`` as a QGroundControl ``.plan`` (``doJumpId`` = index + 1; a DO_JUMP's
    param1 written as its target's doJumpId). ``plannedHomePosition`` is required by QGC:
    without ``home`` the first positional item's position is written (QGC does the same
    when it has no vehicle)."""
    items = renumbered(items)
    out = []
    for it in items:
        p = list(it.params)
        if it.command == DO_JUMP and math.isfinite(p[0]):
            p[0] = p[0] + 1.0
        out.append({"autoContinue": bool(it.autocontinue), "command": it.command, "doJumpId": it.seq + 1,
                    "frame": it.frame, "params": [_json_num(v) for v in p], "type": "SimpleItem"})
    if home is None:
        first = next((it for it in items if it.command in POSITION_COMMANDS), None)
        home = PlannedHome(first.x, first.y, 0.0) if first is not None else PlannedHome(0.0, 0.0, 0.0)
    mission: dict[str, Any] = {"firmwareType": PLAN_FIRMWARE_TYPE, "items": out,
                               "plannedHomePosition": [_json_num(home.lat_deg), _json_num(home.lon_deg),
                                                       _json_num(home.alt_m)],
                               "vehicleType": PLAN_VEHICLE_TYPE, "version": 2}
    if cruise_speed_mps is not None:
        mission["cruiseSpeed"] = cruise_speed_mps
        mission["hoverSpeed"] = cruise_speed_mps
    doc = {"fileType": "Plan", "geoFence": _plan_geofence_doc(tuple(fence)),
           "groundStation": "usv-asmc", "mission": mission,
           "rallyPoints": {"points": [[_json_num(p.x), _json_num(p.y), _json_num(p.z)] for p in rally],
                           "version": 2}, "version": 1}
    with open(os.fspath(path), "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=4, allow_nan=False)
        f.write("\n")
