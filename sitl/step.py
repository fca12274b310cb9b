"""One SITL step, made of its stages; both runners call it (``sitl/runner.py`` over MAVLink
and CAN, ``tools/inprocess.py`` over an in-process link). A pure core: no link, no clock.

Step ``k`` at ``t_k = k T``, in the lockstep order:

1. ``publish(k)``: the navigation source's messages at ``t_k`` (``nav_source``: the true
   state ``x_k``, the body accelerations under the forces held over the previous step,
   the true disturbance at ``t_k``) and the tick; ``heartbeat(k)`` after it;
2. ``feedback(k)``: the CAN nodes' transfers due (``feedback``: ESC status, NodeStatus,
   BatteryInfo), from the actuator and battery as they are at ``t_k``;
3. ``command(decoded, t_k)`` for every CAN command received (``command_intake``: the
   actuator obeys it; True for the autopilot's, the lockstep reply);
4. ``advance(k)``: the actuator over ``[t_k, t_k + T]`` (``actuators``: ESCs and propellers,
   or the ideal actuator) gives the forces held; the battery draws the actuator's power
   (``battery``); the hull and environment advance (``dynamics``, RK4, the disturbance's
   loads at ``(t_k, x_k)`` shared with step 1); the truth is logged (``truth_log``) and
   recorded (Rerun, when a sink is on). Returns False when the state has diverged
   (non-finite or beyond 1e9: the run stops);
5. after the last step ``finish(k)`` logs the final state (nothing more is applied).

Each stage's cost per step goes to ``times`` (``core.stage_times``, ``SITL_STAGES``; the
runner laps the ones it calls) when the runner gives a clock (``clock_ns``).
"""

from __future__ import annotations

import math
from typing import Any, Callable

from core.recording import PATHS
from core.recording_sink import RecordingConfig, RecordingSink
from core.scheduler import steps_per_period
from core.stage_times import SITL_ACTUATOR, SITL_BATTERY, SITL_HULL, SITL_RECORDING, SITL_STAGES, SITL_TRUTH_LOG, \
    StageTimes

from .actuators import make_actuator
from .battery import Battery
from .command_intake import CommandIntake
from .dynamics import Hull
from .feedback import Feedback
from .nav_source import NavigationSource
from .setup import SitlSetup
from .truth_log import TruthLog

#: a state component beyond this is a diverged simulation
DIVERGED_ABOVE = 1e9


class SitlStep:
    def __init__(self, setup: SitlSetup, sink: RecordingSink | None = None,
                 clock_ns: Callable[[], int] | None = None) -> None:
        self.setup = setup
        self.times = StageTimes(SITL_STAGES, clock_ns)
        view = setup.view
        vessel = view.vessel
        assert vessel is not None   # a SITL's view always has its vessel
        self.cfg = cfg = setup.config
        self.dt = view.dt_s
        self.substeps = view.substeps
        self.env = setup.make_environment()
        self.hull = Hull(vessel, self.env)
        self.actuator = make_actuator(vessel, cfg.esc_timeout_s)
        self.battery = Battery(vessel.battery) if vessel.battery is not None else None
        self.source = NavigationSource(setup.sensors, self.dt, cfg.heartbeat_rate_hz)
        self.feedback = Feedback(cfg, self.dt, self.actuator, self.battery)
        self.intake = CommandIntake(self.actuator, cfg.autopilot_node_id)
        self.log = TruthLog(len(self.actuator.specs))
        self.x = list(setup.initial_state)
        self.tau = (0.0, 0.0)
        self._dist: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._loads: Any = None
        self.sink = sink if sink is not None else RecordingSink(RecordingConfig(mode="off"))
        n = len(self.actuator.specs)
        self._rr_table = self.sink.series([PATHS.true_d_u, PATHS.true_d_v, PATHS.true_d_r]
                                          + [PATHS.thruster(i, "thrust") for i in range(n)]
                                          + [PATHS.true_x, PATHS.true_y])
        self._rr_map_every = steps_per_period(0.2, self.dt)
        self._rr_battery = self.sink.series([PATHS.battery_voltage, PATHS.battery_current, PATHS.battery_soc]) \
            if self.battery is not None else None

    # -- 1-3 --------------------------------------------------------------------------

    def publish(self, k: int) -> list:
        """The navigation messages and the tick of step ``k`` (module doc, 1)."""
        t = k * self.dt
        x = self.x
        hull = self.hull
        self._dist = dist = self.env.forces_body(t, x)   # the true disturbance at t_k: IMU and log
        self._loads = loads = hull.loads(t, x, dist)    # shared with the step's first RK4 stage
        d = hull.rates(x, loads, self.tau[0], self.tau[1])
        return self.source.publish(t, x, (d[3], d[4]))

    def heartbeat(self, k: int):
        return self.source.heartbeat(k)

    def feedback_due(self, k: int) -> list:
        return self.feedback.due(k, k * self.dt)

    def command(self, decoded, t_s: float) -> bool:
        return self.intake.take(decoded, t_s)

    # -- 4, 5 -------------------------------------------------------------------------

    def advance(self, k: int, wall_s: float | None = None) -> bool:
        """Step ``k`` over ``[t_k, t_k + T]`` (module doc, 4); False when the state diverged."""
        t = k * self.dt
        tm = self.times
        tm.start()
        act = self.actuator
        self.tau = tau = act.step(t, self.dt)
        thrusts = act.thrusts_N()
        tm.lap(SITL_ACTUATOR)
        x = self.x
        self.log.add(t, x, tau, thrusts, self._dist, act.timed_out, act.last_command_s)
        tm.lap(SITL_TRUTH_LOG)
        if self.sink.enabled:
            self._record(k, t, x, thrusts, wall_s)
            tm.lap(SITL_RECORDING)
        bat = self.battery
        if bat is not None:
            bat.step(act.power_W() + bat.spec.hotel_power_W, self.dt)
            if self._rr_battery is not None:
                self._rr_battery.append((bat.voltage_V, bat.current_A, 100.0 * bat.soc))
            tm.lap(SITL_BATTERY)
        self.x = x = self.hull.step(t, x, tau[0], tau[1], self.dt, self.substeps, self._loads)
        tm.lap(SITL_HULL)
        x0, x1, x2, x3, x4, x5 = x
        lim = DIVERGED_ABOVE
        return (-lim < x0 < lim and -lim < x1 < lim and -lim < x2 < lim and -lim < x3 < lim
                and -lim < x4 < lim and -lim < x5 < lim)   # also false for NaN

    def finish(self, k: int, wall_s: float | None = None) -> None:
        """The final state (module doc, 5)."""
        t = k * self.dt
        act = self.actuator
        thrusts = act.thrusts_N()
        last = self.log.last_command_s() if k else math.nan
        self.log.add(t, self.x, self.tau, thrusts, self._dist, act.timed_out, last)
        if self.sink.enabled:
            self._record(k, t, self.x, thrusts, wall_s)

    def _record(self, k: int, t: float, x, thrusts, wall_s: float | None) -> None:
        """The truth the autopilot cannot see: disturbance forces, thrusts, position, current, wind
        (on the wall clock at ``wall_s``, when the state was sent: real-time truth pairs on it)."""
        sink = self.sink
        sink.set_time(t, wall_s=wall_s)
        self._rr_table.append((*self._dist, *thrusts, x[0], x[1]))
        if k % self._rr_map_every:
            return
        cur = getattr(self.env, "current_ned", None)
        if cur is not None:
            sink.map_arrows(x[0], x[1], current=cur(t))
        for part in getattr(self.env, "parts", (self.env,)):
            vel = getattr(part, "velocity_ned", None)
            if vel is not None and hasattr(part, "gust_mps"):
                sink.map_arrows(x[0], x[1], wind=vel())

    # -- the record -------------------------------------------------------------------

    def summary(self) -> dict:
        """The plant's part of ``sitl.json``: actuator and battery figures."""
        doc: dict = {"esc": self.actuator.summary(), "sensors": dict(self.source.stats)}
        bat = self.battery
        if bat is not None:
            doc["battery"] = {"soc": bat.soc, "voltage_V": bat.voltage_V, "remaining_Wh": bat.remaining_Wh,
                              "limited_steps": bat.limited_steps, **bat.stats}
        return doc
