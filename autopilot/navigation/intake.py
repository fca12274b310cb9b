"""Navigation intake: every message from the navigation link, before a control step. A
pure core: fed messages, the autopilot's time and a wall time; no link, no clock.

``NavigationIntake.feed(msg, now_s, wall_s)`` takes one received message (a decoded
pymavlink message or a ``drivers.mavlink_records`` record: they answer the same) at the
autopilot's time ``now_s`` (the last tick, 0 before the first) and the monotonic wall
time ``wall_s``:

* a message of another sender than the configured source is counted (``foreign``) and
  never used; the first eight such senders are reported (an event each);
* the source's messages go to its reader: ``NavEstimator`` for a GNSS/INS source
  (``[sensors] model = "gnss_ins"``), ``StateInput`` for the ideal full-state source
  (``"state"``), both behind the navigation trust (``trust.py``);
* anything from the source but an unsigned message where signatures are required is
  input (``last_input_wall``: the source-silence failsafe's wall time);
* the source's ``SYSTEM_TIME`` is its clock: ``feed`` returns its time [s] (the lockstep
  tick) and notes its wall time (``tick_wall``: the tick-to-command latency);
* its ``GPS_RAW_INT`` is kept as received (``gps``: passed on to the ground station).
"""

from __future__ import annotations

from typing import Any, Callable

from autopilot.mavlink.gps_raw import gps_raw_of

from . import estimator, state_input
from .estimator import NavEstimator
from .state_input import StateInput
from .trust import NavTrust


def source_messages(model: str) -> tuple[str, ...]:
    """The messages the reader of a ``[sensors] model`` source takes (what the navigation link
    decodes, with the source's ``HEARTBEAT``)."""
    return state_input.MESSAGES if model == "state" else estimator.MESSAGES


class NavigationIntake:
    def __init__(self, home, cfg, model: str = "gnss_ins", event: Callable[..., None] | None = None,
                 wall_s: float = 0.0) -> None:
        self.trust = NavTrust(cfg.trust_limits())
        if model == "state":
            self.estimator: Any = StateInput(max_age_s=cfg.nav_timeout_s, trust=self.trust)
        else:
            self.estimator = NavEstimator(home, max_age_s=cfg.nav_timeout_s, extrapolate=cfg.nav_extrapolate,
                                          trust=self.trust, accel_offsets_mps2=cfg.accel_offsets_mps2)
        self.event = event or (lambda t_s, text: None)
        self._foreign_reported = 0
        self.last_input_wall = wall_s
        self.tick_wall = wall_s
        self._gps: tuple[Any, float] | None = None     # the source's last GPS_RAW_INT, when received
        self._gps_state: Any = None

    def configure(self, cfg) -> None:
        """The settings in force (a parameter change): the navigation timeout, the
        accelerometer's calibration (``INS_ACCOFFS_*``: the estimator's; full-state feedback has no IMU)."""
        self.estimator.max_age_s = cfg.nav_timeout_s
        if isinstance(self.estimator, NavEstimator):
            self.estimator.accel_offsets_mps2 = cfg.accel_offsets_mps2

    def feed(self, msg: Any, now_s: float, wall_s: float) -> float | None:
        """Take one message (module doc); the source's clock [s] if it is its tick, else None."""
        est = self.estimator
        if est.is_foreign(msg):
            est.feed(msg, now_s)   # counted as foreign, never used: not input, not the clock
            if len(self.trust.foreign_senders) > self._foreign_reported and self._foreign_reported < 8:
                self._foreign_reported += 1
                self.event(now_s, f"navigation from system {msg.get_srcSystem()} component "
                                  f"{msg.get_srcComponent()} ignored (the source is {est.source[0]}/{est.source[1]})")
            return None
        used = est.feed(msg, now_s, True)
        if not used and self.trust.signature_problem(msg) is not None:
            return None   # unsigned where signatures are required: not input, not the clock
        self.last_input_wall = wall_s
        if used:
            kind = msg.get_type()
            if kind == "SYSTEM_TIME":
                self.tick_wall = wall_s
                return msg.time_boot_ms / 1000.0
            if kind == "GPS_RAW_INT":   # the trusted source's: passed on to the GCS
                self._gps = (msg, now_s)
                self._gps_state = None
        return None

    @property
    def gps(self) -> Any:
        """The trusted source's last ``GPS_RAW_INT`` as the ground station is told it
        (``mavlink.gps_raw.gps_raw_of``, read when a link asks for it), or None."""
        if self._gps_state is None and self._gps is not None:
            self._gps_state = gps_raw_of(*self._gps)
        return self._gps_state

    def measurement(self, now_s: float):
        return self.estimator.measurement(now_s)

    def age_s(self, now_s: float) -> float:
        return self.estimator.age_s(now_s)

    @property
    def stats(self) -> dict[str, int]:
        return self.estimator.stats

    def summary(self) -> dict:
        """The trust's part of ``autopilot.json``."""
        t = self.trust
        return {"navigation_foreign_senders": sorted(t.foreign_senders)[:64], "navigation_resumed": t.resumed,
                "navigation_backlog": t.backlog}
