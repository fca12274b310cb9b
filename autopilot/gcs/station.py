"""The ground-station link's services in one place: a pure router over the cores.

``GroundStation`` is fed every message received on the ground-station link and the time,
and returns the messages to send. It routes to

- ``params.ParamService``  (PARAM_*),
- ``mission_protocol.MissionService`` (MISSION_*),
- ``vehicle.VehicleModes`` (commands, modes, arming, manual input, guided targets, GCS heartbeats),
- ``telemetry.Telemetry`` (the streams, MAV_CMD_SET_MESSAGE_INTERVAL / REQUEST_MESSAGE,
  HOME_POSITION for MAV_CMD_GET_HOME_POSITION),

and answers the commands ``VehicleModes`` defers to it (message intervals and requests,
home, the current mission item). It holds no socket and reads no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from core.geodesy import Home

from .mission_items import DEFAULT_MAX_SPEED_MPS
from .mission_protocol import MissionService
from .params import ParamService, ParamServiceConfig, ParamTable
from .telemetry import Telemetry, TelemetryRates, VehicleState
from .vehicle import (MAV_CMD_DO_SET_MISSION_CURRENT, MAV_CMD_GET_HOME_POSITION, MAV_CMD_REQUEST_MESSAGE,
                      MAV_CMD_SET_MESSAGE_INTERVAL, MavResult, Severity, VehicleContext, VehicleModes)


#: missions the vehicle stores (MISSION_COUNT above this: MAV_MISSION_NO_SPACE; a mission
#: file above it is refused at start)
MAX_MISSION_ITEMS = 500


@dataclass
class StationEvents:
    """What happened since the last drain, for logs and recordings."""

    texts: list[tuple[float, str]] = field(default_factory=list)
    params_changed: bool = False
    mission_changed: bool = False


class GroundStation:
    def __init__(self, mav: Any, home: Home, params: ParamTable, *, rates: TelemetryRates | None = None,
                 max_mission_items: int = MAX_MISSION_ITEMS, max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, mission=(),
                 **vehicle_kw: Any) -> None:
        self.mav = mav
        self.home = home
        self.params = params
        self.param_service = ParamService(params, mav, ParamServiceConfig(system_id=1, component_id=1))
        self.missions = MissionService(mav, mission=mission, max_items=max_mission_items, max_speed_mps=max_speed_mps)
        self.vehicle = VehicleModes(mav, home=home, **vehicle_kw)
        self.telemetry = Telemetry(mav, home, rates)
        self.events = StationEvents()
        self._mission_changes = self.missions.changed
        self._mission_installs = self.missions.installs
        self.stats = {"handled": 0, "ignored": 0}
        self._next_mission_current = 0.0

    # -- incoming ---------------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        out = self._handle(msg, now_s, ctx, state)
        self._note_mission_change(now_s)
        return out

    def _note_mission_change(self, now_s: float) -> None:
        """Whatever path changed the mission or its current item (upload, clear, MISSION_SET_CURRENT,
        DO_SET_MISSION_CURRENT, MISSION_START), the pilot hears of it once."""
        if self.missions.changed == self._mission_changes:
            return
        self._mission_changes = self.missions.changed
        self.events.mission_changed = True
        if self.missions.installs != self._mission_installs:
            self._mission_installs = self.missions.installs
            self.events.texts.append((now_s, f"mission of {len(self.missions.mission)} items accepted"))
        else:
            self.events.texts.append((now_s, f"mission continues at item {self.missions.current_seq}"))

    def _handle(self, msg: Any, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        kind = msg.get_type()
        out: list = []
        if kind.startswith("PARAM_"):
            resp = self.param_service.handle(msg)
            out += resp.messages
            if resp.notice:
                out += self.vehicle.statustext(resp.notice, Severity.WARNING)
                self.events.texts.append((now_s, resp.notice))
            if resp.set_result is not None and resp.set_result.ok:
                self.events.params_changed = True
            self._count(resp.handled)
            return out
        if kind.startswith("MISSION_"):
            out += self.missions.handle(msg, now_s)
            self._count(True)
            return out
        reply = self.vehicle.handle(msg, now_s, ctx)
        out += list(reply)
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
        if cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
            name = self._message_name(d.params[0])
            interval_us = d.params[1]
            if name is None:
                return [self.vehicle.command_ack(d, MavResult.UNSUPPORTED)]
            if interval_us == -1:
                rate = 0.0                                    # -1: stop the stream
            elif interval_us > 0:
                rate = 1e6 / interval_us
            else:
                rate = getattr(TelemetryRates(), name, 0.0)   # 0: the default rate
            ok = self.telemetry.set_rate(name, rate)
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED if ok else MavResult.DENIED)]
        if cmd == MAV_CMD_REQUEST_MESSAGE:
            name = self._message_name(d.params[0])
            if name == "HOME_POSITION":
                return [self.vehicle.command_ack(d, MavResult.ACCEPTED), self.home_position(now_s)]
            msg = self.telemetry.build(name, now_s, state) if name else None
            if msg is None:
                return [self.vehicle.command_ack(d, MavResult.UNSUPPORTED if name is None else MavResult.TEMPORARILY_REJECTED)]
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED), msg]
        if cmd == MAV_CMD_GET_HOME_POSITION:
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED), self.home_position(now_s)]
        if cmd == MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = d.params[0]
            if not (math.isfinite(seq) and seq == int(seq) and 0 <= seq < len(self.missions.mission)):
                return [self.vehicle.command_ack(d, MavResult.FAILED)]
            return [self.vehicle.command_ack(d, MavResult.ACCEPTED)] + self.missions.set_current(int(seq))
        return [self.vehicle.command_ack(d, MavResult.UNSUPPORTED)]

    def _message_name(self, msg_id: float) -> str | None:
        from pymavlink.dialects.v20 import ardupilotmega as dialect

        try:
            return dialect.mavlink_map[int(msg_id)].msgname
        except (KeyError, ValueError, OverflowError):
            return None

    def home_position(self, now_s: float):
        h = self.home
        return self.mav.home_position_encode(int(round(h.lat0_deg * 1e7)), int(round(h.lon0_deg * 1e7)),
                                             int(round(h.h0_m * 1000)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                             0.0, 0.0, 0.0, int(now_s * 1e6))

    # -- every step -------------------------------------------------------------------------

    def poll(self, now_s: float, ctx: VehicleContext, state: VehicleState) -> list:
        """Streams due, paced parameter lists, mission retries, failsafe texts."""
        out = self.telemetry.due(now_s, state)
        if now_s >= self._next_mission_current:       # MISSION_CURRENT at 1 Hz
            self._next_mission_current = now_s + 1.0
            out.append(self.missions.current_message())
        out += self.param_service.poll(now_s)
        out += self.missions.poll(now_s)
        out += self.vehicle.poll(now_s, ctx)
        for ev in self.vehicle.drain_events():
            self.events.texts.append((ev.t_s, ev.text))
        return out

    def progress(self, seq: int | None) -> list:
        """The autopilot is executing mission item ``seq``: MISSION_CURRENT when it changes."""
        return self.missions.note_progress(seq) if seq is not None else []

    def drain_events(self) -> StationEvents:
        ev, self.events = self.events, StationEvents()
        return ev

    def text(self, text: str, severity: int = 6) -> list:
        """STATUSTEXT messages for an autopilot event (e.g. 'Mission Complete')."""
        return self.vehicle.statustext(text, severity)
