"""The simulated navigation source's MAVLink output at each step: a pure core (no link).

``NavigationSource.publish(t_s, state, accel_body)`` gives the step's burst, in the order the
SITL sends it (one datagram in a two-process run, handed on in order in process):

* the navigation messages due, by the scenario's navigation model (``[sensors] model``):
  ``gnss_ins`` (the default) the ``SensorSuite``'s GLOBAL_POSITION_INT, ATTITUDE and
  HIGHRES_IMU at their rates, each fix followed by its GPS_RAW_INT; ``state`` the ideal
  full-state source (the paper's full-state feedback): one V2_EXTENSION per fix with the
  true state and sway acceleration as float64 (``drivers.mavlink_records.STATE_MESSAGE_TYPE``)
  at ``nav_rate_hz``, no noise, latency or loss;
* then ``SYSTEM_TIME(time_boot_ms = round(1000 t_s))``, the step's tick.

``heartbeat(k)`` is the source's HEARTBEAT (a GPS, ``MAV_AUTOPILOT_INVALID``) when due at its
rate, sent after the tick. Records (``drivers.mavlink_records``) carry what a receiver
decodes, so both transports deliver the same values.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from core.scheduler import steps_per_period
from drivers.mavlink_records import SITL_SOURCE, STATE_MESSAGE_TYPE, Heartbeat, SystemTime, V2Extension, state_payload

from .sensors import NAV_MODELS, SensorConfig, SensorSuite, _Stream


class NavigationSource:
    def __init__(self, config: SensorConfig, dt_s: float, heartbeat_rate_hz: float = 1.0,
                 source: tuple[int, int] = SITL_SOURCE) -> None:
        if config.model not in NAV_MODELS:
            raise ValueError(f"sensors: model must be one of {', '.join(NAV_MODELS)}, got {config.model!r}")
        self.config = config
        self.source = source
        self.ideal = config.model == "state"
        self.sensors = SensorSuite(config, source)
        self._state_stream = _Stream(config.nav_rate_hz)
        self._hb_every = steps_per_period(1.0 / heartbeat_rate_hz, dt_s)
        self._heartbeat = Heartbeat(mavlink2.MAV_TYPE_GPS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink2.MAV_STATE_ACTIVE, 3, source)

    @property
    def stats(self) -> dict[str, int]:
        return self.sensors.stats

    def publish(self, t_s: float, state, accel_body) -> list:
        """The step's messages and its tick (module doc)."""
        if self.ideal:
            burst = []
            if self._state_stream.due(t_s):
                x = state
                burst.append(V2Extension(0, 0, 0, STATE_MESSAGE_TYPE, state_payload(
                    int(round(t_s * 1e6)), (x[0], x[1], x[2], x[3], x[4], x[5], accel_body[1])), self.source))
        else:
            sensors = self.sensors
            burst = sensors.with_gps_raw(sensors.sample(t_s, state, accel_body))
        burst.append(SystemTime(0, int(round(t_s * 1000.0)) & 0xFFFFFFFF, self.source))
        return burst

    def heartbeat(self, k: int):
        """The HEARTBEAT of step ``k``, or None when it is not due."""
        return self._heartbeat if k % self._hb_every == 0 else None
