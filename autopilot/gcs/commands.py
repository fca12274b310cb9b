"""The MAV_CMDs the vehicle executes, one registration each (``@command(MAV_CMD_...)``).

``VehicleCommands`` is a part of ``VehicleModes`` (a mixin on its state): each handler takes
the command's seven parameters (a ``CommandArgs``: a tuple with the COMMAND_INT's
``frame``, None for COMMAND_LONG), the time, the context and the sender and returns the
MAV_RESULT and the refusal texts (each sent as a STATUSTEXT). ``COMMANDS`` maps a command
to its handler's name; a command that is neither here nor deferred gets UNSUPPORTED. What
each command means and answers: ``docs/vehicle.md``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

from autopilot.modes import mode as find_mode

from .arming import FORCE_MAGIC, arming_result
from .context import VehicleContext
from .home import home_at, home_from_geodetic
from autopilot.mavlink.enums import MavResult, Severity, mavlink
from autopilot.mavlink.mission_items import GLOBAL_FRAMES


#: MAV_CMD -> the name of its ``VehicleCommands`` method
COMMANDS: dict[int, str] = {}
#: MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: a Go-to may switch to GUIDED
REPOSITION_CHANGE_MODE = mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE


class CommandArgs(tuple):
    """A command's param1..param7 (for COMMAND_INT: param1..4, x, y, z) and ``frame``
    (COMMAND_INT's; None for COMMAND_LONG)."""

    frame: int | None

    def __new__(cls, params, frame: int | None = None):
        self = super().__new__(cls, params)
        self.frame = frame
        return self

    def lat_lon(self) -> tuple[float, float] | None:
        """Params 5 and 6 as latitude / longitude [deg]: COMMAND_LONG carries degrees,
        COMMAND_INT degE7 in a global frame; None for another frame."""
        if self.frame is None:
            return self[4], self[5]
        if self.frame in GLOBAL_FRAMES:
            return self[4] / 1e7, self[5] / 1e7
        return None


def command(cmd: int) -> Callable:
    """Register the decorated method as the handler of ``cmd``."""
    def register(fn: Callable) -> Callable:
        if cmd in COMMANDS:
            raise ValueError(f"MAV_CMD {cmd} registered twice")
        COMMANDS[cmd] = fn.__name__
        return fn
    return register


class VehicleCommands:
    """The command handlers of ``VehicleModes`` (they work on its state)."""

    @command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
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
                return arming_result(fails), [f"PreArm: {why}" for _, why in fails]
        self._armed = True
        find_mode(self._mode).on_arm(self, ctx)
        if force:
            self._event(now_s, f"Armed by {who} (forced: pre-arm checks skipped)", Severity.WARNING)
        else:
            self._event(now_s, f"Armed by {who}", Severity.INFO)
        return MavResult.ACCEPTED, []

    @command(mavlink.MAV_CMD_DO_SET_MODE)
    def _cmd_set_mode(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        return self._request_mode(p[0], p[1], now_s, ctx, src, sub_mode=p[2])

    @command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    def _cmd_rtl(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        return self._change_mode("RTL", now_s, ctx, reason=f"GCS {src[0]} (return to launch)")

    @command(mavlink.MAV_CMD_MISSION_START)
    def _cmd_mission_start(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        first = p[0]
        if not (math.isfinite(first) and first == int(first) and first >= 0):
            return MavResult.DENIED, [f"Mission start: first item {first:g} invalid"]
        seq = int(first)
        # the first item as the wire counts it (``mission_numbering``: with home at 0, 0 and 1 are the first)
        first = self.mission_numbering.index(seq, ctx.mission_count if ctx.mission_count is not None else seq + 1)
        if first is None:
            return MavResult.DENIED, [f"Mission start: item {seq} not in mission of {ctx.mission_count}"]
        ctx = dataclasses.replace(ctx, start_seq=first)     # the geofence checks the mission from there
        refusal = find_mode("AUTO").entry_refusal(ctx)
        if refusal is not None:
            return refusal[0], [f"Mission start: {refusal[1]}"]
        self._change_mode("AUTO", now_s, ctx, reason=f"GCS {src[0]} (mission start)")
        self._mission_start = first
        self._event(now_s, f"Mission start from item {self.mission_numbering.wire(first)}", Severity.INFO)
        return MavResult.ACCEPTED, []

    @command(mavlink.MAV_CMD_CONDITION_YAW)
    def _cmd_condition_yaw(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        """The heading kept on station (HOLD, or GUIDED/RTL at the goal) until the mode changes:
        param1 the angle [deg], param3 the direction of a relative one (-1 to port, 1 to
        starboard), param4 0 absolute, 1 relative to the heading now (param2, the rate, is
        the controller's)."""
        angle, direction, relative = p[0], p[2], p[3]
        if self._mode not in ("HOLD", "GUIDED", "RTL"):
            return MavResult.FAILED, [f"Yaw: not used in {self._mode}"]
        if not (math.isfinite(angle) and 0.0 <= angle <= 360.0) or relative not in (0.0, 1.0):
            return MavResult.DENIED, [f"Yaw: angle {angle:g} deg not in [0, 360] or param4 {relative:g} not 0/1"]
        if relative == 1.0:
            if not math.isfinite(ctx.psi_rad):
                return MavResult.TEMPORARILY_REJECTED, ["Yaw: no heading yet for a relative angle"]
            heading = ctx.psi_rad + math.radians(angle) * (-1.0 if direction == -1.0 else 1.0)
        else:
            heading = math.radians(angle)
        self.station_heading_rad = math.atan2(math.sin(heading), math.cos(heading))
        self._event(now_s, f"Yaw: heading {math.degrees(self.station_heading_rad) % 360.0:.1f} deg on station",
                    Severity.INFO)
        return MavResult.ACCEPTED, []

    @command(mavlink.MAV_CMD_DO_CHANGE_SPEED)
    def _cmd_change_speed(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        kind, speed, relative = p[0], p[1], p[3]
        if kind not in (0.0, 1.0):
            return MavResult.DENIED, [f"Speed: type {kind:g} not supported (0 or 1)"]
        if not (relative == 0.0 or math.isnan(relative)):
            return MavResult.DENIED, ["Speed: only absolute speeds are supported"]
        if not (speed in (-1.0, -2.0) or (math.isfinite(speed) and 0.0 < speed <= self.max_speed_mps)):
            return MavResult.DENIED, [f"Speed: {speed:g} m/s not in (0, {self.max_speed_mps:g}]"]
        if not find_mode(self._mode).uses_speed:
            return MavResult.FAILED, [f"Speed: not used in {self._mode}"]
        if speed == -1.0:
            return MavResult.ACCEPTED, []
        new = None if speed == -2.0 else float(speed)
        if new != self.speed_mps:
            self.speed_mps = new
            self.speed_changes += 1
        self._event(now_s, "Speed: default" if new is None else f"Speed: {new:g} m/s", Severity.INFO)
        return MavResult.ACCEPTED, []

    @command(mavlink.MAV_CMD_DO_SET_HOME)
    def _cmd_set_home(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        """p1 1: home at the boat's position; 0: at p5/p6 (lat/lon), p7 altitude (NaN: the
        origin's) -- QGroundControl's "Set Home Here", MAVProxy's ``setHome``."""
        if self.home is None:
            return MavResult.DENIED, ["Set home: no origin to convert home at"]
        if p[0] == 1.0:
            if ctx.position is None:
                return MavResult.TEMPORARILY_REJECTED, ["Set home: position not known"]
            point = home_at(self.home, *ctx.position)
        elif p[0] == 0.0:
            latlon = p.lat_lon()
            if latlon is None:
                return MavResult.DENIED, [f"Set home: frame {p.frame} not supported"]
            point, why = home_from_geodetic(self.home, latlon[0], latlon[1], p[6])
            if point is None:
                return MavResult.DENIED, [f"Set home: {why}"]
        else:
            return MavResult.DENIED, [f"Set home: param1 {p[0]:g} must be 0 or 1"]
        self.set_home(point, now_s, f"GCS {src[0]}")
        return MavResult.ACCEPTED, []

    @command(mavlink.MAV_CMD_DO_REPOSITION)
    def _cmd_reposition(self, p: tuple, now_s: float, ctx: VehicleContext, src: tuple[int, int]):
        """Go-to: p5/p6 the goal (lat/lon; COMMAND_INT in a global frame), p1 ground speed
        (> 0; -1 or NaN: default), p2 flags (CHANGE_MODE: switch to GUIDED); p3 (loiter
        radius) and p4 (yaw) do not apply to a boat; the altitude is ignored."""
        latlon = p.lat_lon()
        if latlon is None:
            return MavResult.DENIED, [f"Go-to: frame {p.frame} not supported (a global frame)"]
        target, why = self._global_target(*latlon)
        if target is None:
            return MavResult.DENIED, [f"Go-to: {why}"]
        flags, speed = p[1], p[0]
        change_mode = math.isfinite(flags) and flags >= 0 and bool(int(flags) & REPOSITION_CHANGE_MODE)
        if math.isfinite(speed) and speed > 0.0:
            if speed > self.max_speed_mps:
                return MavResult.DENIED, [f"Go-to: speed {speed:g} m/s not in (0, {self.max_speed_mps:g}]"]
        else:
            speed = None
        return self.go_to(target, now_s, ctx, change_mode=change_mode, who=f"GCS {src[0]}", speed_mps=speed)
