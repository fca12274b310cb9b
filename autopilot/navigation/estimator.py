"""Received MAVLink navigation messages into the controller's ``Measurement``. Pure core:
no sockets, no clock (the caller passes its monotonic time ``now_s``), no pymavlink import
(messages are read by duck typing: ``get_type()`` and attributes).

Sources, the latest accepted message of each:

* ``GLOBAL_POSITION_INT``: ``lat, lon`` [1e-7 deg] and ``alt`` [mm] to the local NED
  position at ``home`` with the exact WGS-84 conversion (``core.geodesy``), so
  ``x_m = n``, ``y_m = e``; ``vx, vy`` [cm/s] the NED velocity. (``alt`` must be in the
  vertical datum of ``home.h0_m``; a datum offset ``dh`` shifts x, y by only
  ``dh * s / R``.)
* ``ATTITUDE``: ``psi_rad = yaw`` wrapped into (-pi, pi], ``r_radps = yawspeed``.
* ``HIGHRES_IMU``: ``yacc`` (body, starboard) less the accelerometer calibration's
  ``INS_ACCOFFS_Y`` (``accel_offsets_mps2``; the x and z offsets calibrate axes nothing here
  uses) and ``zgyro``.

Derived (body-frame velocity by rotating the NED velocity with the ATTITUDE heading)::

    u = vx cos psi + vy sin psi
    v = -vx sin psi + vy cos psi
    v_dot = a_y - u r                      (errata row 8; a_y = yacc, r = zgyro of the
                                            same IMU sample, u from the latest fix)

``measurement`` returns ``None`` until a position, an attitude and (unless
``require_imu=False``, then ``v_dot = 0``) an IMU sample have been accepted, and while the
data is older than ``max_age_s``. ``age_s`` is the age, in the caller's clock, of the
complete navigation data: ``now - min(receive time of the latest of each required
message)``, i.e. of its stalest part; ``inf`` while incomplete. The failsafe watches it.

Rejections, counted in ``stats`` (never raised): ``nonfinite`` (a NaN/inf or non-numeric
field), ``out_of_range`` (lat/lon outside the globe, position farther than
``max_range_m`` from home -- this catches the (0, 0) "no fix" position --, speed above
``max_speed_mps``, |yaw| > 2 pi, rates or accelerations beyond the limits),
``out_of_order`` (a time stamp older than the last accepted one of that message, by less
than ``reorder_window_s``; older by more is taken as a sender reboot, counted in
``time_reset`` and accepted), ``foreign`` (not from ``source``), ``ignored`` (other
message types, BAD_DATA, non-messages), ``bad_time`` (non-finite ``now_s``),
``malformed`` (missing fields or anything else unexpected). Accepted messages are counted
in ``position``, ``attitude``, ``imu``.

With a ``trust`` (``navigation.trust.NavTrust``), the source is its ``limits.source``
and a message of the source is also rejected as ``unsigned``, ``future``,
``stale_stamp``, ``jump`` or ``frozen`` (that module); its ``SYSTEM_TIME`` (the source's
clock) and ``GPS_RAW_INT`` (its reported accuracy) are taken as side information.
"""

from __future__ import annotations

from core.native import mypyc_attr

import math
from typing import Any, NamedTuple

from core.angles import wrap_pi
from core.fields import is_number
from core.interface import Measurement
from core.geodesy import Home, ned_from_geodetic

from .trust import REASONS as TRUST_REASONS
from .trust import NavTrust

_TAU = 2.0 * math.pi


class _Reject(Exception):
    """Internal: the message is rejected for the reason named by ``args[0]`` (a stats key)."""


# the latest accepted sample of each source (immutable records; tuples for speed)
class _Position(NamedTuple):
    n_m: float
    e_m: float
    d_m: float
    vn_mps: float
    ve_mps: float
    t_rx_s: float


class _Attitude(NamedTuple):
    psi_rad: float
    r_radps: float
    t_rx_s: float


class _Imu(NamedTuple):
    ay_mps2: float
    r_radps: float
    t_rx_s: float


_isfinite = math.isfinite


def _num(msg: Any, name: str) -> float:
    """A finite numeric field of ``msg`` (bools and non-numbers are rejected)."""
    try:
        val = getattr(msg, name)
    except Exception as exc:  # noqa: BLE001 - a broken attribute is a malformed message
        raise _Reject("malformed") from exc
    tp = type(val)
    if tp is float or tp is int:  # the common case, before the slower ABC check
        if _isfinite(val):
            return float(val)
        raise _Reject("nonfinite")
    if not is_number(val):
        raise _Reject("nonfinite" if val is None or isinstance(val, (str, bytes)) else "malformed")
    x = float(val)
    if not math.isfinite(x):
        raise _Reject("nonfinite")
    return x


#: the messages the autopilot reads from its navigation source (the estimator's, the
#: ``SYSTEM_TIME`` lockstep clock, ``GPS_RAW_INT`` passed on to the ground station); the
#: navigation link decodes only these and the source's ``HEARTBEAT`` (input all the same:
#: the source-silence failsafe)
MESSAGES = ("GLOBAL_POSITION_INT", "ATTITUDE", "HIGHRES_IMU", "SYSTEM_TIME", "GPS_RAW_INT")


def is_foreign(msg: Any, source: tuple[int, int] | None, trust: NavTrust | None) -> bool:
    """True if ``msg`` is not from ``source`` (a ``trust`` notes the sender); False without a
    source. A message without a sender is malformed (``_Reject``)."""
    if source is None:
        return False
    try:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
    except Exception:  # noqa: BLE001
        raise _Reject("malformed") from None
    if src == source:
        return False
    if trust is not None:
        trust.foreign_senders.add(src)
    return True


@mypyc_attr(allow_interpreted_subclasses=True)   # a test's reference copy subclasses it
class NavEstimator:
    """State machine from received navigation messages to ``Measurement`` (module doc)."""

    def __init__(self, home: Any, *, max_age_s: float = 1.0, require_imu: bool = True,
                 max_range_m: float = 1.0e5, max_speed_mps: float = 100.0,
                 max_yaw_rate_radps: float = 20.0, max_accel_mps2: float = 160.0,
                 reorder_window_s: float = 5.0, source: tuple[int, int] | None = None,
                 extrapolate: bool = False, trust: NavTrust | None = None,
                 accel_offsets_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        #: carry position and heading from their fix to ``now_s`` and take the yaw rate
        #: from the fresher of ATTITUDE and the IMU gyro (``measurement``)
        self.extrapolate = bool(extrapolate)
        if not isinstance(home, Home):
            raise ValueError(f"navigation: home must be a Home, got {home!r}")
        for name, val in (("max_age_s", max_age_s), ("max_range_m", max_range_m),
                          ("max_speed_mps", max_speed_mps), ("max_yaw_rate_radps", max_yaw_rate_radps),
                          ("max_accel_mps2", max_accel_mps2), ("reorder_window_s", reorder_window_s)):
            if not (isinstance(val, (int, float)) and val > 0.0):
                raise ValueError(f"navigation: {name} must be > 0, got {val!r}")
        self.home: Home = home
        self.max_age_s = float(max_age_s)
        self.require_imu = bool(require_imu)
        self.max_range_m = float(max_range_m)
        self.max_speed_mps = float(max_speed_mps)
        self.max_yaw_rate_radps = float(max_yaw_rate_radps)
        self.max_accel_mps2 = float(max_accel_mps2)
        self.reorder_window_s = float(reorder_window_s)
        #: the accelerometer's calibration (``INS_ACCOFFS_X/Y/Z``), subtracted from HIGHRES_IMU's
        #: acceleration before use (only the sway axis, y, is used: v_dot)
        self.accel_offsets_mps2 = accel_offsets_mps2
        if trust is not None and source is not None:
            raise ValueError("navigation: give the source in the trust's limits, not both")
        self.trust = trust
        if trust is not None:
            source = trust.limits.source
        self.source: tuple[int, int] | None = (int(source[0]), int(source[1])) if source is not None else None
        self._handlers = {"GLOBAL_POSITION_INT": self._on_position, "ATTITUDE": self._on_attitude,
                          "HIGHRES_IMU": self._on_imu}
        if trust is not None:
            self._handlers.update(SYSTEM_TIME=self._on_clock, GPS_RAW_INT=self._on_accuracy)
        self.reset()

    def reset(self) -> None:
        """Forget all navigation data and zero the counters."""
        self._pos: _Position | None = None
        self._att: _Attitude | None = None
        self._imu: _Imu | None = None
        self._stamp_s: dict[str, float] = {}
        self.stats: dict[str, int] = {k: 0 for k in ("position", "attitude", "imu", "ignored", "nonfinite",
                                     "out_of_range", "out_of_order", "time_reset", "foreign",
                                     "bad_time", "malformed", *TRUST_REASONS)}

    # -- input ---------------------------------------------------------------------------

    def feed(self, msg: Any, now_s: Any, from_source: bool = False) -> bool:
        """Take one received message at the caller's time ``now_s``; True if it was used.
        ``from_source``: the caller has found it is the source's (``is_foreign`` false).

        Never raises: whatever ``msg`` (or ``now_s``) is, a rejection only increments a
        counter. (``home`` and ``now_s`` are typed ``Any`` so that the compiled build checks
        them as the pure-Python one does, with a ``ValueError`` or a count.)
        """
        try:
            if type(now_s) is not float and not is_number(now_s):
                raise _Reject("bad_time")
            if not _isfinite(now_s):
                raise _Reject("bad_time")
            try:
                kind = msg.get_type()
            except Exception:  # noqa: BLE001 - not a MAVLink message at all
                raise _Reject("ignored") from None
            handler = self._handlers.get(kind) if isinstance(kind, str) else None
            if handler is None:
                raise _Reject("ignored")
            if not from_source and self.source is not None and self.is_foreign(msg):
                raise _Reject("foreign")
            if self.trust is not None and (why := self.trust.signature_problem(msg)) is not None:
                raise _Reject(self.trust.reject(why, float(now_s)))
            handler(msg, float(now_s))
            return True
        except _Reject as rej:
            self.stats[rej.args[0]] += 1
        except Exception:  # noqa: BLE001 - e.g. a field of an absurd type deep in a conversion
            self.stats["malformed"] += 1
        return False

    def is_foreign(self, msg: Any) -> bool:
        """True if ``msg`` is not from ``source`` (a trust notes the sender); False without a source."""
        return is_foreign(msg, self.source, self.trust)

    def _check_order(self, kind: str, stamp_s: float) -> None:
        last = self._stamp_s.get(kind)
        if last is not None and stamp_s < last:
            if last - stamp_s < self.reorder_window_s:
                raise _Reject("out_of_order")
            self.stats["time_reset"] += 1

    def _on_position(self, msg: Any, now_s: float) -> None:
        stamp_s = _num(msg, "time_boot_ms") * 1e-3
        lat_e7, lon_e7, alt_mm = _num(msg, "lat"), _num(msg, "lon"), _num(msg, "alt")
        vn_mps, ve_mps = _num(msg, "vx") * 0.01, _num(msg, "vy") * 0.01
        if abs(lat_e7) > 900_000_000 or abs(lon_e7) > 1_800_000_000 or abs(alt_mm) > 1.0e8:
            raise _Reject("out_of_range")
        if math.hypot(vn_mps, ve_mps) > self.max_speed_mps:
            raise _Reject("out_of_range")
        n_m, e_m, d_m = ned_from_geodetic(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3, self.home)
        if math.hypot(n_m, e_m) > self.max_range_m:
            raise _Reject("out_of_range")
        self._check_order("position", stamp_s)
        trust = self.trust
        if trust is not None:
            why = trust.position_problem(stamp_s, now_s, n_m, e_m, int(lat_e7), int(lon_e7), vn_mps, ve_mps)
            if why is not None:
                raise _Reject(trust.reject(why, now_s))
            trust.accept_fix(stamp_s, now_s, n_m, e_m)
        self._stamp_s["position"] = stamp_s
        self._pos = _Position(n_m, e_m, d_m, vn_mps, ve_mps, now_s)
        self.stats["position"] += 1

    def _on_attitude(self, msg: Any, now_s: float) -> None:
        stamp_s = _num(msg, "time_boot_ms") * 1e-3
        yaw, yawspeed = _num(msg, "yaw"), _num(msg, "yawspeed")
        if abs(yaw) > _TAU or abs(yawspeed) > self.max_yaw_rate_radps:
            raise _Reject("out_of_range")
        self._check_order("attitude", stamp_s)
        self._trusted_stamp(stamp_s, now_s)
        self._stamp_s["attitude"] = stamp_s
        self._att = _Attitude(wrap_pi(yaw), yawspeed, now_s)
        self.stats["attitude"] += 1

    def _on_imu(self, msg: Any, now_s: float) -> None:
        stamp_s = _num(msg, "time_usec") * 1e-6
        yacc, zgyro = _num(msg, "yacc") - self.accel_offsets_mps2[1], _num(msg, "zgyro")
        if abs(yacc) > self.max_accel_mps2 or abs(zgyro) > self.max_yaw_rate_radps:
            raise _Reject("out_of_range")
        self._check_order("imu", stamp_s)
        self._trusted_stamp(stamp_s, now_s, usec=True)
        if self.trust is not None:
            self.trust.note_imu(zgyro, now_s)
        self._stamp_s["imu"] = stamp_s
        self._imu = _Imu(yacc, zgyro, now_s)
        self.stats["imu"] += 1

    def _trusted_stamp(self, stamp_s: float, now_s: float, usec: bool = False) -> None:
        if self.trust is not None and (why := self.trust.stamp_problem(stamp_s, now_s, usec)) is not None:
            raise _Reject(self.trust.reject(why, now_s))

    def _on_clock(self, msg: Any, now_s: float) -> None:
        trust = self.trust
        if trust is not None:   # registered only with a trust
            trust.note_clock(_num(msg, "time_boot_ms") * 1e-3, now_s)

    def _on_accuracy(self, msg: Any, now_s: float) -> None:
        trust = self.trust
        if trust is not None:
            trust.note_accuracy(_num(msg, "h_acc") * 1e-3)

    # -- output --------------------------------------------------------------------------

    def _complete(self) -> bool:
        return self._pos is not None and self._att is not None and (self._imu is not None or not self.require_imu)

    def age_s(self, now_s: float) -> float:
        """Age of the complete navigation data (its stalest required part); ``inf`` if incomplete."""
        pos, att, imu = self._pos, self._att, self._imu
        if pos is None or att is None:
            return math.inf
        if self.require_imu:
            if imu is None:
                return math.inf
            t_rx = min(min(pos.t_rx_s, att.t_rx_s), imu.t_rx_s)
        else:
            t_rx = min(pos.t_rx_s, att.t_rx_s)
        return max(0.0, float(now_s) - t_rx)

    def measurement(self, now_s: float) -> Measurement | None:
        """The latest complete ``Measurement``, or ``None`` if incomplete or older than ``max_age_s``."""
        pos, att, imu = self._pos, self._att, self._imu
        if pos is None or att is None or (imu is None and self.require_imu):
            return None  # incomplete
        if not self.age_s(now_s) <= self.max_age_s:
            return None
        psi = att.psi_rad
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = pos.vn_mps, pos.ve_mps
        u_mps = vn * c + ve * s
        v_mps = -vn * s + ve * c
        v_dot_mps2 = imu.ay_mps2 - u_mps * imu.r_radps if imu is not None else 0.0
        if not self.extrapolate:
            return Measurement(pos.n_m, pos.e_m, psi, u_mps, v_mps, att.r_radps, v_dot_mps2)
        # the yaw rate from whichever of ATTITUDE and the IMU gyro is fresher (the IMU usually
        # runs faster than the navigation solution); position and heading carried from their
        # fix to now with their own rates (a 10 Hz GNSS at 2 m/s is otherwise up to 0.2 m behind)
        r_radps = imu.r_radps if (imu is not None and imu.t_rx_s >= att.t_rx_s) else att.r_radps
        dt_pos = now_s - pos.t_rx_s
        dt_att = now_s - att.t_rx_s
        dt_pos = dt_pos if 0.0 < dt_pos <= self.max_age_s else 0.0
        dt_att = dt_att if 0.0 < dt_att <= self.max_age_s else 0.0
        return Measurement(pos.n_m + vn * dt_pos, pos.e_m + ve * dt_pos, psi + r_radps * dt_att,
                           u_mps, v_mps, r_radps, v_dot_mps2)
