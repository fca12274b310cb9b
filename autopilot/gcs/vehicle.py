"""The vehicle's mode, arming and command state machine, as a pure core.

``VehicleModes`` is fed the MAVLink messages a ground station sends, the time and a
``VehicleContext`` (is navigation fresh, is there a valid mission, are the ESCs reporting,
where is the boat), and returns the messages to send back, built with the pymavlink
encoder it is given; it owns no socket and reads no clock::

    vm = VehicleModes(link_mav, home=home)
    reply = vm.handle(msg, now_s, ctx)           # every received message; send list(reply)
    if reply.deferred is not None:               # a command for another service
        send(vm.command_ack(reply.deferred, other_service(reply.deferred)))
    send(vm.poll(now_s, ctx))                    # every step: failsafes
    events = vm.drain_events()                   # log; STATUSTEXT already sent if announced
    surge, yaw = vm.manual_demand(now_s)         # MANUAL inputs, each in [-1, 1]

The modes are the registered ``autopilot.modes`` (ArduPilot Rover's numbers); what each
needs and keeps is its class's. The pieces: ``commands`` (one registration per MAV_CMD),
``arming`` (pre-arm checks), ``inputs`` (sticks, guided targets), ``rc_input`` (RC
mapping, calibration, the mode switch), ``home`` (the vehicle's home), ``link_failsafe``
(GCS loss), ``statustext``; the check of a failsafe is in ``autopilot/failsafe.py`` (the
battery's actions, ``BATT_FS_LOW_ACT`` and ``BATT_FS_CRT_ACT``, are
``_apply_battery_failsafe`` here). Go-to (``go_to``: MAV_CMD_DO_REPOSITION and ArduPilot's
guided mission item, ``guided_item``) moves the GUIDED goal. Commands, results and their
reasons: ``docs/vehicle.md``. ``SIGNED_MESSAGES`` / ``requires_signature``: ``router.INBOUND``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from autopilot import failsafe as fs
from autopilot.battery_monitor import BATT_FS_ACTIONS, BATT_FS_MODES
from autopilot.failsafe_events import FailsafeCounts
from autopilot.modes import mode as find_mode
from autopilot.modes import mode_by_number, mode_names
from core import geodesy
from core.geodesy import Home

from autopilot.geofence import FENCE_ACTION_OF_PARAM, fence_response

from .arming import ARMING_CHECKS, FORCE_MAGIC, prearm_failures
from .arming import arming_checks as _valid_checks
from .commands import COMMANDS, CommandArgs, VehicleCommands
from .context import VehicleContext
from .home import HomePoint, home_at
from .inputs import ManualInputs, global_xy, target_from
from .link_failsafe import GCS_ACTION_OF_PARAM, GCS_ACTIONS, GCS_ENABLES, MAV_TYPE_GCS, GcsLink, gcs_loss_response
from autopilot.mavlink.enums import ROVER_MODES, MavMissionResult, MavResult, Severity, mavlink
from autopilot.mavlink.mission_items import DEFAULT_MAX_SPEED_MPS, GLOBAL_FRAMES, NAV_WAYPOINT, MissionItem, validate_item
from .mission_numbering import STANDARD, MissionNumbering
from autopilot.params.rc_input import RC_CHANNELS, RcChannel, RcInput
from .router import SIGNED_MESSAGES, requires_signature
from .statustext import StatusText

__all__ = ["VehicleContext", "VehicleModes", "Event", "Deferred", "Reply", "MavResult", "Severity", "vehicle_settings",
           "SIGNED_MESSAGES", "requires_signature", "DEFERRED_COMMANDS", "FORCE_MAGIC", "SET_MODE_MSG_ID"]

#: COMMAND_ACK.command used to answer the SET_MODE *message* (its message id, as ArduPilot).
SET_MODE_MSG_ID = mavlink.MAVLINK_MSG_ID_SET_MODE
#: Commands handed to the caller (``Reply.deferred``) instead of being answered here.
DEFERRED_COMMANDS = frozenset({mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_CMD_REQUEST_MESSAGE,
                               mavlink.MAV_CMD_GET_HOME_POSITION, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT,
                               mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES})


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


class VehicleModes(VehicleCommands):
    """The vehicle's mode / arming / command state (module doc). Not thread-safe.

    ``mav`` is a pymavlink ``MAVLink`` object; only its ``*_encode`` methods are used. Our
    own ids default to ``mav.srcSystem`` / ``mav.srcComponent``. ``home``, the NED origin
    (with ``ned_from_geodetic``), converts global targets; ``rtl_xy`` is the vehicle's home
    (``home_point``; default the origin), where RTL goes without rally points, and moves
    with MAV_CMD_DO_SET_HOME. ``mission_numbering`` is how MAV_CMD_MISSION_START's first
    item counts (``mission_numbering.py``). The settings a parameter changes are attributes
    (``vehicle_settings``: the runner sets them from the parameters in force).
    """

    def __init__(self, mav: Any, *, system_id: int | None = None, component_id: int | None = None,
                 home: Home | None = None,
                 ned_from_geodetic: Callable[[float, float, float, Home], tuple[float, float, float]]
                 = geodesy.ned_from_geodetic,
                 rtl_xy: tuple[float, float] = (0.0, 0.0), initial_mode: str = "HOLD",
                 gcs_timeout_s: float = 5.0, gcs_enable: str = "off", gcs_action: str = "HOLD",
                 battery_action: str = "hold", battery_critical_action: str = "none",
                 fence_action: str = "RTL",
                 manual_timeout_s: float = 1.0,
                 max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, arming_checks: Iterable[str] = ARMING_CHECKS,
                 deferred_commands: Iterable[int] = DEFERRED_COMMANDS,
                 manual_axes: tuple[str, str] = ("x", "r"), rc_channels: tuple[int, int] = (3, 1),
                 rc_input: RcInput | None = None, rc_calibration: Iterable[RcChannel] = (),
                 mission_numbering: MissionNumbering = STANDARD) -> None:
        if find_mode(initial_mode) is None:
            raise ValueError(f"initial_mode must be one of {sorted(mode_names())}, got {initial_mode!r}")
        if gcs_enable not in GCS_ENABLES:
            raise ValueError(f"gcs_enable must be one of {GCS_ENABLES}, got {gcs_enable!r}")
        if gcs_action not in GCS_ACTIONS:
            raise ValueError(f"gcs_action must be one of {GCS_ACTIONS}, got {gcs_action!r}")
        for name, val in (("battery_action", battery_action), ("battery_critical_action", battery_critical_action)):
            if val not in BATT_FS_ACTIONS:
                raise ValueError(f"{name} must be one of {BATT_FS_ACTIONS}, got {val!r}")
        if fence_action not in FENCE_ACTION_OF_PARAM.values():
            raise ValueError(f"fence_action must be one of {tuple(FENCE_ACTION_OF_PARAM.values())}, "
                             f"got {fence_action!r}")
        for name, val in (("gcs_timeout_s", gcs_timeout_s), ("manual_timeout_s", manual_timeout_s),
                          ("max_speed_mps", max_speed_mps)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {val!r}")
        checks = _valid_checks(arming_checks)
        self._manual = ManualInputs(manual_timeout_s, manual_axes, rc_channels)
        if not all(math.isfinite(v) for v in rtl_xy) or len(rtl_xy) != 2:
            raise ValueError(f"rtl_xy must be two finite numbers, got {rtl_xy!r}")
        self._mav = mav
        self.system_id = int(mav.srcSystem if system_id is None else system_id)
        self.component_id = int(mav.srcComponent if component_id is None else component_id)
        self.home = home
        self._ned_from_geodetic = ned_from_geodetic
        self.rtl_xy = (float(rtl_xy[0]), float(rtl_xy[1]))
        #: the vehicle's home (``home.py``; None without an origin); ``rtl_xy`` is its NED position
        self.home_point: HomePoint | None = home_at(home, *self.rtl_xy) if home is not None else None
        #: incremented whenever home moves (MAV_CMD_DO_SET_HOME)
        self.home_changes = 0
        #: where RTL goes: chosen on entering RTL (``modes/rtl.py``: the nearest rally point or ``rtl_xy``)
        self.rtl_goal = self.rtl_xy
        self.fence_action = fence_action
        self.gcs_timeout_s = float(gcs_timeout_s)
        self.gcs_enable = gcs_enable
        self.gcs_action = gcs_action
        self.battery_action = battery_action
        self.battery_critical_action = battery_critical_action
        self.mission_numbering = mission_numbering
        self._rc_input = RcInput()
        self._rc_calibration: tuple[RcChannel, ...] = ()
        if rc_input is not None:            # (RCMAP_*: the throttle and steering channels of ``rc_channels``)
            self.rc_input = rc_input
        self.rc_calibration = rc_calibration
        self.max_speed_mps = float(max_speed_mps)
        self.arming_checks = checks
        self.deferred_commands = frozenset(int(c) for c in deferred_commands)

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
        #: MAV_CMD_CONDITION_YAW's heading on station [rad] until the mode changes; None: NAV_HOLD_HDG
        self.station_heading_rad: float | None = None
        self._mission_start: int | None = None
        self._link = GcsLink()
        #: the vehicle's response to each of its (MODE) failsafes, and those in force
        self._failsafe_responses: dict[str, Callable[[float, VehicleContext], list]] = {
            "gcs_lost": self._apply_gcs_failsafe, "battery_critical": self._apply_battery_critical,
            "battery_low": self._apply_battery_failsafe, "fence_breach": self._apply_fence_failsafe}
        self._tripped: set[str] = set()
        #: per MODE failsafe: entries, total and longest time held (the runner's summary)
        self.failsafe_counts = FailsafeCounts(self._failsafe_responses)
        self._target_refusals: set[str] = set()
        self._events: list[Event] = []
        self.statustext = StatusText(mav)
        #: counters for logs and tests
        self.stats = {"commands": 0, "unsupported": 0, "not_for_us": 0, "targets_accepted": 0,
                      "targets_ignored": 0, "manual_inputs": 0, "gcs_losses": 0}
        self._messages: dict[str, Callable[[Any, float, VehicleContext], Reply]] = {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self._on_command,
            "COMMAND_INT": self._on_command,
            "SET_MODE": self._on_set_mode,
            "MANUAL_CONTROL": self._on_manual_control,
            "RC_CHANNELS_OVERRIDE": self._on_rc_override,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_position_target,
        }
        self._commands = {cmd: getattr(self, name) for cmd, name in COMMANDS.items()}

    # --- public state -------------------------------------------------------------------

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def mode_number(self) -> int:
        """The mode's ArduPilot Rover number (HEARTBEAT.custom_mode)."""
        return find_mode(self._mode).number

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def messages(self) -> frozenset[str]:
        """The message types ``handle`` acts on."""
        return frozenset(self._messages)

    @property
    def manual_timeout_s(self) -> float:
        return self._manual.timeout_s

    @property
    def manual_axes(self) -> tuple[str, str]:
        return self._manual.axes

    @property
    def rc_channels(self) -> tuple[int, int]:
        return self._manual.rc_channels

    @property
    def rc_input(self) -> RcInput:
        """The RC mapping and mode switch in force (``RCMAP_*``, ``MODE_CH``, ``MODE1..6``)."""
        return self._rc_input

    @rc_input.setter
    def rc_input(self, rc: RcInput) -> None:
        self._rc_input = rc
        self._manual.rc_channels = (rc.throttle, rc.roll)
        self._manual.mode_channel = rc.mode_channel

    @property
    def rc_calibration(self) -> tuple[RcChannel, ...]:
        """The channels' calibration (``RCn_MIN/TRIM/MAX``), channel 1 first."""
        return self._rc_calibration

    @rc_calibration.setter
    def rc_calibration(self, channels) -> None:
        self._rc_calibration = tuple(channels)
        self._manual.calibration = {n: c for n, c in enumerate(self._rc_calibration, start=1)}

    @property
    def gcs_seen(self) -> dict[int, float]:
        """Last GCS HEARTBEAT time per system id (a copy)."""
        return dict(self._link.seen)

    def gcs_lost(self, now_s: float) -> bool:
        """True when a GCS has been heard and none for more than ``gcs_timeout_s``."""
        return fs.gcs_lost(self._failsafe_inputs(now_s), self._failsafe_limits()) is not None

    def manual_demand(self, now_s: float) -> tuple[float, float]:
        """(surge, yaw) demands in [-1, 1]; 0 for an axis released or older than
        ``manual_timeout_s``. Yaw positive to starboard."""
        return self._manual.demand(now_s)

    def manual_active(self, now_s: float) -> bool:
        """True while at least one manual axis has a fresh, unreleased value."""
        return self._manual.active(now_s)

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
        return prearm_failures(self.arming_checks, find_mode(self._mode), ctx)

    def set_guided_target(self, xy: tuple[float, float]) -> None:
        """The GUIDED target (counted in ``guided_seq``)."""
        self.guided_target = xy
        self.guided_seq += 1

    def set_home(self, point: HomePoint, now_s: float, who: str = "autopilot") -> None:
        """Move home (and RTL's destination without rally points) to ``point``."""
        self.home_point = point
        self.rtl_xy = point.xy
        self.home_changes += 1
        self._event(now_s, f"Home set to {point.lat_deg:.7f} {point.lon_deg:.7f} (N {point.x_m:.1f} "
                           f"E {point.y_m:.1f} m) by {who}", Severity.INFO)

    def go_to(self, xy: tuple[float, float], now_s: float, ctx: VehicleContext, *, change_mode: bool,
              who: str, speed_mps: float | None = None) -> tuple[MavResult, list[str]]:
        """Go-to (MAV_CMD_DO_REPOSITION, the guided mission item): ``xy`` becomes the GUIDED
        goal, after the geofence's check (``ctx.goal_refusal``: FAILED, as ArduPilot Rover's
        refused destination); outside GUIDED, ``change_mode`` switches to GUIDED first (its
        entry checks apply), else DENIED. ``speed_mps`` (> 0) is the speed to go at, as a
        DO_CHANGE_SPEED would set it."""
        if not find_mode(self._mode).accepts_targets and not change_mode:
            return MavResult.DENIED, [f"Go-to: not in GUIDED (mode {self._mode})"]
        why = ctx.goal_refusal(xy) if ctx.goal_refusal is not None else None
        if why is not None:
            return MavResult.FAILED, [f"Go-to: {why}"]
        if not find_mode(self._mode).accepts_targets:
            result, texts = self._change_mode("GUIDED", now_s, ctx, reason=f"{who} (go-to)")
            if result != MavResult.ACCEPTED:
                return result, [f"Go-to: {t}" for t in texts]
        self._target_refusals.clear()
        self.set_guided_target((float(xy[0]), float(xy[1])))
        if speed_mps is not None and speed_mps != self.speed_mps:
            self.speed_mps = float(speed_mps)
            self.speed_changes += 1
        self._event(now_s, f"Go-to N {xy[0]:.1f} E {xy[1]:.1f} m ({who})", Severity.INFO)
        return MavResult.ACCEPTED, []

    def guided_item(self, msg: Any, now_s: float, ctx: VehicleContext | None = None) -> list:
        """ArduPilot's guided mission item (MISSION_ITEM or MISSION_ITEM_INT with current = 2,
        QGroundControl's click-to-go after GUIDED): a NAV_WAYPOINT in a global frame taken as
        the GUIDED goal (``go_to``, only in GUIDED), answered with MISSION_ACK to its sender:
        ACCEPTED, the item's own refusal code, or MAV_MISSION_ERROR (not in GUIDED, outside the
        fence), as ArduPilot answers it. current = 3 (a change of altitude only) is ACCEPTED and
        changes nothing: a boat has no altitude to change."""
        ctx = ctx or VehicleContext()
        src = _sender(msg)
        result, texts = MavMissionResult.MAV_MISSION_ACCEPTED, []
        if int(msg.current) == 2:
            item = MissionItem.from_message(msg).with_seq(0)
            ok, code, text = validate_item(item, 1, max_speed_mps=self.max_speed_mps)
            if ok and (item.command != NAV_WAYPOINT or item.frame not in GLOBAL_FRAMES):
                ok, code, text = False, MavMissionResult.MAV_MISSION_UNSUPPORTED, "only a NAV_WAYPOINT in a global frame"
            target = self._global_target(item.x, item.y)[0] if ok else None
            if not ok or target is None:
                result, texts = MavMissionResult(code if not ok else MavMissionResult.MAV_MISSION_ERROR), \
                    [f"Go-to: {text if not ok else 'position not convertible'}"]
            else:
                mav_result, texts = self.go_to(target, now_s, ctx, change_mode=False, who=f"GCS {src[0]} guided item")
                if mav_result != MavResult.ACCEPTED:
                    result = MavMissionResult.MAV_MISSION_ERROR
        ack = self._mav.mission_ack_encode(src[0], src[1], int(result), 0)
        return [ack] + self._refusals(texts, now_s)

    def _global_target(self, lat_deg: float, lon_deg: float) -> tuple[tuple[float, float] | None, str | None]:
        """A latitude / longitude as NED (x, y) at the origin, or (None, why)."""
        return global_xy(lat_deg, lon_deg, self.home, self._ned_from_geodetic)

    # --- entry points -------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float, context: VehicleContext | None = None) -> Reply:
        """Process one received message; return the messages to send (module doc)."""
        handler = self._messages.get(msg.get_type())
        if handler is None:
            return Reply()
        return handler(msg, float(now_s), context or VehicleContext())

    def poll(self, now_s: float, context: VehicleContext | None = None) -> list:
        """Failsafes due at ``now_s``: the vehicle's (MODE) failsafes of ``autopilot/failsafe.py``
        (GCS link loss: action once per loss) and the loss of manual input in MANUAL.
        Returns the STATUSTEXTs to send."""
        ctx = context or VehicleContext()
        now_s = float(now_s)
        out: list = []
        for trip, _reason in fs.active(self._failsafe_inputs(now_s, ctx), self._failsafe_limits(), fs.Response.MODE):
            respond = self._failsafe_responses.get(trip.name)
            if respond is not None and trip.name not in self._tripped:
                self._tripped.add(trip.name)       # once per trip; what ends it clears it
                self.failsafe_counts.enter(trip.name, now_s)
                out += respond(now_s, ctx)
        if "fence_breach" in self._tripped and ctx.fence_breach is None:   # back inside: the breach ends
            self._tripped.discard("fence_breach")
            held_s = self.failsafe_counts.exit("fence_breach", now_s)
            out += self._announce(now_s, f"Fence: back inside after {held_s:.1f} s", Severity.INFO)
        if self._manual.expire(now_s) and find_mode(self._mode).uses_sticks and self._armed:
            out += self._announce(now_s, "Failsafe: manual input lost, stopping", Severity.WARNING)
        return out

    def set_mode(self, name: str, now_s: float, context: VehicleContext | None = None, *,
                 reason: str = "autopilot", force: bool = False) -> tuple[MavResult, list[str]]:
        """Change mode from inside the autopilot (mission complete -> HOLD, ...): the same
        checks as a GCS request unless ``force``. Returns the result and refusal reasons
        (nothing is sent; the change or refusal is an event)."""
        if find_mode(name) is None:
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

    # --- messages -----------------------------------------------------------------------

    def _on_heartbeat(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if int(msg.type) != MAV_TYPE_GCS:
            return Reply()
        sysid = int(msg.get_srcSystem())
        self._link.heard(sysid, now_s)
        out = []
        if "gcs_lost" in self._tripped and not self.gcs_lost(now_s):
            self._tripped.discard("gcs_lost")
            held_s = self.failsafe_counts.exit("gcs_lost", now_s)
            out = self._announce(now_s, f"GCS link regained (system {sysid}) after {held_s:.1f} s", Severity.INFO)
        return Reply(out, handled=True)

    def _on_command(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if not self._for_us(msg.target_system, msg.target_component):
            return Reply()
        src = _sender(msg)
        cmd = int(msg.command)
        self.stats["commands"] += 1
        if msg.get_type() == "COMMAND_INT":
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            frame: int | None = int(msg.frame)
        else:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            frame = None
        params = CommandArgs((float(p) for p in params), frame)
        if cmd in self.deferred_commands:
            return Reply(handled=True, deferred=Deferred(cmd, params, src, frame, msg))
        handler = self._commands.get(cmd)
        if handler is None:
            self.stats["unsupported"] += 1
            self._event(now_s, f"Command {cmd} from {src[0]}/{src[1]}: unsupported", Severity.INFO)
            return Reply([self._ack(cmd, MavResult.UNSUPPORTED, src)], handled=True)
        result, texts = handler(params, now_s, ctx, src)
        return Reply([self._ack(cmd, result, src)] + self._refusals(texts, now_s), handled=True)

    def _on_set_mode(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if not self._for_us(msg.target_system, 0):
            return Reply()
        src = _sender(msg)
        result, texts = self._request_mode(msg.base_mode, msg.custom_mode, now_s, ctx, src)
        return Reply([self._ack(SET_MODE_MSG_ID, result, src)] + self._refusals(texts, now_s), handled=True)

    def _on_manual_control(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if not self._for_us(msg.target, 0):
            return Reply()
        self.stats["manual_inputs"] += 1
        self._manual.on_manual_control(msg, now_s)
        return Reply(handled=True)

    def _on_rc_override(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if not self._for_us(msg.target_system, msg.target_component):
            return Reply()
        self.stats["manual_inputs"] += 1
        position = self._manual.on_rc_override(msg, now_s)
        if position is None:
            return Reply(handled=True)
        # the mode switch moved (MODE_CH): MODEn, with the checks of any mode request
        name = mode_by_number(self._rc_input.modes[position]).name
        result, texts = self._change_mode(name, now_s, ctx, reason=f"mode switch position {position + 1}")
        return Reply(self._refusals(texts, now_s), handled=True)

    def _on_position_target(self, msg: Any, now_s: float, ctx: VehicleContext) -> Reply:
        if not self._for_us(msg.target_system, msg.target_component):
            return Reply()
        target, why = target_from(msg, ctx, self.home, self._ned_from_geodetic)
        if target is None and why is None:
            self.stats["targets_ignored"] += 1        # a setpoint without a position: nothing to do
            return Reply(handled=True)
        if not find_mode(self._mode).accepts_targets:
            why = f"not in GUIDED (mode {self._mode})"
        if why is None and ctx.goal_refusal is not None:
            why = ctx.goal_refusal(target)
        if why is not None:
            self.stats["targets_ignored"] += 1
            if why in self._target_refusals:
                return Reply(handled=True)
            self._target_refusals.add(why)
            return Reply(self._announce(now_s, f"Target ignored: {why}", Severity.WARNING), handled=True)
        self._target_refusals.clear()
        self.set_guided_target(target)
        self.stats["targets_accepted"] += 1
        return Reply(handled=True)

    # --- mode and arming ----------------------------------------------------------------

    def _request_mode(self, base_mode: float, custom_mode: float, now_s: float, ctx: VehicleContext,
                      src: tuple[int, int], sub_mode: float = 0.0) -> tuple[MavResult, list[str]]:
        base_mode, custom_mode = float(base_mode), float(custom_mode)
        if not (math.isfinite(base_mode) and base_mode == int(base_mode) and base_mode >= 0) \
                or not int(base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return MavResult.DENIED, [f"Mode: base mode {base_mode:g} lacks custom-mode flag"]
        if not (sub_mode == 0.0 or math.isnan(sub_mode)):
            # Rover modes have no sub mode: this is another autopilot's mode (PX4: main, sub)
            return MavResult.DENIED, [f"Mode: sub mode {sub_mode:g} not a Rover mode"]
        if not (math.isfinite(custom_mode) and custom_mode == int(custom_mode)):
            return MavResult.DENIED, [f"Mode: custom mode {custom_mode:g} invalid"]
        num = int(custom_mode)
        target = mode_by_number(num)
        if target is None:
            known = next((name for name, n in ROVER_MODES.items() if n == num), None)
            return MavResult.DENIED, [f"Mode {known} not supported" if known else f"Mode {num} unknown"]
        return self._change_mode(target.name, now_s, ctx, reason=f"GCS {src[0]}")

    def _change_mode(self, name: str, now_s: float, ctx: VehicleContext, *, reason: str,
                     force: bool = False) -> tuple[MavResult, list[str]]:
        if name == self._mode:
            return MavResult.ACCEPTED, []
        new = find_mode(name)
        if not force:
            refusal = new.entry_refusal(ctx)
            if refusal is not None:
                return refusal[0], [f"Mode {name}: {refusal[1]}"]
        old = self._mode
        find_mode(old).exit(self)
        self._mode = name
        self.mode_changes += 1
        self._target_refusals.clear()
        new.enter(self, ctx)
        self.station_heading_rad = None     # and a CONDITION_YAW heading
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
        self.stats["gcs_losses"] += 1
        text, severity, new_mode = gcs_loss_response(self.gcs_action, self._armed, find_mode(self._mode),
                                                     self.gcs_enable)
        out = self._announce(now_s, text, severity)
        if new_mode is not None:
            self._change_mode(new_mode, now_s, ctx, reason="GCS failsafe", force=True)
        return out

    def _apply_battery_critical(self, now_s: float, ctx: VehicleContext) -> list:
        return self._battery_response(now_s, ctx, f"{ctx.battery_critical or 'battery'} (critical)",
                                      self.battery_critical_action)

    def _apply_battery_failsafe(self, now_s: float, ctx: VehicleContext) -> list:
        # after a critical battery the critical action stands, as in ArduPilot: the low one only reports
        action = "none" if "battery_critical" in self._tripped else self.battery_action
        return self._battery_response(now_s, ctx, ctx.battery_low or "battery low", action)

    def _battery_response(self, now_s: float, ctx: VehicleContext, reason: str, action: str) -> list:
        """BATT_FS_CRT_ACT on a critical battery, BATT_FS_LOW_ACT on a low one, once each
        (latched: the monitor never clears them): RTL or HOLD past the mode checks unless
        already there; "none", or disarmed, only reports."""
        new_mode = BATT_FS_MODES[action] if self._armed else None
        if new_mode is None or new_mode == self._mode:
            return self._announce(now_s, f"Failsafe: {reason}, " + (f"staying in {self._mode}" if new_mode else
                                  "no action" + ("" if self._armed else " (disarmed)")), Severity.CRITICAL)
        out = self._announce(now_s, f"Failsafe: {reason}, {new_mode}", Severity.CRITICAL)
        self._change_mode(new_mode, now_s, ctx, reason="battery failsafe", force=True)
        return out

    def _apply_fence_failsafe(self, now_s: float, ctx: VehicleContext) -> list:
        text, severity, new_mode = fence_response(self.fence_action, self._armed, find_mode(self._mode),
                                                  ctx.fence_breach or "fence breach")
        out = self._announce(now_s, text, severity)
        if new_mode is not None:
            self._change_mode(new_mode, now_s, ctx, reason="fence breach", force=True)
        return out

    # --- helpers ------------------------------------------------------------------------

    def _failsafe_inputs(self, now_s: float, ctx: VehicleContext | None = None) -> fs.FailsafeInputs:
        # FS_GCS_ENABLE off: no GCS is ever lost (as if none had been heard)
        silence = self._link.silence_s(now_s) if self.gcs_enable != "off" else None
        return fs.FailsafeInputs(now_s, gcs_silence_s=silence,
                                 battery_critical=ctx.battery_critical if ctx is not None else None,
                                 battery_low=ctx.battery_low if ctx is not None else None,
                                 fence_breach=ctx.fence_breach if ctx is not None else None)

    def _failsafe_limits(self) -> fs.FailsafeLimits:
        return fs.FailsafeLimits(gcs_timeout_s=self.gcs_timeout_s)

    def _for_us(self, target_system: int, target_component: int) -> bool:
        ok = int(target_system) in (0, self.system_id) and int(target_component) in (0, self.component_id)
        if not ok:
            self.stats["not_for_us"] += 1
        return ok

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


def vehicle_settings(configs: Any) -> dict:
    """The ``VehicleModes`` attributes the parameters in force set (``configs``: a
    ``ParamConfigs``): the GCS-loss, battery and fence failsafes, the arming checks, the RC
    input. The runner applies them at start and on every parameter change."""
    gf, batt = configs.gcs_failsafe, configs.battery
    return dict(gcs_timeout_s=gf.timeout_s, gcs_enable=gf.enable, gcs_action=GCS_ACTION_OF_PARAM[gf.action],
                battery_action=batt.action, battery_critical_action=batt.crt_action,
                fence_action=FENCE_ACTION_OF_PARAM[configs.fence.action], arming_checks=configs.arming.checks,
                rc_input=configs.rc, rc_calibration=tuple(getattr(configs, f"rc{n}")
                                                          for n in range(1, RC_CHANNELS + 1)))
