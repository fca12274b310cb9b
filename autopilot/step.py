"""One control step of the autopilot, made of its stages; both runners call it
(``autopilot/runner.py`` over MAVLink and CAN, ``tools/inprocess.py`` over an in-process
link). A pure core: fed messages, the autopilot's time and a wall time; no link, no clock.

Between steps: ``feed_mavlink(msg, now_s, wall_s)`` for every navigation message
(``navigation.intake``: trust, estimator; returns the source's tick, the lockstep clock) and
``feed_can(decoded, now_s, wall_s)`` for every decoded CAN transfer (``can_intake``: ESC
feedback, battery, bus trust), then ``after_can(now_s, wall_s)`` (a CAN conflict's action).

``step(now_s, send, wall_s, period_s, overruns)``, in this order:

1. navigation: the measurement at ``now_s`` and its age;
2. failsafes (``failsafe_stage``): the STOP failsafe in force (untrusted, stale or silent
   navigation), its events; held-back STATUSTEXTs;
3. parameters (``params.stage``): pending changes into the configuration in force, each
   stage ``configure``\\ d with its part;
4. modes (``mode_stage``): the context, arming at start, the mode's demand;
5. control (``control.stage``) on a tracking demand: the controller's forces;
6. allocation and the CAN command (``command``): forces to RawCommand values (or the
   ideal actuator's forces), the reversal guard; ``send(publication)`` hands the command
   to the transport (``drivers.dronecan_codec.Publication``) at once;
7. ground station (``gcs_stage``): telemetry, services, their changes;
8. record (``recorder``): tracking figures, the per-step log, the Rerun rows.

Each stage's cost per step goes to ``times`` (``core.stage_times``: a running histogram per
stage, ``AUTOPILOT_STAGES``) when the runner gives a clock (``clock_ns``); without one
(in process) nothing is timed.

``wall_s`` is the monotonic wall time (the silent-source failsafe, the ESC-feedback check,
the real-time log); an in-process run gives the simulated time, which a link in the same
process never lets fall silent.
"""

from __future__ import annotations

from core.native import python_class

import dataclasses
import math
import sys
from pathlib import Path
from typing import Callable

from typing import Any

from core.interface import ControlOutput, Controller, Measurement
from core.recording import PATHS
from core.recording_sink import RecordingConfig, RecordingSink
from core.metrics import steady_start
from core.stage_times import (AP_ALLOCATION, AP_CAN_OUT, AP_CONTROL, AP_FAILSAFES, AP_NAVIGATION, AP_RECORDING,
                              AP_TELEMETRY, AUTOPILOT_STAGES, StageTimes)

from . import failsafe
from .can_intake import CanIntake
from .command import make_command
from .control.stage import ControlStage
from .failsafe_stage import FailsafeStage
from .gcs.fence_items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY
from .gcs.identity import uid_for
from autopilot.mavlink.enums import Severity
from .gcs.pilot import Pilot
from .gcs.station import MAX_MISSION_ITEMS, GroundStation
from .gcs.telemetry import TelemetryRates
from .gcs.vehicle import VehicleContext, vehicle_settings
from .gcs_stage import GcsStage
from .geofence import Geofence, load_fence_file
from .mode_stage import ModeStage, pilot_settings
from .navigation.intake import NavigationIntake
from .outside import OutsideChanges
from .params.configs import effective_configs
from .params.stage import ParameterStage
from .recorder import Recorder
from .setup import AutopilotSetup

# the enum is built from pymavlink's table at import: its members are not visible to a type checker (mypyc)
_INFO = int(getattr(Severity, "INFO"))  # noqa: B009
_WARNING = int(getattr(Severity, "WARNING"))  # noqa: B009


@python_class
class _NullEncoder:
    """Stands in for a MAVLink encoder when there is no ground-station link: the services
    run (modes, arming, parameters from a file) but nothing is sent."""

    srcSystem = 1
    srcComponent = 1

    def __getattr__(self, name):
        return lambda *a, **k: None


def load_mission_file(path: Path) -> tuple:
    """A QGC WPL 110 or QGroundControl .plan mission, validated as an upload would be;
    a bad file is a ValueError naming it (the CLI's exit 2)."""
    from .gcs.mission_files import MissionFileError, load_mission
    from autopilot.mavlink.mission_items import validate_mission

    try:
        items = load_mission(path).items
    except (MissionFileError, OSError) as exc:
        raise ValueError(f"--mission {exc}") from None      # the file's own message names it (and the line)
    # the limits the ground-station link enforces, so a file that loads here is installed there
    ok, _code, message = validate_mission(items, max_items=MAX_MISSION_ITEMS)
    if not ok:
        raise ValueError(f"--mission {path}: {message}")
    load_fence_file(path)     # a .plan's fence and rally points: checked here too
    return tuple(items)


class AutopilotStep:
    def __init__(self, setup: AutopilotSetup, controller: str | Controller | None = None, *, keep_rows: bool = True,
                 t_final_s: float | None = None, sink: RecordingSink | None = None, gcs=None, tlog=None,
                 param_file: Path | None = None, mission_file: Path | None = None,
                 log: Callable[[str], None] | None = None, wall_s: float = 0.0,
                 clock_ns: Callable[[], int] | None = None) -> None:
        self.setup = setup
        self.times = StageTimes(AUTOPILOT_STAGES, clock_ns)
        self.view = view = setup.view     # the autopilot's view of the scenario, nothing more
        self.cfg = setup.config
        self.log = log or (lambda line: print(f"autopilot: {line}", file=sys.stderr, flush=True))
        self.sink = sink if sink is not None else RecordingSink(RecordingConfig(mode="off"))
        self.events: list[tuple[float, str]] = []
        self.counters = {"steps": 0, "failsafe_steps": 0, "commands_sent": 0, "esc_status": 0}
        self.gcs: GcsStage | None = None        # (built below: events before it are not announced)
        self.modes: ModeStage | None = None
        self.command = make_command(view, self.cfg.node_id)
        self.n_esc = self.command.n_esc
        # a name (None: the scenario's), or a controller object (a tool's wrapper of one)
        ctrl = setup.make_controller(controller) if controller is None or isinstance(controller, str) else controller
        self.control = ControlStage(ctrl)
        self.trajectory = setup.make_trajectory()
        self.nav = NavigationIntake(view.home, self.cfg, view.nav_model, self.event, wall_s)
        self.can = CanIntake(self.cfg, self.n_esc)
        self.failsafes = FailsafeStage(self.cfg, self.event, self._text)
        self.can_conflicts: list[dict] = []   # each trip: when, why, what was done (summary)
        self._surge_N = 0.0     # the surge force the thrusters were last asked for (HOLD measures it)
        self.t_start: float | None = None
        self.t_last_s: float | None = None     # the time of the last control step
        self.t_final_s = float(t_final_s) if t_final_s is not None else view.t_final_s
        self.steady_after_s = steady_start(view.steady_after_s, self.t_final_s)
        self.recorder = Recorder(self.n_esc, self.steady_after_s, keep_rows, self.sink)
        self.params = ParameterStage(effective_configs(
            ctrl.name, model=view.model, box=view.force_box,
            controller_table=view.controller_table, smc_gains=setup.smc_gains(), autopilot=self.cfg,
            trajectory=self.trajectory, control_rate_hz=view.control_rate_hz), param_file, self.event)
        if param_file is not None:
            self.params.load_file(0.0)
            self._apply_params(0.0)
        configs = self.params.configs
        home = view.home
        pilot = Pilot(self.trajectory, home, **pilot_settings(configs))
        geofence = Geofence(home, configs.fence, rally=configs.rally)
        mission = load_mission_file(mission_file) if mission_file is not None else ()
        # without a link the services still run (modes, failsafes, events); its telemetry
        # streams, which nobody would receive, are off
        no_streams = TelemetryRates(**{f.name: 0.0 for f in dataclasses.fields(TelemetryRates)})
        self.station = GroundStation(gcs.mav if gcs is not None else _NullEncoder(), home, self.params.table,
                                     rates=None if gcs is not None else no_streams,
                                     initial_mode=self.cfg.start_mode, mission=mission,
                                     uid=uid_for(view.vessel_name), **vehicle_settings(configs))
        self.modes = ModeStage(self.station, pilot, geofence, self.cfg.start_armed, self.event, self._send_gcs,
                               self.times)
        self.gcs = GcsStage(self.station, pilot, geofence, gcs, tlog, self.n_esc, self.event, self.counters)
        self.station.missions.acceptance = self.modes.upload_refusal
        self._start_checked = True      # False from the first fix to its AUTO check
        if mission_file is not None:       # a .plan's geoFence and rallyPoints
            for mission_type, items in zip((MISSION_TYPE_FENCE, MISSION_TYPE_RALLY), load_fence_file(mission_file)):
                self.station.missions.install(items, mission_type)
            geofence.sync(self.station.missions)
        if mission:
            pilot.set_mission(mission)
            self.event(0.0, f"mission of {len(mission)} item{'s' if len(mission) != 1 else ''} from {mission_file}")
        self._log_static()

    # -- the pieces the stages share ---------------------------------------------------------

    @property
    def pilot(self) -> Pilot:
        return self._modes().pilot

    def _modes(self) -> ModeStage:
        modes = self.modes
        assert modes is not None   # built at the end of __init__
        return modes

    @property
    def failsafe(self) -> str | None:
        """The reason of the STOP failsafe in force (its latest text), or None."""
        return self.failsafes.failsafe

    def event(self, t_s: float, text: str, announce: bool = True) -> None:
        """An event: the log, a STATUSTEXT to the ground station (``announce``), the recording."""
        self.events.append((t_s, text))
        self.log(f"t={t_s:.2f} s: {text}")
        if announce and self.gcs is not None:
            self.gcs.text(text[:200], _WARNING if text.startswith("FAILSAFE") else _INFO)
        self.sink.event(text, "WARN" if text.startswith("FAILSAFE") else "INFO", t_s=t_s if math.isfinite(t_s) else 0.0)

    def _text(self, text: str, severity: int) -> None:
        if self.gcs is not None:
            self.gcs.text(text, severity)

    def _send_gcs(self, msgs) -> None:
        if self.gcs is not None:
            self.gcs.send(msgs)

    def _log_static(self) -> None:
        """Force limits as lines, the reference path over the run, once."""
        if not self.sink.enabled:
            return
        import numpy as np

        box = self.view.force_box
        self.sink.set_time(0.0)
        for path, value in ((PATHS.tau_u_limit_max, box.tau_u_max_N), (PATHS.tau_u_limit_min, box.tau_u_min_N),
                            (PATHS.tau_r_limit_max, box.tau_r_max_Nm), (PATHS.tau_r_limit_min, box.tau_r_min_Nm)):
            self.sink.hline(path, value)
        ts = np.arange(0.0, self.t_final_s + 1e-9, 0.5)
        ref = [self.trajectory.sample(float(t)) for t in ts]
        self.sink.map_static(reference=[(r.x_m, r.y_m) for r in ref],
                             waypoints=getattr(self.trajectory, "waypoints", None))

    # -- between steps ------------------------------------------------------------------------

    def feed_mavlink(self, msg, now_s: float, wall_s: float) -> float | None:
        """One navigation message (``navigation.intake``); the source's tick [s], else None."""
        return self.nav.feed(msg, now_s, wall_s)

    def feed_can(self, decoded, now_s: float, wall_s: float) -> None:
        """One decoded CAN transfer (``can_intake``); call ``after_can`` once the bus is drained."""
        self.can.feed(decoded, now_s, wall_s)

    def after_can(self, now_s: float, wall_s: float) -> None:
        """Each new CAN conflict's event and action; the conflict's end once the bus is quiet."""
        for t_s, reason in self.can.take_conflicts():
            self._can_conflict(t_s, reason, wall_s)
        self.failsafes.conflict_cleared(now_s, self.can.monitor)

    def _can_conflict(self, now_s: float, reason: str, wall_s: float) -> None:
        """Someone else on the thruster bus: the event, its STATUSTEXT and the configured action."""
        action = self.cfg.can_conflict_action
        gcs = self.gcs
        assert gcs is not None
        before = gcs.mark()
        done = self._modes().conflict_action(now_s, reason, action, self._context(self.nav.measurement(now_s), wall_s))
        self.can_conflicts.append({"t_s": now_s, "reason": reason, "action": action, "result": done})
        gcs.outside.compare(before, gcs.mark(), now_s, f"CAN ({reason})")
        self.failsafes.conflict(now_s, reason, f"FAILSAFE: {reason}: {done}")

    def source_silence(self, wall_s: float) -> str | None:
        """The silent-source failsafe's reason (no input for ``source_timeout_s`` of wall time,
        after the first fix), else None; ``silent`` makes it the failsafe in force."""
        if self.t_start is None:
            return None
        return self.failsafes.source_silent(wall_s - self.nav.last_input_wall)

    def silent(self, now_s: float, reason: str) -> None:
        """The source fell silent between steps (the runner then sends ``stop_command``)."""
        self.failsafes.set(now_s, (failsafe.source_silent, reason))

    def _context(self, meas: Measurement | None, wall_s: float) -> VehicleContext:
        return self._modes().context(meas, self.failsafe is None, self.can.escs_reporting(wall_s),
                                     self.can.battery.low_reason, self.can.battery.critical_reason)

    def _apply_params(self, now_s: float) -> None:
        """Parameter changes take effect here, at a step boundary (reset rules: docs/parameters.md)."""
        applied = self.params.apply(now_s)
        if applied is None:
            return
        res, changed = applied
        if changed:
            new: Any = res.configs
            self.control.configure(new, self.view, res.controller_switched)
            self.cfg = new.autopilot
            self.nav.configure(self.cfg)
            self.failsafes.configure(self.cfg)
            if self.modes is not None:   # a parameter file is applied before they exist (built from it)
                self.modes.configure(new)
        self.params.applied(now_s, res)

    # -- one control step ---------------------------------------------------------------------

    def step(self, now_s: float, send: Callable, wall_s: float, period_s: float = 0.0, overruns: int = 0) -> None:
        """One control step at ``now_s`` (module doc); ``send(publication)`` sends the command."""
        self.t_last_s = now_s
        tm = self.times
        tm.start()
        nav = self.nav
        meas = nav.measurement(now_s)
        age = nav.age_s(now_s)
        tm.lap(AP_NAVIGATION)
        fs = self.failsafes
        hit = fs.check(now_s, nav.trust.condition(now_s), age, self.t_start is not None, wall_s - nav.last_input_wall)
        if hit is None and self.t_start is None:
            self.t_start = now_s
            self.event(now_s, "first navigation fix: reference starts")
            self._start_checked = False
        fs.set(now_s, hit)
        fs.texts_due(now_s)
        self._apply_params(now_s)
        if not self._start_checked:
            self._start_checked = True
            self._modes().check_start_in_auto(now_s, meas, self._context(meas, wall_s) if meas is not None else None,
                                              self.trajectory, self.t_final_s)
        battery = self.can.battery
        battery.update(now_s, self.params.configs.battery)
        ctx = self._context(meas, wall_s)
        stopped = self.failsafe is not None
        tm.lap(AP_FAILSAFES)
        demand = self._modes().decide(now_s, meas, ctx, stopped, self._surge_N)   # laps modes, guidance
        cmd: Any = self.command
        out: ControlOutput | None = None
        ref = demand.reference
        values: Any
        if demand.kind == "track" and meas is not None and ref is not None:
            out = self.control.step(meas, ref)
            tm.lap(AP_CONTROL)
            values, self._surge_N = cmd.allocate(out.tau_u_N, out.tau_r_Nm)
        elif demand.kind == "manual":
            tu, tr = self.params.configs.box.saturate(demand.tau_u_N, demand.tau_r_Nm)
            values, _ = cmd.allocate(tu, tr)
        else:
            values = cmd.zero
            key = "failsafe_steps" if stopped else "idle_steps"
            self.counters[key] = self.counters.get(key, 0) + 1
        if demand.kind != "track":
            self._surge_N = 0.0
        values = cmd.guard(values, now_s, demand.reversal_interval_s)
        pub = cmd.publication(values)
        tm.lap(AP_ALLOCATION)
        send(pub)
        tm.lap(AP_CAN_OUT)
        raw = values if self.n_esc else ()
        tracked = out is not None and ref is not None and meas is not None
        ref_row = (ref.x_m, ref.y_m) if tracked and ref is not None else None
        gcs = self.gcs
        assert gcs is not None
        gcs.step(now_s, meas, ctx, raw, ref_row, stopped, battery, nav, ctx.escs_reporting)
        tm.lap(AP_TELEMETRY)
        self.counters["steps"] += 1
        t_start = self.t_start
        if out is not None and ref is not None and meas is not None and t_start is not None:
            self.recorder.track(now_s, now_s - t_start, meas, ref, out, values, self.can.esc_rpm, age, wall_s,
                                period_s, overruns)
            tm.lap(AP_RECORDING)
        tm.commit()

    def stop_command(self):
        """The all-stop command's publication (the silent-source failsafe)."""
        return self.command.publication(self.command.zero)

    # -- the record ---------------------------------------------------------------------------

    def failsafe_counts(self) -> dict[str, dict]:
        """Per registered failsafe, in priority order: entries, total and longest time held
        [s] (the step's and the vehicle's; an active one up to the last step)."""
        now = self.t_last_s
        held = {**self.failsafes.counts.summary(now), **self.station.vehicle.failsafe_counts.summary(now)}
        return {f.name: held[f.name] for f in failsafe.failsafes() if f.name in held}

    def summary(self) -> dict:
        """The step's part of ``autopilot.json`` (the runner adds its loop and links)."""
        counters = dict(self.counters)
        counters["esc_status"] = self.can.esc_status
        return {
            "scenario": self.view.name,
            "controller": self.control.name,
            "tracking": self.recorder.tracking.summary(),
            "steady_after_s": self.steady_after_s,
            "t_start_s": self.t_start,
            "t_last_s": self.t_last_s,
            "counters": counters,
            "failsafe_at_end": self.failsafe,
            "failsafes": self.failsafe_counts(),
            "failsafe_texts_not_sent": self.failsafes.suppressed,
            "events": self.events,
            "navigation": dict(self.nav.stats),
            "battery": self.can.battery.summary(),
            "trust": {**self.nav.summary(), "can": self.can.monitor.summary(), "can_conflicts": self.can_conflicts},
            "gcs_seen": self.gcs.seen.summary() if self.gcs is not None else [],
            "outside_inputs": self.gcs.outside.summary() if self.gcs is not None else OutsideChanges().summary(),
        }
