"""Simulated navigation sensors: the boat's true state into the MAVLink messages a real
navigation source (GNSS/INS) publishes. Pure core: no sockets, no clock.

``SensorSuite.sample(t_s, state, accel_body)`` is called by the SITL at its own step with
the simulated time and returns the messages due at that instant (after latency):

* ``GLOBAL_POSITION_INT`` and ``ATTITUDE`` at ``nav_rate_hz``;
* ``HIGHRES_IMU`` at ``imu_rate_hz``.

``with_gps_raw(msgs)`` puts the GNSS receiver's ``GPS_RAW_INT`` of the same fix (``gnss_*``
fields) right behind each ``GLOBAL_POSITION_INT`` released: it shares the fix's latency and
dropout and draws no random numbers (the other messages are those ``sample`` gives alone).

A stream emits at most one message per ``sample`` call, at the first call at or after each
multiple of its period, so its rate is ``min(rate, call rate)``.

Frames and conventions:

* the simulated world is the flat NED tangent plane at ``config.home``, the boat at
  ``d = 0``. ``GLOBAL_POSITION_INT`` carries the exact WGS-84 coordinates of the plane
  point (``core.geodesy``): ``lat, lon`` in 1e-7 deg, ``alt`` the geodetic height in
  mm (``h0_m`` plus the tangent plane's rise ``s^2/2R``, 7.8 cm at 1 km), ``relative_alt``
  ``alt - h0`` in mm; ``vx, vy`` the NED velocity in cm/s,
  ``vx = u cos psi - v sin psi``, ``vy = u sin psi + v cos psi``; ``vz = 0``; ``hdg`` the
  heading in cdeg in [0, 36000).
* ``ATTITUDE``: level (roll = pitch = 0, their rates 0), ``yaw = psi`` wrapped into
  (-pi, pi], ``yawspeed = r``.
* ``HIGHRES_IMU``: body axes forward-starboard-down at the body origin (no lever arm),
  level. The accelerometer measures specific force ``f = a - g`` with ``g = (0, 0, +g0)``
  in NED, ``g0 = 9.80665``; for planar motion the body components of the inertial
  acceleration are ``a_x = u_dot - v r``, ``a_y = v_dot + u r``, so
  ``xacc = u_dot - v r``, ``yacc = v_dot + u r``, ``zacc = -g0`` (a boat at rest reads
  -9.80665 on z, the ArduPilot sign). ``xgyro = ygyro = 0``, ``zgyro = r``. Magnetometer,
  pressure and temperature fields are 0 and not flagged in ``fields_updated``.

Time stamps are the simulated sample time: ``time_boot_ms = round(1000 t_s)`` (mod 2^32),
``time_usec = round(1e6 t_s)``.

Imperfections, all seeded (``seed``) and drawn from independent streams, so switching one
on does not change the samples of another:

* white Gaussian noise: position (north and east, each ``position_noise_std_m``), NED
  velocity (each axis ``velocity_noise_std_mps``), heading (``heading_noise_std_rad``, on
  ``yaw`` and ``hdg`` alike), gyro (``gyro_noise_std_radps``, on ``yawspeed`` and
  ``zgyro``, independent draws), accelerometer (``accel_noise_std_mps2`` per axis) plus a
  constant ``accel_bias_mps2`` (x, y, z);
* latency: a message sampled at ``t`` is released by the first ``sample`` call with
  ``t_s >= t + latency_s``, in sampling order; it keeps its sampling time stamp;
* dropouts: each sampled message is lost with ``dropout_probability`` (counted in
  ``stats["dropped"]``).

Messages are records (``drivers.mavlink_records``: the values a receiver decodes, float
fields already float32, the sender ``source``), cheap to build and handed as they are to an
in-process autopilot (``tools/loopback.py``); ``MavlinkLink.send`` packs them with the link's
own ids and sequence numbers, losslessly.
"""

from __future__ import annotations

from core.native import mypyc_attr, python_class

import math
import random
from collections import deque
from dataclasses import dataclass
from typing import Any, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from core.angles import wrap_pi
from core.scenario.views import NAV_MODELS
from drivers.mavlink_records import SITL_SOURCE, Attitude, GlobalPositionInt, GpsRawInt, HighresImu, f32
from core.fields import check_fields, spec
from core.geodesy import DEFAULT_HOME, Home, geodetic_from_ned

#: Standard gravity [m/s^2].
G0_MPS2 = 9.80665

_IMU_FIELDS = (mavlink2.HIGHRES_IMU_UPDATED_XACC | mavlink2.HIGHRES_IMU_UPDATED_YACC
               | mavlink2.HIGHRES_IMU_UPDATED_ZACC | mavlink2.HIGHRES_IMU_UPDATED_XGYRO
               | mavlink2.HIGHRES_IMU_UPDATED_YGYRO | mavlink2.HIGHRES_IMU_UPDATED_ZGYRO)
_UINT16_MAX = 65535
_INT16 = 32767
_INT32 = 2**31 - 1
_EPS_S = 1e-9


@python_class
@dataclass(frozen=True, slots=True)
class SensorConfig:
    """Sensor parameters; the defaults are ideal sensors (no noise, latency or loss) at
    10 Hz navigation / 50 Hz IMU, home in Trondheim harbour."""

    home: Home = spec(DEFAULT_HOME, "deg, deg, m", "Origin of the NED plane: lat0_deg, lon0_deg, h0_m "
                      "(WGS-84); a scenario gives it in [home]")
    model: str = spec("gnss_ins", "", "The navigation source: gnss_ins (GLOBAL_POSITION_INT, ATTITUDE, HIGHRES_IMU, "
                      "GPS_RAW_INT) or state (ideal full-state feedback at nav_rate_hz: the true state as float64, "
                      "docs/campaigns.md)", choices=NAV_MODELS)
    nav_rate_hz: float = spec(10.0, "Hz", "GLOBAL_POSITION_INT and ATTITUDE rate", gt=0.0)
    imu_rate_hz: float = spec(50.0, "Hz", "HIGHRES_IMU rate", gt=0.0)
    position_noise_std_m: float = spec(0.0, "m", "White noise on north and east position, each", ge=0.0)
    velocity_noise_std_mps: float = spec(0.0, "m/s", "White noise on each NED velocity axis", ge=0.0)
    heading_noise_std_rad: float = spec(0.0, "rad", "White noise on heading (yaw and hdg alike)", ge=0.0)
    gyro_noise_std_radps: float = spec(0.0, "rad/s", "White noise on yawspeed and zgyro (independent draws)",
                                       ge=0.0)
    accel_noise_std_mps2: float = spec(0.0, "m/s^2", "White noise on each accelerometer axis", ge=0.0)
    accel_bias_mps2: tuple[float, float, float] = spec((0.0, 0.0, 0.0), "m/s^2",
                                                       "Constant accelerometer bias (x, y, z)", length=3)
    latency_s: float = spec(0.0, "s", "Delay from sampling to release of each message", ge=0.0)
    dropout_probability: float = spec(0.0, "", "Probability that a sampled message is lost", ge=0.0, le=1.0)
    seed: int = spec(0, "", "Seed of the noise and dropout streams")
    gnss_fix_type: int = spec(3, "", "GPS_RAW_INT.fix_type (GPS_FIX_TYPE: 3 = 3D fix, 6 = RTK fixed)", ge=0, le=8)
    gnss_satellites: int = spec(12, "", "GPS_RAW_INT.satellites_visible", ge=0, le=254)
    gnss_hdop: float = spec(0.8, "", "Horizontal dilution of precision (GPS_RAW_INT.eph = 100 HDOP)", gt=0.0, lt=600.0)
    gnss_vdop: float = spec(1.2, "", "Vertical dilution of precision (GPS_RAW_INT.epv = 100 VDOP)", gt=0.0, lt=600.0)

    def __post_init__(self) -> None:
        if not isinstance(self.home, Home):
            raise ValueError(f"sensors: home must be a Home, got {self.home!r}")
        check_fields(self, "sensors")


def _clamp_int(x: float, lo: int, hi: int) -> int:
    return max(lo, min(hi, int(round(x))))


class _Stream:
    """Due-time bookkeeping of one periodic stream: emit at the first call with
    ``t >= k / rate``, then wait for the next multiple after ``t``."""

    __slots__ = ("rate_hz", "next_k")

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.next_k = 0

    def due(self, t_s: float) -> bool:
        if t_s + _EPS_S < self.next_k / self.rate_hz:
            return False
        self.next_k = math.floor(t_s * self.rate_hz + _EPS_S) + 1
        return True


@mypyc_attr(allow_interpreted_subclasses=True)   # a test's reference copy subclasses it
class SensorSuite:
    """Samples the true state into MAVLink messages (module doc for conventions).

    ``stats``: ``sampled`` (messages generated), ``dropped``, ``released`` (returned by
    ``sample``); ``pending`` is the number held back by latency.
    """

    def __init__(self, config: SensorConfig | None = None, source: tuple[int, int] = SITL_SOURCE) -> None:
        self.config = config if config is not None else SensorConfig()
        #: the sender the records name (the SITL's link sends as it)
        self.source = (int(source[0]), int(source[1]))
        #: packs records in tests and tools (the links use their own)
        self.mav = mavlink2.MAVLink(None, srcSystem=self.source[0], srcComponent=self.source[1])
        seed = self.config.seed
        # one stream per quantity (str seeds are hashed with SHA-512: stable across runs)
        self._rng_pos = random.Random(f"{seed}:position")
        self._rng_vel = random.Random(f"{seed}:velocity")
        self._rng_hdg = random.Random(f"{seed}:heading")
        self._rng_rate = random.Random(f"{seed}:attitude-rate")
        self._rng_acc = random.Random(f"{seed}:accelerometer")
        self._rng_gyro = random.Random(f"{seed}:gyro")
        self._rng_drop = random.Random(f"{seed}:dropout")
        self._nav = _Stream(self.config.nav_rate_hz)
        self._imu = _Stream(self.config.imu_rate_hz)
        self._queue: deque[tuple[float, Any]] = deque()
        self._last_t_s = -math.inf
        self.stats: dict[str, int] = {"sampled": 0, "dropped": 0, "released": 0}

    @property
    def pending(self) -> int:
        return len(self._queue)

    def sample(self, t_s: float, state: Sequence[Any], accel_body: Sequence[Any]) -> list[Any]:
        """Messages released at simulated time ``t_s`` (seconds since boot, >= 0, not
        decreasing) for the true ``state = [x_m, y_m, psi_rad, u_mps, v_mps, r_radps]``
        and body accelerations ``accel_body = (u_dot_mps2, v_dot_mps2)``.

        Raises ``ValueError`` on a non-finite or malformed input (a diverged simulation
        must not turn into plausible sensor data); the inputs are typed ``Any`` so that the
        compiled build converts and refuses them as the pure-Python one does.
        """
        t_s = float(t_s)
        isfinite = math.isfinite
        if not isfinite(t_s) or t_s < 0.0:
            raise ValueError(f"sensors: t_s must be finite and >= 0, got {t_s!r}")
        if t_s < self._last_t_s:
            raise ValueError(f"sensors: time went backwards ({t_s} < {self._last_t_s})")
        if len(state) != 6 or len(accel_body) != 2:
            raise ValueError("sensors: state needs 6 values and accel_body 2")
        x_m, y_m, psi_rad, u_mps, v_mps, r_radps = map(float, state)
        u_dot, v_dot = float(accel_body[0]), float(accel_body[1])
        if not (isfinite(x_m) and isfinite(y_m) and isfinite(psi_rad) and isfinite(u_mps)
                and isfinite(v_mps) and isfinite(r_radps) and isfinite(u_dot) and isfinite(v_dot)):
            raise ValueError(f"sensors: non-finite state {list(state)} or acceleration {list(accel_body)}")
        self._last_t_s = t_s

        fresh: list[Any] = []
        if self._nav.due(t_s):
            # one navigation solution: the same heading in GLOBAL_POSITION_INT and ATTITUDE
            psi_meas = psi_rad + self._noise(self._rng_hdg, self.config.heading_noise_std_rad)
            fresh.append(self._global_position_int(t_s, x_m, y_m, psi_rad, psi_meas, u_mps, v_mps))
            fresh.append(self._attitude(t_s, psi_meas, r_radps))
        if self._imu.due(t_s):
            fresh.append(self._highres_imu(t_s, u_mps, v_mps, r_radps, u_dot, v_dot))
        if not fresh and not self._queue:
            return fresh
        cfg = self.config
        stats = self.stats
        p_drop = cfg.dropout_probability
        stats["sampled"] += len(fresh)
        if p_drop > 0.0:
            rng_drop = self._rng_drop
            kept = []
            for msg in fresh:  # one draw per sampled message, in sampling order
                if rng_drop.random() < p_drop:
                    stats["dropped"] += 1
                else:
                    kept.append(msg)
            fresh = kept
        latency_s = cfg.latency_s
        queue = self._queue
        if latency_s == 0.0 and not queue:
            # released at once (t + 0 <= t + eps); the queue would take and give them back
            stats["released"] += len(fresh)
            return fresh
        for msg in fresh:
            queue.append((t_s + latency_s, msg))

        out: list[Any] = []
        limit = t_s + _EPS_S
        while queue and queue[0][0] <= limit:
            out.append(queue.popleft()[1])
        stats["released"] += len(out)
        return out

    # -- message builders ------------------------------------------------------------------

    @staticmethod
    def _time_boot_ms(t_s: float) -> int:
        return int(round(t_s * 1000.0)) % (2**32)

    @staticmethod
    def _noise(rng: random.Random, std: float) -> float:
        return rng.gauss(0.0, std) if std > 0.0 else 0.0

    def _global_position_int(self, t_s: float, x_m: float, y_m: float, psi_rad: float,
                             psi_meas_rad: float, u_mps: float, v_mps: float) -> Any:
        cfg = self.config
        # noise draws in this order: north, east (position), north, east (velocity)
        std_p = cfg.position_noise_std_m
        rng = self._rng_pos
        n_m = x_m + (rng.gauss(0.0, std_p) if std_p > 0.0 else 0.0)
        e_m = y_m + (rng.gauss(0.0, std_p) if std_p > 0.0 else 0.0)
        lat_deg, lon_deg, h_m = geodetic_from_ned(n_m, e_m, 0.0, cfg.home)
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        std_v = cfg.velocity_noise_std_mps
        rng = self._rng_vel
        vn = u_mps * c - v_mps * s + (rng.gauss(0.0, std_v) if std_v > 0.0 else 0.0)
        ve = u_mps * s + v_mps * c + (rng.gauss(0.0, std_v) if std_v > 0.0 else 0.0)
        hdg_cdeg = int(round(math.degrees(psi_meas_rad) % 360.0 * 100.0)) % 36000
        # _clamp_int inlined: round() of a float is an int already
        lat = round(lat_deg * 1e7)
        lat = -900_000_000 if lat < -900_000_000 else (900_000_000 if lat > 900_000_000 else lat)
        lon = round(lon_deg * 1e7)
        lon = -1_800_000_000 if lon < -1_800_000_000 else (1_800_000_000 if lon > 1_800_000_000 else lon)
        alt = round(h_m * 1000.0)
        alt = -_INT32 - 1 if alt < -_INT32 - 1 else (_INT32 if alt > _INT32 else alt)
        rel = round((h_m - cfg.home.h0_m) * 1000.0)
        rel = -_INT32 - 1 if rel < -_INT32 - 1 else (_INT32 if rel > _INT32 else rel)
        vx = round(vn * 100.0)
        vx = -_INT16 - 1 if vx < -_INT16 - 1 else (_INT16 if vx > _INT16 else vx)
        vy = round(ve * 100.0)
        vy = -_INT16 - 1 if vy < -_INT16 - 1 else (_INT16 if vy > _INT16 else vy)
        return GlobalPositionInt(self._time_boot_ms(t_s), lat, lon, alt, rel, vx, vy, 0, hdg_cdeg, self.source)

    def with_gps_raw(self, msgs: list[Any]) -> list[Any]:
        """``msgs`` with a ``GPS_RAW_INT`` after each ``GLOBAL_POSITION_INT`` (module doc)."""
        if not any(type(m) is GlobalPositionInt for m in msgs):
            return msgs
        out: list[Any] = []
        for m in msgs:
            out.append(m)
            if type(m) is GlobalPositionInt:
                out.append(self.gps_raw_int(m))
        return out

    def gps_raw_int(self, gpi: Any) -> Any:
        """The receiver's raw fix behind ``gpi`` (same position and velocity, its sampling
        time ``time_boot_ms``): ``alt`` the
        geodetic height (the plane's geoid is the ellipsoid here), ``vel`` the ground speed
        and ``cog`` the course (UINT16_MAX below 0.1 m/s: undefined), ``eph``/``epv`` the
        DOPs x 100, ``h_acc``/``v_acc`` one standard deviation of the position noise [mm],
        ``vel_acc`` that of the velocity [mm/s]."""
        cfg = self.config
        speed_cms = math.hypot(gpi.vx, gpi.vy)
        cog = _UINT16_MAX if speed_cms < 10.0 else int(round(math.degrees(math.atan2(gpi.vy, gpi.vx)) % 360.0 * 100.0)) % 36000
        h_acc = _clamp_int(1000.0 * cfg.position_noise_std_m, 0, 2**32 - 1)
        return GpsRawInt(
            gpi.time_boot_ms * 1000, cfg.gnss_fix_type, gpi.lat, gpi.lon, gpi.alt,
            _clamp_int(100.0 * cfg.gnss_hdop, 0, _UINT16_MAX - 1), _clamp_int(100.0 * cfg.gnss_vdop, 0, _UINT16_MAX - 1),
            _clamp_int(speed_cms, 0, _UINT16_MAX - 1), cog, cfg.gnss_satellites,
            gpi.alt, h_acc, h_acc, _clamp_int(1000.0 * cfg.velocity_noise_std_mps, 0, 2**32 - 1), 0, 0, self.source)

    def _attitude(self, t_s: float, psi_meas_rad: float, r_radps: float) -> Any:
        yaw = wrap_pi(psi_meas_rad)
        std = self.config.gyro_noise_std_radps
        yawspeed = r_radps + (self._rng_rate.gauss(0.0, std) if std > 0.0 else 0.0)
        return Attitude(self._time_boot_ms(t_s), 0.0, 0.0, f32(yaw), 0.0, 0.0, f32(yawspeed), self.source)

    def _highres_imu(self, t_s: float, u_mps: float, v_mps: float, r_radps: float,
                     u_dot: float, v_dot: float) -> Any:
        cfg = self.config
        bx, by, bz = cfg.accel_bias_mps2
        std_a = cfg.accel_noise_std_mps2
        if std_a > 0.0:  # draws in the order x, y, z
            gauss = self._rng_acc.gauss
            xacc = u_dot - v_mps * r_radps + bx + gauss(0.0, std_a)
            yacc = v_dot + u_mps * r_radps + by + gauss(0.0, std_a)
            zacc = -G0_MPS2 + bz + gauss(0.0, std_a)
        else:
            xacc = u_dot - v_mps * r_radps + bx + 0.0
            yacc = v_dot + u_mps * r_radps + by + 0.0
            zacc = -G0_MPS2 + bz + 0.0
        std_g = cfg.gyro_noise_std_radps
        zgyro = r_radps + (self._rng_gyro.gauss(0.0, std_g) if std_g > 0.0 else 0.0)
        return HighresImu(int(round(t_s * 1e6)), f32(xacc), f32(yacc), f32(zacc), 0.0, 0.0, f32(zgyro),
                          0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, _IMU_FIELDS, 0, self.source)
