"""The ground-station link's services in one place: a pure router over the cores.

``GroundStation`` is fed every message received on the ground-station link and the time,
and returns the messages to send. It routes each message by its registration in
``router.INBOUND`` (which also decides what must be signed) to

- ``params.ParamService``  (PARAM_*),
- ``ftp.FtpServer`` (FILE_TRANSFER_PROTOCOL: ``@PARAM/param.pck``, the parameters in one file),
- ``mission_protocol.MissionService`` (MISSION_*, numbered as ``identity.MISSION_NUMBERING``:
  home is item 0, written from the vehicle's home), except ArduPilot's guided mission item
  (current = 2 or 3), which goes to ``VehicleModes.guided_item`` (Go-to),
- ``vehicle.VehicleModes`` (commands, modes, arming, manual input, guided targets, GCS heartbeats),
- ``telemetry.Telemetry`` (the streams, MAV_CMD_SET_MESSAGE_INTERVAL / REQUEST_MESSAGE,
  HOME_POSITION for MAV_CMD_GET_HOME_POSITION),

and answers the commands ``VehicleModes`` defers to it (message intervals and requests,
AUTOPILOT_VERSION (``identity``; also once to each new ground station), home, the current
mission item), sends HOME_POSITION on arming and when home moves (as ArduPilot does; also
as a stream once asked for), and reports mission progress (``progress``: MISSION_CURRENT
state and mode, MISSION_ITEM_REACHED). It holds no socket and reads no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

from core.geodesy import Home

from . import identity
from . import mission_protocol as mp
from .ftp import FtpServer
from .home import home_item, home_position
from autopilot.mavlink.mission_items import DEFAULT_MAX_SPEED_MPS, MISSION_TYPE_MISSION
from .mission_protocol import MissionService
from autopilot.mavlink.enums import MavResult, Severity, mavlink
from autopilot.params.packed import file_options, pack_params
from autopilot.params.service import ParamService, ParamServiceConfig
from autopilot.params.table import ParamTable
from .router import INBOUND
from .telemetry import Telemetry, TelemetryRates, VehicleState
from .vehicle import VehicleContext, VehicleModes


#: the parameter file served over MAVLink FTP (ArduPilot's path)
PARAM_FILE = "@PARAM/param.pck"
#: missions the vehicle stores (MISSION_COUNT above this: MAV_MISSION_NO_SPACE; a mission
#: file above it is refused at start)
MAX_MISSION_ITEMS = 500


@dataclass
class StationEvents:
    """What happened since the last drain, for logs and recordings."""

    texts: list[tuple[float, str]] = field(default_factory=list)
    params_changed: bool = False
    mission_changed: bool = False
    #: home moved (MAV_CMD_DO_SET_HOME): ``vehicle.home_point``
    home_changed: bool = False


class GroundStation:
    def __init__(self, mav: Any, home: Home, params: ParamTable, *, rates: TelemetryRates | None = None,
                 max_mission_items: int = MAX_MISSION_ITEMS, max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, mission=(),
                 uid: int | None = None, **vehicle_kw: Any) -> None:
        self.mav = mav
        self.home = home
        self.params = params
        self.param_service = ParamService(params, mav, ParamServiceConfig(system_id=1, component_id=1))
        self.ftp = FtpServer(mav, {PARAM_FILE: lambda query: pack_params(params, **file_options(query))},
                             system_id=1, component_id=1)
        self.vehicle = VehicleModes(mav, home=home, mission_numbering=identity.MISSION_NUMBERING, **vehicle_kw)
        self.missions = MissionService(mav, mission=mission, max_items=max_mission_items, max_speed_mps=max_speed_mps,
                                       numbering=identity.MISSION_NUMBERING,
                                       home_item=lambda: home_item(self.vehicle.home_point))
        self.telemetry = Telemetry(mav, home, rates)
        self.events = StationEvents()
        self._mission_changes = self.missions.changed
        self._mission_installs = self.missions.installs
        self.stats = {"handled": 0, "ignored": 0}
        self._next_mission_current = 0.0
        self._mission_started = False
        #: the AUTOPILOT_VERSION uid (``identity.uid_for``: stable per boat and system id)
        self.uid = identity.uid_for("usv") if uid is None else int(uid)
        self._gcs_seen: set[int] = set()
        self._home_told = (self.vehicle.armed, self.vehicle.home_changes)
        self.router = INBOUND.bind({"params": self._on_params, "missions": self._on_missions,
                                    "vehicle": self._on_vehicle, "ftp": self._on_ftp})

    # -- incoming ---------------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        out = self._handle(msg, now_s, ctx, state)
        self._note_mission_change(now_s)
        return out + self._tell_home(now_s)

    def _tell_home(self, now_s: float) -> list:
        """HOME_POSITION when the vehicle has just armed or home has moved (ArduPilot's)."""
        vm = self.vehicle
        told, self._home_told = self._home_told, (vm.armed, vm.home_changes)
        moved = vm.home_changes != told[1]
        if moved:
            self.events.home_changed = True
        if vm.home_point is None or not (moved or (vm.armed and not told[0])):
            return []
        return [self.home_position(now_s)]

    def _note_mission_change(self, now_s: float) -> None:
        """Whatever path changed the mission or its current item (upload, clear, MISSION_SET_CURRENT,
        DO_SET_MISSION_CURRENT, MISSION_START), the pilot hears of it once."""
        if self.missions.changed == self._mission_changes:
            return
        self._mission_changes = self.missions.changed
        self.events.mission_changed = True
        if self.missions.installs != self._mission_installs:
            self._mission_installs = self.missions.installs
            self._mission_started = False
            self.events.texts.append((now_s, f"mission of {len(self.missions.mission)} items accepted"))
        else:
            self.events.texts.append((now_s, "mission continues at item "
                                              f"{self.missions.numbering.wire(self.missions.current_seq)}"))

    def _handle(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        handler = self.router.handler_for(msg)
        if handler is None:
            self._count(False)
            return []
        return handler(msg, now_s, ctx, state)

    def _on_params(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        resp = self.param_service.handle(msg)
        out = list(resp.messages)
        if resp.notice:
            out += self.vehicle.statustext(resp.notice, Severity.WARNING)
            self.events.texts.append((now_s, resp.notice))
        if resp.set_result is not None and resp.set_result.ok:
            self.events.params_changed = True
        self._count(resp.handled)
        return out

    def _on_missions(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        if msg.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT") and int(msg.current) in (2, 3) \
                and int(getattr(msg, "mission_type", 0) or 0) == MISSION_TYPE_MISSION \
                and self.missions.addressed_to_us(msg):
            out = self.vehicle.guided_item(msg, now_s, ctx)      # ArduPilot's guided item: Go-to
            for ev in self.vehicle.drain_events():
                self.events.texts.append((ev.t_s, ev.text))
        else:
            out = self.missions.handle(msg, now_s)
            for text in self.missions.notices:        # an upload the vehicle refused: why, to the operator
                out += self.vehicle.statustext(text, Severity.WARNING)
                self.events.texts.append((now_s, text))
            self.missions.notices.clear()
        self._count(True)
        return out

    def _on_ftp(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        out = self.ftp.handle(msg, now_s)
        self._count(bool(out))
        return out

    def _on_vehicle(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        reply = self.vehicle.handle(msg, now_s, ctx)
        out = list(reply)
        if msg.get_type() == "HEARTBEAT" and int(msg.type) == mavlink.MAV_TYPE_GCS \
                and msg.get_srcSystem() not in self._gcs_seen:
            self._gcs_seen.add(msg.get_srcSystem())     # a new ground station: tell it who we are
            out.append(self.autopilot_version())
        if reply.deferred is not None:
            out += self._deferred(reply.deferred, now_s, state)
        if (first := self.vehicle.take_mission_start()) is not None:
            out += self.missions.set_current(first)      # MISSION_START: AUTO from that item
        self._count(reply.handled)
        for ev in self.vehicle.drain_events():
            self.events.texts.append((ev.t_s, ev.text))
        return out

    def _count(self, handled: bool) -> None:
        self.stats["handled" if handled else "ignored"] += 1

    def _deferred(self, d, now_s: float, state: VehicleState) -> list:
        cmd = d.command
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = self._message_name(d.params[0])
            interval_us = d.params[1]
            if name is None:
                return [self.vehicle.command_ack(d, MavResult.UNSUPPORTED)]
            if not (math.isfinite(interval_us) and (interval_us >= 0 or interval_us == -1)):
                return [self.vehicle.command_ack(d, MavResult.DENIED)]   # only -1 (stop), 0 (default), > 0 us
            if interval_us == -1:
                rate = 0.0                                    # -1: stop the stream
            elif interval_us > 0:
                rate = 1e6 / interval_us
            else:
                rate = getattr(TelemetryRates(), name, 0.0)   # 0: the default rate
            ok = self.telemetry.set_rate(name, rate)
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED if ok else MavResult.DENIED)]
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            result, msg = self.requested_message(self._message_name(d.params[0]), now_s, state, d.params[1])
            return [self.vehicle.command_ack(d, result)] + ([msg] if msg is not None else [])
        if cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if d.params[0] != 1.0:
                return [self.vehicle.command_ack(d, MavResult.DENIED)]
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED), self.autopilot_version()]
        if cmd == mavlink.MAV_CMD_GET_HOME_POSITION:
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED), self.home_position(now_s)]
        if cmd == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = d.params[0]
            index = self.missions.numbering.index(int(seq), len(self.missions.mission)) \
                if math.isfinite(seq) and seq == int(seq) else None
            if index is None:
                return [self.vehicle.command_ack(d, MavResult.FAILED)]
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED)] + self.missions.set_current(index)
        return [self.vehicle.command_ack(d, MavResult.UNSUPPORTED)]

    def requested_message(self, name: str | None, now_s: float, state: VehicleState,
                          param2: float = 0.0) -> tuple[MavResult, Any]:
        """MAV_CMD_REQUEST_MESSAGE: (ACCEPTED, the message); TEMPORARILY_REJECTED for a stream
        whose data is not there yet (a position before the first fix); UNSUPPORTED for a
        message this vehicle does not send. MESSAGE_INTERVAL tells the interval of the
        stream named by ``param2`` (-1: off)."""
        if name == "HOME_POSITION":
            return MavResult.ACCEPTED, self.home_position(now_s)
        if name == "AUTOPILOT_VERSION":
            return MavResult.ACCEPTED, self.autopilot_version()
        if name == "MISSION_CURRENT":
            return MavResult.ACCEPTED, self.mission_current()
        if name == "MESSAGE_INTERVAL":
            of = self._message_name(param2)
            if of not in self.telemetry.rates:
                return MavResult.UNSUPPORTED, None
            rate = self.telemetry.rates[of]
            return MavResult.ACCEPTED, self.mav.message_interval_encode(int(param2), int(round(1e6 / rate))
                                                                        if rate > 0 else -1)
        if name not in self.telemetry.rates:
            return MavResult.UNSUPPORTED, None
        msg = self.telemetry.build(name, now_s, state)
        return (MavResult.TEMPORARILY_REJECTED, None) if msg is None else (MavResult.ACCEPTED, msg)

    def autopilot_version(self):
        return identity.autopilot_version(self.mav, self.uid)

    def _message_name(self, msg_id: float) -> str | None:
        try:
            return mavlink.mavlink_map[int(msg_id)].msgname
        except (KeyError, ValueError, OverflowError):
            return None

    def home_position(self, now_s: float):
        return home_position(self.mav, self.vehicle.home_point, now_s)

    # -- every step -------------------------------------------------------------------------

    def poll(self, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        """Streams due, paced parameter lists, mission retries, failsafe texts."""
        state.home = self.vehicle.home_point
        out = self.telemetry.due(now_s, state)
        if now_s >= self._next_mission_current:       # MISSION_CURRENT at 1 Hz
            self._next_mission_current = now_s + 1.0
            out.append(self.mission_current())
        out += self.param_service.poll(now_s)
        out += self.missions.poll(now_s)
        out += self.ftp.poll(now_s)
        out += self.vehicle.poll(now_s, ctx)
        for ev in self.vehicle.drain_events():
            self.events.texts.append((ev.t_s, ev.text))
        return out + self._tell_home(now_s)

    def progress(self, seq: int | None, reached: Sequence[int] = (), complete: bool = False) -> list:
        """Mission progress, every step: ``seq`` the item being executed (None when AUTO is not
        executing the mission), ``reached`` the items reached since the last call, ``complete``
        the mission is done. MISSION_ITEM_REACHED for each, then MISSION_CURRENT when the item,
        the mission state or the mission mode changed."""
        out = [self.missions.reached_message(r) for r in reached]
        if seq is not None:
            self._mission_started = True
        in_auto = self.vehicle.mode == "AUTO"
        if complete:
            state = mp.MISSION_STATE_COMPLETE
        elif seq is not None:
            state = mp.MISSION_STATE_ACTIVE
        else:
            state = mp.MISSION_STATE_PAUSED if self._mission_started else mp.MISSION_STATE_NOT_STARTED
        progress = (state, mp.MISSION_MODE_ACTIVE if in_auto else mp.MISSION_MODE_SUSPENDED)
        moved = self.missions.note_progress(seq) if seq is not None else []
        if moved or progress != self.missions.progress:
            self.missions.progress = progress
            out.append(self.missions.current_message())
        return out

    def mission_current(self):
        return self.missions.current_message()

    def drain_events(self) -> StationEvents:
        ev, self.events = self.events, StationEvents()
        return ev

    def text(self, text: str, severity: int = Severity.INFO) -> list:
        """STATUSTEXT messages for an autopilot event (e.g. 'Mission Complete')."""
        return self.vehicle.statustext(text, severity)
