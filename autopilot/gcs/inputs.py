"""The operator's inputs: manual sticks (MANUAL_CONTROL, RC_CHANNELS_OVERRIDE) and guided
position targets (SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT). Pure; the frames, axes,
channels and timeouts: ``docs/vehicle.md``.

``ManualInputs`` keeps the surge and yaw demands, each in [-1, 1] with its own timeout
(RC channels through their ``RCn_MIN/TRIM/MAX`` calibration, ``rc_input.RcChannel``), and the
position of the mode switch (``MODE_CH``); ``target_from(msg, ctx, home, ned_from_geodetic)``
turns a setpoint into a NED (x, y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from autopilot.mavlink.enums import INT16_MAX, mavlink
from autopilot.mavlink.mission_items import GLOBAL_FRAMES
from autopilot.params.rc_input import RcChannel, mode_switch_position

#: RC_CHANNELS_OVERRIDE: 0 releases a channel, UINT16_MAX leaves it as it is
RC_RELEASE = 0
RC_IGNORE = 2 ** 16 - 1
TYPEMASK_XY_IGNORE = mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
#: LOCAL_NED and the deprecated BODY_NED ("same as LOCAL_NED for positions")
LOCAL_ABSOLUTE_FRAMES = frozenset({mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_NED})
LOCAL_OFFSET_FRAMES = frozenset({mavlink.MAV_FRAME_LOCAL_OFFSET_NED})
BODY_OFFSET_FRAMES = frozenset({mavlink.MAV_FRAME_BODY_OFFSET_NED, mavlink.MAV_FRAME_BODY_FRD})
MANUAL_AXES = frozenset({"x", "y", "z", "r"})
#: a channel without its own calibration: 1000 / 1500 / 2000 us
DEFAULT_CALIBRATION = RcChannel()


@dataclass
class _Axis:
    value: float | None = None
    t_s: float = -math.inf


class ManualInputs:
    """Surge and yaw demands from the sticks. ``axes``: the MANUAL_CONTROL fields of surge
    and yaw; ``rc_channels``: the throttle and steering channels; ``timeout_s``: an axis
    not updated for this long demands 0; ``calibration``: per channel number, its
    ``RcChannel`` (others: ``DEFAULT_CALIBRATION``); ``mode_channel``: the mode switch's
    channel (0: none)."""

    def __init__(self, timeout_s: float = 1.0, axes: tuple[str, str] = ("x", "r"),
                 rc_channels: tuple[int, int] = (3, 1)) -> None:
        if len(axes) != 2 or not set(axes) <= MANUAL_AXES:
            raise ValueError(f"manual_axes must be two of x, y, z, r (surge, yaw), got {axes!r}")
        if len(rc_channels) != 2 or not all(isinstance(c, int) and 1 <= c <= 18 for c in rc_channels):
            raise ValueError(f"rc_channels must be two channel numbers 1..18 (throttle, steering), got {rc_channels!r}")
        self.timeout_s = float(timeout_s)
        self.axes = tuple(axes)
        self.rc_channels = tuple(rc_channels)
        self.calibration: dict[int, RcChannel] = {}
        self.mode_channel = 0
        self._switch: int | None = None       # the mode switch's last position
        self._surge = _Axis()
        self._yaw = _Axis()
        self._lost = False

    def on_manual_control(self, msg: Any, now_s: float) -> None:
        for axis, field in zip((self._surge, self._yaw), self.axes):
            raw = int(getattr(msg, field))
            if raw == INT16_MAX:
                continue
            self._set(axis, _clip(raw / 1000.0), now_s)

    def on_rc_override(self, msg: Any, now_s: float) -> int | None:
        """Take the sticks; returns the mode switch's new position (0..5) when it moved
        (also its first valid reading), else None."""
        for axis, chan in zip((self._surge, self._yaw), self.rc_channels):
            raw = int(getattr(msg, f"chan{chan}_raw", RC_IGNORE))
            if raw == RC_IGNORE:
                continue
            if raw == RC_RELEASE:
                axis.value, axis.t_s = None, now_s
                continue
            self._set(axis, self.calibration.get(chan, DEFAULT_CALIBRATION).normalised(raw), now_s)
        if not self.mode_channel:
            return None
        position = mode_switch_position(int(getattr(msg, f"chan{self.mode_channel}_raw", RC_IGNORE)))
        if position is None or position == self._switch:
            return None
        self._switch = position
        return position

    def demand(self, now_s: float) -> tuple[float, float]:
        """(surge, yaw) in [-1, 1]; 0 for an axis released or timed out. Yaw + to starboard."""
        return (self._value(self._surge, now_s), self._value(self._yaw, now_s))

    def active(self, now_s: float) -> bool:
        """True while at least one axis has a fresh, unreleased value."""
        return self._fresh(self._surge, now_s) or self._fresh(self._yaw, now_s)

    def expire(self, now_s: float) -> bool:
        """Drop timed-out axes; True once per loss, when the last fresh axis timed out."""
        expired = False
        for axis in (self._surge, self._yaw):
            if axis.value is not None and now_s - axis.t_s > self.timeout_s:
                axis.value = None
                expired = True
        if expired and not self.active(now_s) and not self._lost:
            self._lost = True
            return True
        return False

    def _set(self, axis: _Axis, value: float, now_s: float) -> None:
        axis.value, axis.t_s = value, now_s
        self._lost = False

    def _fresh(self, axis: _Axis, now_s: float) -> bool:
        return axis.value is not None and now_s - axis.t_s <= self.timeout_s

    def _value(self, axis: _Axis, now_s: float) -> float:
        return axis.value if self._fresh(axis, now_s) else 0.0  # type: ignore[return-value]


def target_from(msg: Any, ctx: Any, home: Any,
                ned_from_geodetic: Callable) -> tuple[tuple[float, float] | None, str | None]:
    """(target, None); or (None, reason) for a position that cannot be used; or (None,
    None) when the message carries no position (x or y ignored)."""
    if int(msg.type_mask) & TYPEMASK_XY_IGNORE:
        return None, None
    frame = int(msg.coordinate_frame)
    if msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT":
        if frame not in GLOBAL_FRAMES:
            return None, f"frame {frame} not supported"
        return global_xy(msg.lat_int / 1e7, msg.lon_int / 1e7, home, ned_from_geodetic)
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


def global_xy(lat_deg: float, lon_deg: float, home: Any,
              ned_from_geodetic: Callable) -> tuple[tuple[float, float] | None, str | None]:
    """A latitude / longitude as NED (x, y) at ``home`` (the origin): ((x, y), None), or
    (None, reason) without a home or for a position off the globe."""
    if home is None:
        return None, "no home for global targets"
    if not (math.isfinite(lat_deg) and abs(lat_deg) <= 90.0 and math.isfinite(lon_deg) and abs(lon_deg) <= 180.0):
        return None, "lat/lon out of range"
    try:
        n, e, _ = ned_from_geodetic(lat_deg, lon_deg, home.h0_m, home)
    except ValueError:
        return None, "lat/lon not convertible"
    return (float(n), float(e)), None


def _clip(x: float) -> float:
    return max(-1.0, min(1.0, float(x)))
