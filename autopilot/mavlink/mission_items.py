"""Mission items: one normalised form, and the checks a mission passes before it is flown.

``MissionItem`` is the autopilot's form of a MAVLink mission item (``MISSION_ITEM_INT``,
legacy ``MISSION_ITEM``, a QGC WPL line or a ``.plan`` SimpleItem). Units are those of the
MAVLink command; positions are kept in **degrees** (float): the degE7 integers of
``MISSION_ITEM_INT`` exist only at the MAVLink edge (:meth:`MissionItem.from_message`,
:func:`int_xy`).

``x``, ``y``, ``z`` are MAVLink's param5, param6, param7. For the global frames they are
latitude [deg], longitude [deg] and altitude [m]; for ``MAV_FRAME_MISSION`` (DO items) they
are the command's free parameters 5-7, as sent.

Supported commands (a surface vessel's subset of MAV_CMD):

===========================  ===  ==================================================
NAV_WAYPOINT                  16  p1 hold time s (>= 0), p2 acceptance radius m (>= 0)
NAV_LOITER_UNLIM              17  p3 radius m (sign: + clockwise, - anticlockwise; 0 = default)
NAV_LOITER_TURNS              18  p1 turns (>= 0), p3 radius as above
NAV_LOITER_TIME               19  p1 time s (>= 0), p3 radius as above
NAV_RETURN_TO_LAUNCH          20  no parameters; ends the mission at home
DO_JUMP                      177  p1 target seq (integer, in range, not itself), p2 repeat
                                  count (integer, 0..max_jump_repeat; -1 "forever" is refused)
DO_CHANGE_SPEED              178  p1 speed type 0 (air) or 1 (ground): both mean speed through
                                  the water here; p2 speed m/s in (0, max_speed_mps], or -1 (no
                                  change) or -2 (back to the default); p4 must be 0 (absolute)
===========================  ===  ==================================================

Frames: the positional NAV items accept MAV_FRAME_GLOBAL (0), GLOBAL_RELATIVE_ALT (3),
GLOBAL_INT (5) and GLOBAL_RELATIVE_ALT_INT (6); items without a position (RTL, DO items)
accept those and MAV_FRAME_MISSION (2). The altitude of a surface vessel's items is not
used.

Every refusal carries its specific ``MAV_MISSION_RESULT`` (see :func:`validate_item`), and
a message naming the item.

``DO_JUMP`` semantics (as ArduPilot and PX4 execute them): each jump item has its own
counter, set to zero when the mission starts and never reset; when the jump is reached and
its counter is below the repeat count, the counter is incremented and execution continues
at the target, otherwise at the next item. A loop body with ``repeat = N`` therefore runs
``N + 1`` times, and an inner loop repeats only on the first pass of an outer loop.
:func:`execution_order` expands a mission this way, bounded by ``max_steps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable, Sequence

from autopilot.mavlink.enums import MavMissionResult, mavlink


R = MavMissionResult

#: MAV_CMD values of the supported mission items
NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TURNS = mavlink.MAV_CMD_NAV_LOITER_TURNS
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
DO_JUMP = mavlink.MAV_CMD_DO_JUMP
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED

COMMAND_NAMES = {cmd: mavlink.enums["MAV_CMD"][cmd].name.removeprefix("MAV_CMD_")
                 for cmd in (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME,
                             NAV_RETURN_TO_LAUNCH, DO_JUMP, DO_CHANGE_SPEED)}
SUPPORTED_COMMANDS = frozenset(COMMAND_NAMES)
#: NAV items with a position in x / y
POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME})
LOITER_COMMANDS = frozenset({NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME})

#: MAV_FRAME values
FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
FRAME_MISSION = mavlink.MAV_FRAME_MISSION
FRAME_GLOBAL_RELATIVE_ALT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
FRAME_GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT
FRAME_GLOBAL_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
#: frames whose x / y are latitude / longitude (degE7 in MISSION_ITEM_INT), terrain frames included
GLOBAL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT,
                           mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
POSITION_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT})
NON_POSITION_FRAMES = POSITION_FRAMES | {FRAME_MISSION}

MISSION_TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION

INT32_MAX = 2**31 - 1
INT32_MIN = -(2**31)

#: defaults of the limits (each is an argument of the functions below)
DEFAULT_MAX_ITEMS = 1000
DEFAULT_MAX_SPEED_MPS = 20.0
DEFAULT_MAX_JUMP_REPEAT = 1000
DEFAULT_MAX_STEPS = 10_000


def command_name(command: int) -> str:
    return COMMAND_NAMES.get(command, f"MAV_CMD {command}")


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item, normalised (see the module doc for units)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        return self.x

    @property
    def lon_deg(self) -> float:
        return self.y

    @property
    def alt_m(self) -> float:
        return self.z

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        """``(param1, ..., param4, x, y, z)``: MAVLink's params 1-7."""
        return (self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z)

    def with_seq(self, seq: int) -> "MissionItem":
        return replace(self, seq=seq)

    @classmethod
    def from_message(cls, msg: Any) -> "MissionItem":
        """From a pymavlink ``MISSION_ITEM_INT`` (x / y degE7 in the global frames) or legacy
        ``MISSION_ITEM`` (x / y float degrees). ``MISSION_ITEM_INT`` in a non-INT global frame
        (0, 3) is read as degE7 too: that is what ground stations send (the standard says
        "as-is" there, which would make the value unusable)."""
        frame = int(msg.frame)
        if msg.get_type() == "MISSION_ITEM_INT" and frame in GLOBAL_FRAMES:
            x, y = int(msg.x) / 1e7, int(msg.y) / 1e7
        elif msg.get_type() == "MISSION_ITEM_INT":
            x, y = _from_int32(msg.x), _from_int32(msg.y)
        else:
            x, y = float(msg.x), float(msg.y)
        return cls(seq=int(msg.seq), frame=frame, command=int(msg.command), current=int(msg.current),
                   autocontinue=int(msg.autocontinue), param1=float(msg.param1), param2=float(msg.param2),
                   param3=float(msg.param3), param4=float(msg.param4), x=x, y=y, z=float(msg.z),
                   mission_type=int(getattr(msg, "mission_type", 0) or 0))


def _from_int32(v: int) -> float:
    return math.nan if int(v) == INT32_MAX else float(v)


def _to_int32(v: float) -> int:
    if not math.isfinite(v):
        return INT32_MAX
    return max(INT32_MIN, min(INT32_MAX, int(round(v))))


def int_xy(item: MissionItem) -> tuple[int, int]:
    """``(x, y)`` as ``MISSION_ITEM_INT`` carries them: degE7 in the global frames, the
    parameter rounded to an integer otherwise (NaN -> INT32_MAX, MAVLink's "unset")."""
    if item.frame in GLOBAL_FRAMES:
        return _to_int32(item.x * 1e7), _to_int32(item.y * 1e7)
    return _to_int32(item.x), _to_int32(item.y)


# --- validation ---------------------------------------------------------------------------

Verdict = tuple[bool, int, str]
_OK: Verdict = (True, R.MAV_MISSION_ACCEPTED, "accepted")


def _bad(code: R, item: MissionItem, text: str) -> Verdict:
    return (False, int(code), f"item {item.seq} ({command_name(item.command)}): {text}")


def _is_integer(v: float) -> bool:
    return math.isfinite(v) and float(v).is_integer()


def validate_item(item: MissionItem, count: int, *, max_speed_mps: float = DEFAULT_MAX_SPEED_MPS,
                  max_jump_repeat: int = DEFAULT_MAX_JUMP_REPEAT) -> Verdict:
    """Check one item of a mission of ``count`` items: ``(ok, MAV_MISSION_RESULT, message)``.

    Checked in this order: mission type (MAV_MISSION_UNSUPPORTED), sequence number
    (INVALID_SEQUENCE), command (UNSUPPORTED), frame (UNSUPPORTED_FRAME), parameters
    (INVALID_PARAM1..4, INVALID_PARAM5_X / PARAM6_Y for latitude / longitude NaN, infinite
    or beyond +-90 / +-180, INVALID_PARAM7 for an infinite altitude; a NaN altitude means
    "unchanged" and is accepted).
    """
    if item.mission_type != MISSION_TYPE_MISSION:
        return _bad(R.MAV_MISSION_UNSUPPORTED, item, f"mission_type {item.mission_type} is not supported "
                                                     "(only MAV_MISSION_TYPE_MISSION 0)")
    if not 0 <= item.seq < count:
        return _bad(R.MAV_MISSION_INVALID_SEQUENCE, item, f"seq {item.seq} outside 0..{count - 1}")
    cmd = item.command
    if cmd not in SUPPORTED_COMMANDS:
        return _bad(R.MAV_MISSION_UNSUPPORTED, item, "command not supported (supported: "
                    + ", ".join(f"{n} {c}" for c, n in sorted(COMMAND_NAMES.items())) + ")")
    frames = POSITION_FRAMES if cmd in POSITION_COMMANDS else NON_POSITION_FRAMES
    if item.frame not in frames:
        return _bad(R.MAV_MISSION_UNSUPPORTED_FRAME, item, f"frame {item.frame} not supported for this "
                    f"command (accepted: {', '.join(map(str, sorted(frames)))})")
    p1, p2, p3, p4 = item.param1, item.param2, item.param3, item.param4
    if cmd in POSITION_COMMANDS:
        if not (math.isfinite(item.x) and abs(item.x) <= 90.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM5_X, item, f"latitude {item.x!r} deg is not in [-90, 90]")
        if not (math.isfinite(item.y) and abs(item.y) <= 180.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM6_Y, item, f"longitude {item.y!r} deg is not in [-180, 180]")
        if math.isinf(item.z):
            return _bad(R.MAV_MISSION_INVALID_PARAM7, item, f"altitude {item.z!r} is not finite")
        if math.isinf(p4):
            return _bad(R.MAV_MISSION_INVALID_PARAM4, item, f"param4 {p4!r} must be finite or NaN")
    if cmd == NAV_WAYPOINT:
        if not (math.isfinite(p1) and p1 >= 0.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"hold time {p1!r} s must be >= 0")
        if not (math.isfinite(p2) and p2 >= 0.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM2, item, f"acceptance radius {p2!r} m must be >= 0")
        if not math.isfinite(p3):
            return _bad(R.MAV_MISSION_INVALID_PARAM3, item, f"pass radius {p3!r} must be finite")
    elif cmd in LOITER_COMMANDS:
        if cmd == NAV_LOITER_TURNS and not (math.isfinite(p1) and p1 >= 0.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"turns {p1!r} must be >= 0")
        if cmd == NAV_LOITER_TIME and not (math.isfinite(p1) and p1 >= 0.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"loiter time {p1!r} s must be >= 0")
        if not math.isfinite(p3):
            return _bad(R.MAV_MISSION_INVALID_PARAM3, item, f"radius {p3!r} m must be finite")
    elif cmd == DO_JUMP:
        if not (_is_integer(p1) and 0 <= p1 < count):
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"jump target {p1!r} is not a seq in 0..{count - 1}")
        if int(p1) == item.seq:
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, "jump target is the jump itself")
        if not (_is_integer(p2) and 0 <= p2 <= max_jump_repeat):
            return _bad(R.MAV_MISSION_INVALID_PARAM2, item, f"repeat count {p2!r} must be an integer in "
                        f"0..{max_jump_repeat} (-1, forever, is not supported)")
    elif cmd == DO_CHANGE_SPEED:
        if p1 not in (0.0, 1.0):
            return _bad(R.MAV_MISSION_INVALID_PARAM1, item, f"speed type {p1!r} must be 0 (air) or 1 (ground)")
        if not (p2 in (-1.0, -2.0) or (math.isfinite(p2) and 0.0 < p2 <= max_speed_mps)):
            return _bad(R.MAV_MISSION_INVALID_PARAM2, item, f"speed {p2!r} m/s must be in (0, {max_speed_mps}] "
                        "(or -1 no change, -2 default)")
        if not (p4 == 0.0 or math.isnan(p4)):
            return _bad(R.MAV_MISSION_INVALID_PARAM4, item, f"param4 {p4!r}: only absolute speeds (0) are supported")
    return _OK


def validate_mission(items: Sequence[MissionItem], *, max_items: int = DEFAULT_MAX_ITEMS,
                     max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, max_jump_repeat: int = DEFAULT_MAX_JUMP_REPEAT,
                     max_steps: int = DEFAULT_MAX_STEPS) -> Verdict:
    """``(ok, MAV_MISSION_RESULT code, message)`` for a whole mission.

    MAV_MISSION_NO_SPACE when there are more than ``max_items`` items; then each item by
    :func:`validate_item` (the first failure is reported; items must be numbered 0..n-1 in
    order); finally the DO_JUMP expansion must stay within ``max_steps`` executed items
    (else MAV_MISSION_INVALID_PARAM2 naming the jump). An empty mission is valid (it clears).
    """
    n = len(items)
    if n > max_items:
        return (False, int(R.MAV_MISSION_NO_SPACE), f"{n} items exceed the maximum of {max_items}")
    for i, item in enumerate(items):
        if item.seq != i:
            return (False, int(R.MAV_MISSION_INVALID_SEQUENCE), f"item at position {i} has seq {item.seq}")
        verdict = validate_item(item, n, max_speed_mps=max_speed_mps, max_jump_repeat=max_jump_repeat)
        if not verdict[0]:
            return verdict
    try:
        execution_order(items, max_steps=max_steps)
    except JumpExpansionError as exc:
        return _bad(R.MAV_MISSION_INVALID_PARAM2, items[exc.jump_seq], str(exc))
    return _OK


class JumpExpansionError(ValueError):
    """The DO_JUMP expansion exceeds its bound; ``jump_seq`` is the jump that was last taken."""

    def __init__(self, message: str, jump_seq: int) -> None:
        super().__init__(message)
        self.jump_seq = jump_seq


def execution_order(items: Sequence[MissionItem], *, max_steps: int = DEFAULT_MAX_STEPS,
                    start_seq: int = 0) -> list[int]:
    """Indices of ``items`` in the order they execute from item ``start_seq`` (MISSION_SET_CURRENT,
    MISSION_START), DO_JUMPs expanded (module doc).

    Execution ends after the last item, at NAV_RETURN_TO_LAUNCH (the vehicle stays home) or
    at NAV_LOITER_UNLIM (it never ends). Jump items appear in the order each time they are
    reached. Raises :class:`JumpExpansionError` beyond ``max_steps`` entries.
    """
    order: list[int] = []
    counters: dict[int, int] = {}
    last_jump = -1
    i = start_seq
    n = len(items)
    while 0 <= i < n:
        if len(order) >= max_steps:
            raise JumpExpansionError(f"DO_JUMP expansion exceeds {max_steps} executed items", last_jump)
        item = items[i]
        order.append(i)
        if item.command == DO_JUMP:
            taken = counters.get(i, 0)
            if taken < int(item.param2):
                counters[i] = taken + 1
                last_jump = i
                i = int(item.param1)
                continue
        elif item.command in (NAV_RETURN_TO_LAUNCH, NAV_LOITER_UNLIM):
            break
        i += 1
    return order


def renumbered(items: Iterable[MissionItem]) -> tuple[MissionItem, ...]:
    """The items with ``seq`` set to their position."""
    return tuple(it if it.seq == i else it.with_seq(i) for i, it in enumerate(items))
