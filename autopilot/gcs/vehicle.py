"""The vehicle's mode, arming and command state machine, as a pure core.

``VehicleModes`` is fed the MAVLink messages a ground station sends, the time and a
``VehicleContext`` (what the checks need: is navigation fresh, is there a valid mission,
are the ESCs reporting, where is the boat), and returns the messages to send back, built
with the pymavlink encoder it is given; it owns no socket and reads no clock::

    vm = VehicleModes(link_mav, home=home)               # a pymavlink MAVLink object
    ctx = VehicleContext(nav_fresh=..., mission_valid=..., escs_reporting=..., x_m=..., y_m=...)
    reply = vm.handle(msg, now_s, ctx)                   # every received message
    for out in reply:
        conn.mav.send(out)
    if reply.deferred is not None:                       # not this module's command
        result = telemetry_or_mission.handle_command(reply.deferred)
        conn.mav.send(vm.command_ack(reply.deferred, result))
    for out in vm.poll(now_s, ctx):                      # every step: failsafes
        conn.mav.send(out)
    for ev in vm.drain_events():                         # log (Rerun); STATUSTEXT if not ev.announced
        ...
    surge, yaw = vm.manual_demand(now_s)                 # MANUAL inputs, each in [-1, 1]

Modes (``MODES``) carry ArduPilot Rover's custom mode numbers so existing ground stations
name them (``telemetry.ROVER_MODES``): MANUAL 0, HOLD 4, AUTO 10, RTL 11, GUIDED 15. Other
Rover modes (ACRO, STEERING, LOITER, ...) and unknown numbers are refused.

What each mode means to the caller (this module only keeps the state):

* MANUAL: ``manual_demand(now_s)``: surge and yaw demands in [-1, 1]; (0, 0) when no
  fresh input.
* HOLD: station-keep at ``hold_xy``, the position given in the context when HOLD was
  entered (refreshed on arming in HOLD). ``None`` when that position was not known (only
  possible for a failsafe HOLD, which skips the checks). Note: ArduPilot Rover's HOLD
  stops the motors and lets a boat drift; ours holds position (Rover's LOITER).
* AUTO: run the mission; ``take_mission_start()`` returns the item to (re)start from after
  a MAV_CMD_MISSION_START, else the mission resumes from its current item.
* GUIDED: go to ``guided_target`` (NED x, y); on entry it is the current position (a boat
  keeps station until a target arrives, as ArduPilot Rover's GUIDED does for boats);
  ``guided_seq`` counts accepted targets.
* RTL: go to ``rtl_xy`` (home, the NED origin, by default).

Commands (COMMAND_LONG and COMMAND_INT alike; every one addressed to us gets a COMMAND_ACK
addressed to its sender, except the deferred ones, whose handler acks with
``command_ack``):

=====================================  ====  ==============================================
MAV_CMD_COMPONENT_ARM_DISARM            400  p1 1 arm / 0 disarm (else DENIED); p2 21196
                                             forces arming past the pre-arm checks. Disarm
                                             is always accepted.
MAV_CMD_DO_SET_MODE                     176  p1 base mode (must carry CUSTOM_MODE_ENABLED,
                                             bit 0; its other bits, e.g. SAFETY_ARMED, are
                                             ignored: a mode change never arms), p2 custom
                                             mode (Rover number)
MAV_CMD_NAV_RETURN_TO_LAUNCH             20  mode RTL
MAV_CMD_MISSION_START                   300  mode AUTO and ``take_mission_start()`` ->
                                             p1 (first item, integer >= 0, < mission_count
                                             when the context gives it); p2 (last item) is
                                             not supported and ignored
MAV_CMD_DO_CHANGE_SPEED                 178  in AUTO, GUIDED, RTL: p1 speed type 0 or 1 (both
                                             speed through the water), p2 m/s in
                                             (0, max_speed_mps], -1 no change, -2 default;
                                             p4 0 (absolute). ``speed_mps`` (None = default)
                                             and ``speed_changes`` tell the caller.
MAV_CMD_SET_MESSAGE_INTERVAL            511  deferred (telemetry streams)
MAV_CMD_REQUEST_MESSAGE                 512  deferred
MAV_CMD_GET_HOME_POSITION               410  deferred
MAV_CMD_DO_SET_MISSION_CURRENT          224  deferred (the mission service knows the seq;
                                             the spec wants FAILED when it is out of range)
anything else                                MAV_RESULT_UNSUPPORTED
=====================================  ====  ==============================================

The SET_MODE message (deprecated, still sent by some tools) is handled like DO_SET_MODE
and answered, as ArduPilot does, with a COMMAND_ACK whose ``command`` is SET_MODE's
message id (11).

Results (MAV_RESULT, mavlink.io): the spec separates a refusal that waiting cures
(TEMPORARILY_REJECTED, its example "can't arm because have not got GPS lock") from one
that needs the operator to fix something (FAILED, "arm when sensors are not calibrated")
and from a bad parameter (DENIED: "retrying the same command will not work"). So:

* navigation not fresh, ESCs not reporting (pre-arm; a mode that needs navigation):
  TEMPORARILY_REJECTED -- both clear by themselves when the source comes up;
* no valid mission (AUTO, MISSION_START, arming in AUTO), DO_CHANGE_SPEED in a mode
  without a speed: FAILED -- the operator must upload a mission / change mode;
* an unknown or unsupported mode, a base mode without the custom-mode flag, bad
  parameters: DENIED;
* a command this vehicle does not know: UNSUPPORTED.

Several pre-arm failures each get their own "PreArm: <reason>" STATUSTEXT (as ArduPilot
reports them); the ACK is FAILED if any of them is a FAILED kind, else TEMPORARILY_REJECTED.
Every refusal says why in a STATUSTEXT of severity WARNING. Mode prerequisites: AUTO needs a
valid mission and navigation; GUIDED, HOLD and RTL need navigation; MANUAL needs nothing.
Changing to the mode already in force is ACCEPTED and changes nothing. A mode change ends a
DO_CHANGE_SPEED (the spec: the value "persists until it is overridden or there is a mode
change"); ``speed_mps`` returns to None.

Manual inputs: MANUAL_CONTROL ``x`` is surge and ``r`` yaw (configurable: ArduPilot Rover
uses ``z`` and ``y``), each /1000 clipped to [-1, 1]; INT16_MAX marks an axis invalid (not
updated). ``r`` positive is yaw to the right (clockwise seen from above, positive NED yaw
rate), as QGroundControl, ArduPilot and PX4 use it (mavlink/mavlink#2398 corrected the
description, which said the opposite). RC_CHANNELS_OVERRIDE channel 1 is steering and 3
throttle (ArduPilot's RCMAP defaults, configurable), ``(us - 1500) / 500`` clipped: 2000 us
is full ahead / full right, 1000 us full astern / full left. A channel value of 0 releases
the channel (its demand is 0 at once); 65535 means "ignore this field" (the spec): the
channel keeps its previous value and age. Each axis times out on its own
``manual_timeout_s`` (1 s) after its last update; a timed-out axis demands 0. When the
last fresh axis times out in MANUAL while armed, a failsafe event and STATUSTEXT say so
(once per loss). Inputs are kept in every mode (so a switch to MANUAL with the sticks live
is bumpless); only the caller decides to use them in MANUAL.

GUIDED targets: accepted only in GUIDED (as ArduPilot: elsewhere they are ignored, with a
STATUSTEXT once per reason until a target is accepted or the mode changes). The position
is used only when neither its x nor its y ignore bit (POSITION_TARGET_TYPEMASK bits 0, 1;
latitude/longitude for GLOBAL_INT) is set; the altitude/z bit does not matter to a boat,
and velocity, acceleration and yaw parts are not supported (a message with only those
changes nothing). A boat needs both coordinates, so a message ignoring only one of them is
treated as carrying no position. Frames: LOCAL_NED (1) and the deprecated BODY_NED (8,
"same as LOCAL_NED for positions") are absolute; LOCAL_OFFSET_NED (7) is an offset from the
current position; BODY_OFFSET_NED (9) and BODY_FRD (12) an offset in the boat's
forward/right axes (needs ``psi_rad`` in the context). SET_POSITION_TARGET_GLOBAL_INT
(frames 0, 3, 5, 6, 10, 11: the altitude reference does not matter) goes through
``ned_from_geodetic(lat, lon, home.h0_m, home)``; without a ``home`` it is ignored.

Ground-station link: the time of the last HEARTBEAT of type MAV_TYPE_GCS is kept per system
id; the link is lost when no GCS has been heard for ``gcs_timeout_s`` (5 s, ArduPilot's
FS_GCS_TIMEOUT) after at least one was heard. ``poll`` applies ``gcs_action`` once per
loss: "RTL" (default, ArduPilot Rover's FS_ACTION) or "HOLD" changes mode past the checks
(a failsafe must not be refused), unless already in HOLD or RTL (then the boat stays, as
ArduPilot does not trigger the failsafe there); "continue" keeps the mode. Disarmed, a loss
is only reported. The next GCS heartbeat ends the loss (reported; the mode is not restored).

Addressing: a command or setpoint is ours when its target system is ours or 0 and its
target component (where the message has one) is ours or 0 (MAV_COMP_ID_ALL); anything else
gets no answer.

Signing is the link's job (``MavlinkLink``); ``requires_signature(msg)`` classifies the
messages that change state, which the caller refuses unsigned when signing is on.
HEARTBEAT is not among them, but note that an unsigned, spoofed GCS heartbeat would hide a
link loss: with signing on, feed only signed heartbeats to ``handle``.

STATUSTEXT: up to 50 characters in one message (``id`` 0); a longer text is split into
50-character chunks with a common non-zero ``id`` and ``chunk_seq`` 0, 1, ... (MAVLink 2);
a text whose length is a multiple of 50 gets an empty final chunk, since a receiver
(MAVProxy) recognises the last chunk by a NUL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Callable, Iterable

from core import geodesy
from core.geodesy import Home

from .mission_items import DEFAULT_MAX_SPEED_MPS, GLOBAL_FRAMES
from .telemetry import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ROVER_MODES


class MavResult(IntEnum):
    """MAV_RESULT values this module answers with."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Severity(IntEnum):
    """MAV_SEVERITY (RFC 5424)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


#: The modes this vehicle has, with ArduPilot Rover's custom mode numbers.
MODES = {name: ROVER_MODES[name] for name in ("MANUAL", "HOLD", "AUTO", "RTL", "GUIDED")}
MODE_NAMES = {num: name for name, num in MODES.items()}
_ROVER_NAMES = {num: name for name, num in ROVER_MODES.items()}
#: Modes that need fresh navigation.
NAV_MODES = frozenset({"AUTO", "GUIDED", "HOLD", "RTL"})
#: Modes in which a DO_CHANGE_SPEED means something.
SPEED_MODES = frozenset({"AUTO", "GUIDED", "RTL"})
GCS_ACTIONS = ("continue", "HOLD", "RTL")
ARMING_CHECKS = frozenset({"nav", "escs", "mission"})

MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_MISSION_START = 300
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
#: COMMAND_ACK.command used to answer the SET_MODE *message* (its message id, as ArduPilot).
SET_MODE_MSG_ID = 11
#: ARM_DISARM param2 that forces arming (skips the pre-arm checks) or disarming.
FORCE_MAGIC = 21196
#: Commands handed to the caller (``Reply.deferred``) instead of being answered here.
DEFERRED_COMMANDS = frozenset({MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE,
                               MAV_CMD_GET_HOME_POSITION, MAV_CMD_DO_SET_MISSION_CURRENT})

MAV_TYPE_GCS = 6
INT16_MAX = 32767
RC_RELEASE = 0
RC_IGNORE = 65535
TYPEMASK_X_IGNORE = 1
TYPEMASK_Y_IGNORE = 2
LOCAL_ABSOLUTE_FRAMES = frozenset({1, 8})       # LOCAL_NED, BODY_NED (positions as LOCAL_NED)
LOCAL_OFFSET_FRAMES = frozenset({7})            # LOCAL_OFFSET_NED
BODY_OFFSET_FRAMES = frozenset({9, 12})         # BODY_OFFSET_NED, BODY_FRD

STATUSTEXT_LEN = 50
STATUSTEXT_MAX_CHUNKS = 256

#: Messages that change the vehicle's state: refuse them unsigned when signing is on.
SIGNED_MESSAGES = frozenset({
    "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE",
    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "PARAM_SET",
    "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT",
    "SETUP_SIGNING",
})


def requires_signature(msg: Any) -> bool:
    """True for a message (or a message type name) that changes the vehicle's state
    (``SIGNED_MESSAGES``); the caller refuses those unsigned when signing is on."""
    name = msg if isinstance(msg, str) else msg.get_type()
    return name in SIGNED_MESSAGES


def statustext_chunks(text: str) -> list[bytes]:
    """``text`` as STATUSTEXT payloads: one of <= 50 bytes, or 50-byte chunks ending with a
    shorter (possibly empty) one, at most 256 (longer texts are cut). Non-ASCII -> '?'."""
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_LEN:
        return [data]
    data = data[:STATUSTEXT_LEN * (STATUSTEXT_MAX_CHUNKS - 1)]
    chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
    if len(chunks[-1]) == STATUSTEXT_LEN:
        chunks.append(b"")
    return chunks


@dataclass(frozen=True, slots=True)
class VehicleContext:
    """What the checks need, from the autopilot process at the time of the message. The
    defaults fail closed (no navigation, no mission, no ESCs, position unknown)."""

    nav_fresh: bool = False
    mission_valid: bool = False
    escs_reporting: bool = False
    x_m: float = math.nan
    y_m: float = math.nan
    psi_rad: float = math.nan
    #: items in the active mission, when known (checks MISSION_START's first item)
    mission_count: int | None = None

    @property
    def position(self) -> tuple[float, float] | None:
        if math.isfinite(self.x_m) and math.isfinite(self.y_m):
            return (float(self.x_m), float(self.y_m))
        return None


@dataclass(frozen=True, slots=True)
class Event:
    """Something the operator should see in the log: a mode change, arming, a refusal,
    a failsafe. ``announced``: already sent as a STATUSTEXT by this module."""

    t_s: float
    text: str
    severity: Severity
    announced: bool = False


@dataclass(frozen=True, slots=True)
class Deferred:
    """A command this module does not execute (``DEFERRED_COMMANDS``); the caller executes
    it and answers with ``VehicleModes.command_ack(deferred, result)``. ``params`` are
    param1..param7 (for COMMAND_INT: param1..4, x, y, z); ``frame`` is None for
    COMMAND_LONG."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    sender: tuple[int, int]
    frame: int | None
    msg: Any


class Reply(list):
    """The messages to send (a list), plus ``handled`` (the message was for this module
    and addressed to us) and ``deferred`` (a command for the caller to execute and ack)."""

    def __init__(self, items: Iterable[Any] = (), *, handled: bool = False, deferred: Deferred | None = None):
        super().__init__(items)
        self.handled = handled
        self.deferred = deferred


@dataclass
class _Axis:
    value: float | None = None
    t_s: float = -math.inf


class VehicleModes:
    """The vehicle's mode / arming / command state (module doc). Not thread-safe.

    ``mav`` is a pymavlink ``MAVLink`` object; only its ``*_encode`` methods are used. Our
    own ids default to ``mav.srcSystem`` / ``mav.srcComponent``. ``home`` (with
    ``ned_from_geodetic``) converts SET_POSITION_TARGET_GLOBAL_INT targets; ``rtl_xy`` is
    where RTL goes (default home, the NED origin).
    """

    def __init__(self, mav: Any, *, system_id: int | None = None, component_id: int | None = None,
                 home: Home | None = None,
                 ned_from_geodetic: Callable[[float, float, float, Home], tuple[float, float, float]]
                 = geodesy.ned_from_geodetic,
                 rtl_xy: tuple[float, float] = (0.0, 0.0), initial_mode: str = "HOLD",
                 gcs_timeout_s: float = 5.0, gcs_action: str = "RTL", manual_timeout_s: float = 1.0,
                 max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, arming_checks: Iterable[str] = ARMING_CHECKS,
                 deferred_commands: Iterable[int] = DEFERRED_COMMANDS,
                 manual_axes: tuple[str, str] = ("x", "r"), rc_channels: tuple[int, int] = (3, 1)) -> None:
        if initial_mode not in MODES:
            raise ValueError(f"initial_mode must be one of {sorted(MODES)}, got {initial_mode!r}")
        if gcs_action not in GCS_ACTIONS:
            raise ValueError(f"gcs_action must be one of {GCS_ACTIONS}, got {gcs_action!r}")
        for name, val in (("gcs_timeout_s", gcs_timeout_s), ("manual_timeout_s", manual_timeout_s),
                          ("max_speed_mps", max_speed_mps)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {val!r}")
        checks = frozenset(arming_checks)
        if not checks <= ARMING_CHECKS:
            raise ValueError(f"unknown arming checks {sorted(checks - ARMING_CHECKS)}; known: {sorted(ARMING_CHECKS)}")
        if len(manual_axes) != 2 or not set(manual_axes) <= {"x", "y", "z", "r"}:
            raise ValueError(f"manual_axes must be two of x, y, z, r (surge, yaw), got {manual_axes!r}")
        if len(rc_channels) != 2 or not all(isinstance(c, int) and 1 <= c <= 18 for c in rc_channels):
            raise ValueError(f"rc_channels must be two channel numbers 1..18 (throttle, steering), got {rc_channels!r}")
        if not all(math.isfinite(v) for v in rtl_xy) or len(rtl_xy) != 2:
            raise ValueError(f"rtl_xy must be two finite numbers, got {rtl_xy!r}")
        self._mav = mav
        self.system_id = int(mav.srcSystem if system_id is None else system_id)
        self.component_id = int(mav.srcComponent if component_id is None else component_id)
        self.home = home
        self._ned_from_geodetic = ned_from_geodetic
        self.rtl_xy = (float(rtl_xy[0]), float(rtl_xy[1]))
        self.gcs_timeout_s = float(gcs_timeout_s)
        self.gcs_action = gcs_action
        self.manual_timeout_s = float(manual_timeout_s)
        self.max_speed_mps = float(max_speed_mps)
        self.arming_checks = checks
        self.deferred_commands = frozenset(int(c) for c in deferred_commands)
        self.manual_axes = tuple(manual_axes)
        self.rc_channels = tuple(rc_channels)

        self._mode = initial_mode
        self._armed = False
        #: incremented on every mode change
        self.mode_changes = 0
        self.hold_xy: tuple[float, float] | None = None
        self.guided_target: tuple[float, float] | None = None
        #: incremented on every accepted GUIDED target (also the one set on entry)
        self.guided_seq = 0
        #: DO_CHANGE_SPEED in force [m/s]; None: the vehicle's default
        self.speed_mps: float | None = None
        #: incremented whenever ``speed_mps`` changes
        self.speed_changes = 0
        self._mission_start: int | None = None
        self._surge = _Axis()
        self._yaw = _Axis()
        self._manual_lost = False
        self._gcs_seen: dict[int, float] = {}
        self._gcs_lost = False
        self._target_refusals: set[str] = set()
        self._events: list[Event] = []
        self._text_id = 0
        #: counters for logs and tests
        self.stats = {"commands": 0, "unsupported": 0, "not_for_us": 0, "targets_accepted": 0,
                      "targets_ignored": 0, "manual_inputs": 0, "gcs_losses": 0}
        self._commands: dict[int, Callable[[tuple, float, VehicleContext, tuple[int, int]],
                                           tuple[MavResult, list[str]]]] = {
            MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            MAV_CMD_NAV_RETURN_TO_LAUNCH: self._cmd_rtl,
            MAV_CMD_MISSION_START: self._cmd_mission_start,
            MAV_CMD_DO_CHANGE_SPEED: self._cmd_change_speed,
        }

    # --- public state -------------------------------------------------------------------

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def mode_number(self) -> int:
        """The mode's ArduPilot Rover number (HEARTBEAT.custom_mode)."""
        return MODES[self._mode]

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def gcs_seen(self) -> dict[int, float]:
        """Last GCS HEARTBEAT time per system id (a copy)."""
        return dict(self._gcs_seen)

    def gcs_lost(self, now_s: float) -> bool:
        """True when a GCS has been heard and none for more than ``gcs_timeout_s``."""
        if not self._gcs_seen:
            return False
        return now_s - max(self._gcs_seen.values()) > self.gcs_timeout_s

    def manual_demand(self, now_s: float) -> tuple[float, float]:
        """(surge, yaw) demands in [-1, 1]; 0 for an axis released or older than
        ``manual_timeout_s``. Yaw positive to starboard."""
        return (self._axis_value(self._surge, now_s), self._axis_value(self._yaw, now_s))

    def manual_active(self, now_s: float) -> bool:
        """True while at least one manual axis has a fresh, unreleased value."""
        return self._axis_fresh(self._surge, now_s) or self._axis_fresh(self._yaw, now_s)

    def take_mission_start(self) -> int | None:
        """The mission item to start AUTO from after a MAV_CMD_MISSION_START (once), else None."""
        seq, self._mission_start = self._mission_start, None
        return seq

    def drain_events(self) -> list[Event]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    def prearm_failures(self, ctx: VehicleContext) -> list[tuple[MavResult, str]]:
        """The pre-arm checks that fail now, each with its result kind and reason."""
        fails: list[tuple[MavResult, str]] = []
        if "nav" in self.arming_checks and not ctx.nav_fresh:
            fails.append((MavResult.TEMPORARILY_REJECTED, "navigation not fresh"))
        if "escs" in self.arming_checks and not ctx.escs_reporting:
            fails.append((MavResult.TEMPORARILY_REJECTED, "ESCs not reporting"))
        if "mission" in self.arming_checks and self._mode == "AUTO" and not ctx.mission_valid:
            fails.append((MavResult.FAILED, "no valid mission for AUTO"))
        return fails

    # --- entry points -------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float, context: VehicleContext | None = None) -> Reply:
        """Process one received message; return the messages to send (module doc)."""
        ctx = context or VehicleContext()
        now_s = float(now_s)
        mtype = msg.get_type()
        if mtype == "HEARTBEAT":
            return self._on_heartbeat(msg, now_s)
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            if not self._for_us(msg.target_system, msg.target_component):
                return Reply()
            return self._on_command(msg, now_s, ctx)
        if mtype == "SET_MODE":
            if not self._for_us(msg.target_system, 0):
                return Reply()
            src = _sender(msg)
            result, texts = self._request_mode(msg.base_mode, msg.custom_mode, now_s, ctx, src)
            return Reply([self._ack(SET_MODE_MSG_ID, result, src)] + self._refusals(texts, now_s), handled=True)
        if mtype == "MANUAL_CONTROL":
            if not self._for_us(msg.target, 0):
                return Reply()
            return self._on_manual_control(msg, now_s)
        if mtype == "RC_CHANNELS_OVERRIDE":
            if not self._for_us(msg.target_system, msg.target_component):
                return Reply()
            return self._on_rc_override(msg, now_s)
        if mtype in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
            if not self._for_us(msg.target_system, msg.target_component):
                return Reply()
            return self._on_position_target(msg, now_s, ctx)
        return Reply()

    def poll(self, now_s: float, context: VehicleContext | None = None) -> list:
        """Failsafes due at ``now_s``: GCS link loss (action once per loss) and the loss of
        manual input in MANUAL. Returns the STATUSTEXTs to send."""
        ctx = context or VehicleContext()
        now_s = float(now_s)
        out: list = []
        if self.gcs_lost(now_s) and not self._gcs_lost:
            self._gcs_lost = True
            self.stats["gcs_losses"] += 1
            out += self._apply_gcs_failsafe(now_s, ctx)
        expired = False
        for axis in (self._surge, self._yaw):
            if axis.value is not None and now_s - axis.t_s > self.manual_timeout_s:
                axis.value = None
                expired = True
        if expired and not self.manual_active(now_s) and not self._manual_lost:
            self._manual_lost = True
            if self._mode == "MANUAL" and self._armed:
                out += self._announce(now_s, "Failsafe: manual input lost, stopping", Severity.WARNING)
        return out

    def set_mode(self, name: str, now_s: float, context: VehicleContext | None = None, *,
                 reason: str = "autopilot", force: bool = False) -> tuple[MavResult, list[str]]:
        """Change mode from inside the autopilot (mission complete -> HOLD, ...): the same
        checks as a GCS request unless ``force``. Returns the result and refusal reasons
        (nothing is sent; the change or refusal is an event)."""
        if name not in MODES:
            return MavResult.DENIED, [f"Mode {name} not supported"]
        result, texts = self._change_mode(name, float(now_s), context or VehicleContext(), reason=reason, force=force)
        for text in texts:
            self._event(now_s, text, Severity.WARNING)
        return result, texts

    def arm(self, now_s: float, context: VehicleContext | None = None, *, force: bool = False,
            who: str = "autopilot") -> tuple[int, list[str]]:
        """Arm from inside the autopilot (e.g. a scenario that starts armed): the same checks
        and events as an ARM_DISARM command. Returns (MAV_RESULT, texts)."""
        ctx = context or VehicleContext()
        result, texts = self._cmd_arm_disarm((1.0, FORCE_MAGIC if force else 0.0, 0, 0, 0, 0, 0), now_s, ctx, (0, 0))
        return result, texts

    def disarm(self, now_s: float, reason: str = "autopilot") -> None:
        """Disarm from inside the autopilot (always possible)."""
        self._disarm(float(now_s), reason)

    def command_ack(self, deferred: Deferred, result: int) -> Any:
        """The COMMAND_ACK for a deferred command, addressed to its sender."""
        return self._ack(deferred.command, MavResult(result), deferred.sender)

    def statustext(self, text: str, severity: int = Severity.INFO) -> list:
        """STATUSTEXT message(s) for ``text`` (chunked when longer than 50 characters)."""
        chunks = statustext_chunks(text)
        if len(chunks) == 1:
            return [self._mav.statustext_encode(int(severity), chunks[0], 0, 0)]
        self._text_id = self._text_id % 0xFFFF + 1
        return [self._mav.statustext_encode(int(severity), c, self._text_id, i) for i, c in enumerate(chunks)]

    # --- messages -----------------------------------------------------------------------

    def _on_heartbeat(self, msg: Any, now_s: float) -> Reply:
        if int(msg.type) != MAV_TYPE_GCS:
            return Reply()
        sysid = int(msg.get_srcSystem())
        self._gcs_seen[sysid] = max(now_s, self._gcs_seen.get(sysid, -math.inf))
        out = []
        if self._gcs_lost and not self.gcs_lost(now_s):
            self._gcs_lost = False
            out = self._announce(now_s, f"GCS link regained (system {sysid})", Severity.INFO)
        return Reply(out, handled=True)

    def _on_command(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        src = _sender(msg)
        cmd = int(msg.command)
        self.stats["commands"] += 1
        if msg.get_type() == "COMMAND_INT":
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            frame: int | None = int(msg.frame)
        else:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            frame = None
        params = tuple(float(p) for p in params)
        if cmd in self.deferred_commands:
            return Reply(handled=True, deferred=Deferred(cmd, params, src, frame, msg))
        handler = self._commands.get(cmd)
        if handler is None:
            self.stats["unsupported"] += 1
            self._event(now_s, f"Command {cmd} from {src[0]}/{src[1]}: unsupported", Severity.INFO)
            return Reply([self._ack(cmd, MavResult.UNSUPPORTED, src)], handled=True)
        result, texts = handler(params, now_s, ctx, src)
        return Reply([self._ack(cmd, result, src)] + self._refusals(texts, now_s), handled=True)

    def _on_manual_control(self, msg: Any, now_s: float) -> Reply:
        self.stats["manual_inputs"] += 1
        for axis, field in zip((self._surge, self._yaw), self.manual_axes):
            raw = int(getattr(msg, field))
            if raw == INT16_MAX:
                continue
            self._set_axis(axis, _clip(raw / 1000.0), now_s)
        return Reply(handled=True)

    def _on_rc_override(self, msg: Any, now_s: float) -> Reply:
        self.stats["manual_inputs"] += 1
        for axis, chan in zip((self._surge, self._yaw), self.rc_channels):
            raw = int(getattr(msg, f"chan{chan}_raw", RC_IGNORE))
            if raw == RC_IGNORE:
                continue
            if raw == RC_RELEASE:
                axis.value, axis.t_s = None, now_s
                continue
            self._set_axis(axis, _clip((raw - 1500) / 500.0), now_s)
        return Reply(handled=True)

    def _on_position_target(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        target, why = self._target_from(msg, ctx)
        if target is None and why is None:
            self.stats["targets_ignored"] += 1        # a setpoint without a position: nothing to do
            return Reply(handled=True)
        if self._mode != "GUIDED":
            why = f"not in GUIDED (mode {self._mode})"
        if why is not None:
            self.stats["targets_ignored"] += 1
            if why in self._target_refusals:
                return Reply(handled=True)
            self._target_refusals.add(why)
            return Reply(self._announce(now_s, f"Target ignored: {why}", Severity.WARNING), handled=True)
        self._target_refusals.clear()
        self._set_guided(target)
        self.stats["targets_accepted"] += 1
        return Reply(handled=True)

    def _target_from(self, msg: Any, ctx: VehicleContext) -> tuple[tuple[float, float] | None, str | None]:
        """(target, None), or (None, reason) for a position that cannot be used, or
        (None, None) when the message carries no position."""
        if int(msg.type_mask) & (TYPEMASK_X_IGNORE | TYPEMASK_Y_IGNORE):
            return None, None
        frame = int(msg.coordinate_frame)
        if msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT":
            if frame not in GLOBAL_FRAMES:
                return None, f"frame {frame} not supported"
            if self.home is None:
                return None, "no home for global targets"
            lat, lon = msg.lat_int / 1e7, msg.lon_int / 1e7
            if not (abs(lat) <= 90.0 and abs(lon) <= 180.0):
                return None, "lat/lon out of range"
            try:
                n, e, _ = self._ned_from_geodetic(lat, lon, self.home.h0_m, self.home)
            except ValueError:
                return None, "lat/lon not convertible"
            return (float(n), float(e)), None
        x, y = float(msg.x), float(msg.y)
        if not (math.isfinite(x) and math.isfinite(y)):
            return None, "position not finite"
        if frame in LOCAL_ABSOLUTE_FRAMES:
            return (x, y), None
        pos = ctx.position
        if frame in LOCAL_OFFSET_FRAMES:
            if pos is None:
                return None, "offset needs a position"
            return (pos[0] + x, pos[1] + y), None
        if frame in BODY_OFFSET_FRAMES:
            if pos is None or not math.isfinite(ctx.psi_rad):
                return None, "body offset needs position, heading"
            c, s = math.cos(ctx.psi_rad), math.sin(ctx.psi_rad)
            return (pos[0] + c * x - s * y, pos[1] + s * x + c * y), None
        return None, f"frame {frame} not supported"

    # --- commands -----------------------------------------------------------------------

    def _cmd_arm_disarm(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        force = p[1] == FORCE_MAGIC
        who = f"GCS {src[0]}" if src[0] else "autopilot"
        if p[0] == 0.0:
            self._disarm(now_s, who + (" (forced)" if force else ""))
            return MavResult.ACCEPTED, []
        if p[0] != 1.0:
            return MavResult.DENIED, [f"Arm: param1 {p[0]:g} must be 0 or 1"]
        if self._armed:
            return MavResult.ACCEPTED, []
        if not force:
            fails = self.prearm_failures(ctx)
            if fails:
                worst = MavResult.FAILED if any(r == MavResult.FAILED for r, _ in fails) \
                    else MavResult.TEMPORARILY_REJECTED
                return worst, [f"PreArm: {why}" for _, why in fails]
        self._armed = True
        if self._mode == "HOLD" and ctx.position is not None:
            self.hold_xy = ctx.position
        if self._mode == "GUIDED" and self.guided_target is None and ctx.position is not None:
            self._set_guided(ctx.position)
        if force:
            self._event(now_s, f"Armed by {who} (forced: pre-arm checks skipped)", Severity.WARNING)
        else:
            self._event(now_s, f"Armed by {who}", Severity.INFO)
        return MavResult.ACCEPTED, []

    def _cmd_set_mode(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        return self._request_mode(p[0], p[1], now_s, ctx, src)

    def _cmd_rtl(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        return self._change_mode("RTL", now_s, ctx, reason=f"GCS {src[0]} (return to launch)")

    def _cmd_mission_start(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        first = p[0]
        if not (math.isfinite(first) and first == int(first) and first >= 0):
            return MavResult.DENIED, [f"Mission start: first item {first:g} invalid"]
        first = int(first)
        if ctx.mission_count is not None and first >= ctx.mission_count:
            return MavResult.DENIED, [f"Mission start: item {first} not in mission of {ctx.mission_count}"]
        refusal = self._mode_refusal("AUTO", ctx)
        if refusal is not None:
            return refusal[0], [f"Mission start: {refusal[1]}"]
        self._change_mode("AUTO", now_s, ctx, reason=f"GCS {src[0]} (mission start)")
        self._mission_start = first
        self._event(now_s, f"Mission start from item {first}", Severity.INFO)
        return MavResult.ACCEPTED, []

    def _cmd_change_speed(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        kind, speed, relative = p[0], p[1], p[3]
        if kind not in (0.0, 1.0):
            return MavResult.DENIED, [f"Speed: type {kind:g} not supported (0 or 1)"]
        if not (relative == 0.0 or math.isnan(relative)):
            return MavResult.DENIED, ["Speed: only absolute speeds are supported"]
        if not (speed in (-1.0, -2.0) or (math.isfinite(speed) and 0.0 < speed <= self.max_speed_mps)):
            return MavResult.DENIED, [f"Speed: {speed:g} m/s not in (0, {self.max_speed_mps:g}]"]
        if self._mode not in SPEED_MODES:
            return MavResult.FAILED, [f"Speed: not used in {self._mode}"]
        if speed == -1.0:
            return MavResult.ACCEPTED, []
        new = None if speed == -2.0 else float(speed)
        if new != self.speed_mps:
            self.speed_mps = new
            self.speed_changes += 1
        self._event(now_s, "Speed: default" if new is None else f"Speed: {new:g} m/s", Severity.INFO)
        return MavResult.ACCEPTED, []

    # --- mode and arming ----------------------------------------------------------------

    def _request_mode(self, base_mode: float, custom_mode: float, now_s: float, ctx: VehicleContext,
                      src: tuple[int, int]) -> tuple[MavResult, list[str]]:
        base_mode, custom_mode = float(base_mode), float(custom_mode)
        if not (math.isfinite(base_mode) and base_mode == int(base_mode) and base_mode >= 0) \
                or not int(base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return MavResult.DENIED, [f"Mode: base mode {base_mode:g} lacks custom-mode flag"]
        if not (math.isfinite(custom_mode) and custom_mode == int(custom_mode)):
            return MavResult.DENIED, [f"Mode: custom mode {custom_mode:g} invalid"]
        num = int(custom_mode)
        name = MODE_NAMES.get(num)
        if name is None:
            known = _ROVER_NAMES.get(num)
            return MavResult.DENIED, [f"Mode {known} not supported" if known else f"Mode {num} unknown"]
        return self._change_mode(name, now_s, ctx, reason=f"GCS {src[0]}")

    def _mode_refusal(self, name: str, ctx: VehicleContext) -> tuple[MavResult, str] | None:
        if name == "AUTO" and not ctx.mission_valid:
            return MavResult.FAILED, "no valid mission"
        if name in NAV_MODES and not ctx.nav_fresh:
            return MavResult.TEMPORARILY_REJECTED, "navigation not fresh"
        return None

    def _change_mode(self, name: str, now_s: float, ctx: VehicleContext, *, reason: str,
                     force: bool = False) -> tuple[MavResult, list[str]]:
        if name == self._mode:
            return MavResult.ACCEPTED, []
        if not force:
            refusal = self._mode_refusal(name, ctx)
            if refusal is not None:
                return refusal[0], [f"Mode {name}: {refusal[1]}"]
        old, self._mode = self._mode, name
        self.mode_changes += 1
        self._target_refusals.clear()
        if name == "HOLD":
            self.hold_xy = ctx.position
        elif name == "GUIDED":
            self.guided_target = None
            if ctx.position is not None:
                self._set_guided(ctx.position)
        if self.speed_mps is not None:      # a mode change ends a DO_CHANGE_SPEED (spec)
            self.speed_mps = None
            self.speed_changes += 1
        self._event(now_s, f"Mode {name} (was {old}): {reason}", Severity.INFO)
        return MavResult.ACCEPTED, []

    def _disarm(self, now_s: float, who: str) -> None:
        if not self._armed:
            return
        self._armed = False
        self._event(now_s, f"Disarmed by {who}", Severity.INFO)

    def _apply_gcs_failsafe(self, now_s: float, ctx: VehicleContext) -> list:
        action = self.gcs_action
        if not self._armed:
            return self._announce(now_s, "GCS link lost (disarmed): no action", Severity.WARNING)
        if action == "continue":
            return self._announce(now_s, f"Failsafe: GCS link lost, continuing in {self._mode}", Severity.CRITICAL)
        if self._mode in ("HOLD", "RTL"):
            return self._announce(now_s, f"Failsafe: GCS link lost, staying in {self._mode}", Severity.CRITICAL)
        out = self._announce(now_s, f"Failsafe: GCS link lost, {action}", Severity.CRITICAL)
        self._change_mode(action, now_s, ctx, reason="GCS failsafe", force=True)
        return out

    # --- helpers ------------------------------------------------------------------------

    def _for_us(self, target_system: int, target_component: int) -> bool:
        ok = int(target_system) in (0, self.system_id) and int(target_component) in (0, self.component_id)
        if not ok:
            self.stats["not_for_us"] += 1
        return ok

    def _set_guided(self, xy: tuple[float, float]) -> None:
        self.guided_target = xy
        self.guided_seq += 1

    def _set_axis(self, axis: _Axis, value: float, now_s: float) -> None:
        axis.value, axis.t_s = value, now_s
        self._manual_lost = False

    def _axis_fresh(self, axis: _Axis, now_s: float) -> bool:
        return axis.value is not None and now_s - axis.t_s <= self.manual_timeout_s

    def _axis_value(self, axis: _Axis, now_s: float) -> float:
        return axis.value if self._axis_fresh(axis, now_s) else 0.0  # type: ignore[return-value]

    def _ack(self, command: int, result: MavResult, dest: tuple[int, int]) -> Any:
        return self._mav.command_ack_encode(int(command), int(result), 0, 0, dest[0], dest[1])

    def _event(self, now_s: float, text: str, severity: Severity, announced: bool = False) -> None:
        self._events.append(Event(float(now_s), text, Severity(severity), announced))

    def _announce(self, now_s: float, text: str, severity: Severity) -> list:
        self._event(now_s, text, severity, announced=True)
        return self.statustext(text, severity)

    def _refusals(self, texts: list[str], now_s: float) -> list:
        out: list = []
        for text in texts:
            out += self._announce(now_s, text, Severity.WARNING)
        return out


def _sender(msg: Any) -> tuple[int, int]:
    return (int(msg.get_srcSystem()), int(msg.get_srcComponent()))


def _clip(x: float) -> float:
    return max(-1.0, min(1.0, float(x)))
