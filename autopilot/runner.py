"""The autopilot runner: MAVLink navigation in, DroneCAN thruster commands out.

``AutopilotRunner`` wires the pure cores (navigation
estimator, guidance, controller, allocation) to a MAVLink link and a CAN bus and runs the
controller at a fixed rate on one clock:

- lockstep: the clock is the simulated time of the last ``SYSTEM_TIME`` tick the SITL
  sent; a step runs as soon as its deadline has come on that clock;
- real time: the clock is the monotonic wall clock (times a speed-up factor).

Both use the same loop (receive until the next deadline, then run every step that is
due); ``core.scheduler`` keeps the deadlines without drift and counts overruns.

Every step sends one ``RawCommand``. Failsafes (``autopilot/failsafe.py``, in their priority
order): a navigation source that keeps being rejected (``navigation.trust``), navigation
older than ``nav_timeout_s``, or no MAVLink input from the source for ``source_timeout_s``
of wall time, gives zero thrust; a ground-station loss is the vehicle's (``gcs/vehicle.py``).
Each failsafe is an event on entry and one on exit (``failsafe_events``: by its registered
name, STATUSTEXT rate-limited, counted in the summary). A non-finite value never reaches the bus (the allocator maps it to
zero). Only the configured source's messages count (its ``SYSTEM_TIME`` is the lockstep
clock). On CAN, ESC feedback comes only from the configured ESC node and BatteryInfo only from
the battery node (``battery_monitor``: the low-battery failsafe is the vehicle's), and a node-id
conflict or a second RawCommand publisher (``can_monitor``) is an event and the configured action
(disarm or HOLD). The source's trusted ``GPS_RAW_INT`` goes on to the ground station.
"""


from __future__ import annotations

import dataclasses
import functools
import gc
import math
import operator
import os
from array import array
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from drivers.dronecan_codec import (HEALTH_OK, HEALTH_WARNING, MODE_OPERATIONAL, NODE_STATUS_DTID, RAW_COMMAND_DTID,
                                    BatteryInfo, Decoder, EscStatus, TransferIdCounter, encode_node_status,
                                    encode_raw_command)
from drivers.mavlink_link import MavlinkLink
from drivers import json_files
from core.recording import PATHS, SIGNAL_PATHS
from core.recording_sink import RecordingConfig, RecordingSink
from drivers.tlog import TlogWriter
from core.metrics import TrackingMetrics, steady_start
from core.process_args import clock_name, loop_cpu_s

from . import failsafe
from .failsafe_events import EXIT, FailsafeCounts, FailsafeSlot, TextLimiter
from .geofence import Geofence, load_fence_file
from .gcs.fence_items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY
from .gcs.mission_items import MISSION_TYPE_MISSION
from .allocation import TwinThrusterAllocator
from .battery_monitor import BatteryMonitor
from .reversal_guard import ReversalGuard
from .can_monitor import CanMonitor
from core.interface import SIGNALS
from .params.apply import apply_changes, build_param_table
from .params.configs import effective_configs
from .params.files import load_params, save_params
from .gcs.identity import uid_for
from .modes import mode as find_mode
from .gcs.pilot import Pilot
from .gcs.sensor_status import gps_raw_of
from .gcs.station import MAX_MISSION_ITEMS, GroundStation
from .gcs.telemetry import TelemetryRates, VehicleState
from .gcs.mavlink_enums import Severity
from .gcs.router import requires_signature
from .gcs.vehicle import VehicleContext, vehicle_settings
from .navigation.estimator import NavEstimator
from .navigation.trust import NavTrust
from .outside import GcsSeen, OutsideChanges, VehicleMark
from .setup import AutopilotSetup
from core.scheduler import FixedRateSchedule, steps_per_period


_signals_of = operator.attrgetter(*SIGNALS)   # ControlOutput -> its SIGNALS, in order


def _rss_mb() -> float:
    """Resident memory of this process [MB] (Linux /proc; NaN elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return math.nan


#: at most this many ground-station messages are taken per control step (a flood waits in
#: the socket buffer, and what overflows it is lost, not the loop's rate)
GCS_MESSAGES_PER_STEP = 64


def _pilot_settings(configs) -> dict:
    """The pilot's guidance and manual limits from the parameters (its attribute names)."""
    g, man = configs.guidance, configs.manual
    return dict(speed_mps=g.speed_mps, turn_radius_m=g.turn_radius_m, accel_mps2=g.accel_mps2,
                acceptance_radius_m=g.acceptance_radius_m, loiter_radius_m=g.loiter_radius_m,
                hold_heading_deg=g.hold_heading_deg,
                manual_thrust_N=man.thrust_max_N, manual_yaw_Nm=man.yaw_max_Nm)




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
    from .gcs.mission_items import validate_mission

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


def _rebuild_controller(old, configs, view, switched: bool):
    """The controller with new parameters; its state carries over unless the controller
    type changed (``registry.rebuild``)."""
    from .control import registry
    from .params.configs import member_of

    name = configs.controller
    params = getattr(configs, member_of(registry.entry(name).table))
    return registry.rebuild(old, name, params, view.model, configs.box, switched)


class AutopilotRunner:
    def __init__(self, setup: AutopilotSetup, mav: MavlinkLink, bus, clock, controller: str | None = None,
                 out_dir: Path | None = None, stop=None, log: Callable[[str], None] | None = None,
                 sink: RecordingSink | None = None, t_final_s: float | None = None,
                 gcs: MavlinkLink | None = None, tlog: TlogWriter | None = None,
                 param_file: Path | None = None, mission_file: Path | None = None) -> None:
        self.setup = setup
        self.scenario = scenario = setup.view     # the autopilot's view of the scenario, nothing more
        self.cfg = setup.config
        if not scenario.thrusters:
            raise ValueError(f"vessel {scenario.vessel_name} has no [[thrusters]] to allocate to")
        self.mav = mav
        self.bus = bus
        self.clock = clock
        self.out_dir = out_dir
        self.stop = stop
        self.log = log or (lambda line: print(f"autopilot: {line}", file=sys.stderr, flush=True))
        self.controller = setup.make_controller(controller)
        self.trajectory = setup.make_trajectory()
        self.allocator = TwinThrusterAllocator(scenario.thrusters)
        self.reversal_guard = ReversalGuard(len(scenario.thrusters))
        self._surge_N = 0.0     # the surge force the thrusters were last asked for (HOLD measures it)
        self.trust = NavTrust(self.cfg.trust_limits())
        self.estimator = NavEstimator(scenario.home, max_age_s=self.cfg.nav_timeout_s,
                                      extrapolate=self.cfg.nav_extrapolate, trust=self.trust,
                                      accel_offsets_mps2=self.cfg.accel_offsets_mps2)
        self.can_monitor = CanMonitor(self.cfg.node_id, (self.cfg.esc_node_id,),
                                      battery_node_ids=(self.cfg.battery_node_id,))
        self.battery_monitor = BatteryMonitor()   # BatteryInfo from the battery node; the BATT_* check
        self.can_conflicts: list[dict] = []   # each trip: when, why, what was done (summary)
        self._foreign_reported = 0
        self.schedule = FixedRateSchedule(scenario.dt_s, 0.0)
        self.decoder = Decoder()
        self.tid = TransferIdCounter()
        self.n_esc = len(scenario.thrusters)
        self.t_start: float | None = None
        self._t_last_s: float | None = None     # the time of the last control step
        # the failsafes as events: the STOP one in force (from the wait for the first fix on,
        # not counted) and the CAN conflict; their counts and STATUSTEXT limit
        self.fs_counts = FailsafeCounts([f.name for f in failsafe.failsafes(failsafe.Response.STOP)]
                                        + [failsafe.can_conflict.name])
        self._fs_stop = FailsafeSlot(self.fs_counts, initial=(failsafe.nav_stale.name, "waiting for navigation"))
        self._fs_can = FailsafeSlot(self.fs_counts)
        self._fs_texts = TextLimiter()
        self._fs_limits: tuple = (None, None)
        self.last_input_wall = time.monotonic()
        self.tick_wall = time.monotonic()
        self.esc_rpm = [0] * self.n_esc
        # flat float buffers: no per-row Python objects for the garbage collector to walk
        self.rows = array("d")
        self.latency_s = array("d")
        self.events: list[tuple[float, str]] = []
        self.counters = {"steps": 0, "failsafe_steps": 0, "commands_sent": 0, "esc_status": 0}
        self._node_every = steps_per_period(1.0 / self.cfg.node_status_rate_hz, scenario.dt_s)
        self._rss_every = int(round(10.0 / scenario.dt_s))   # a memory sample every 10 s
        self.t_final_s = float(t_final_s) if t_final_s is not None else scenario.t_final_s
        self.steady_after_s = steady_start(scenario.steady_after_s, self.t_final_s)
        self.tracking = TrackingMetrics(self.steady_after_s)
        # the full per-step log (autopilot.npz) only for runs with an end (lockstep); the
        # recording and the running metrics keep memory flat in long real-time runs
        self.keep_rows = clock.lockstep
        # real time: (t_s, monotonic wall s, xd_m, yd_m) per step, 32 bytes (1.6 kB/s at 50 Hz), so
        # that the run's report can pair the reference with the simulator's truth on wall time
        # without a recording (autopilot.npz ``reference_wall``)
        self.reference_wall = array("d")
        self.sink = sink if sink is not None else RecordingSink(RecordingConfig(mode="off"))
        self._rr_table = self.sink.series(
            [SIGNAL_PATHS[name] for name in SIGNALS]
            + [PATHS.thruster(i, "command") for i in range(self.n_esc)]
            + [PATHS.thruster(i, "rpm") for i in range(self.n_esc)]
            + [PATHS.nav_age, PATHS.loop_period, PATHS.loop_overruns, PATHS.reference_x, PATHS.reference_y])
        self._last_step_wall: float | None = None
        self.rss_samples: list[tuple[float, float]] = []   # (t_s, resident MB) every 10 s
        # the ground-station link: its services, telemetry out, everything on it in the .tlog
        self.gcs = gcs
        self.tlog = tlog
        self.vehicle = VehicleState(raw=(0,) * self.n_esc)
        home = scenario.home
        self.param_configs = effective_configs(
            controller or scenario.controller, model=scenario.model, box=scenario.force_box,
            controller_table=scenario.controller_table, smc_gains=setup.smc_gains(), autopilot=self.cfg,
            trajectory=self.trajectory, control_rate_hz=scenario.control_rate_hz)
        self.param_table = build_param_table(self.param_configs)
        self.param_file = param_file
        if param_file is not None:
            report = load_params(param_file, self.param_table)
            if report.file_found:
                self._event(0.0, f"parameters from {param_file}: {report.summary()}")
            self._apply_params(0.0)
        self.pilot = Pilot(self.trajectory, home, **_pilot_settings(self.param_configs))
        self.geofence = Geofence(home, self.param_configs.fence, rally=self.param_configs.rally)
        mission = load_mission_file(mission_file) if mission_file is not None else ()
        # without a link the services still run (modes, failsafes, events); its telemetry
        # streams, which nobody would receive, are off
        no_streams = TelemetryRates(**{f.name: 0.0 for f in dataclasses.fields(TelemetryRates)})
        self.station = GroundStation(gcs.mav if gcs is not None else _NullEncoder(), home, self.param_table,
                                     rates=None if gcs is not None else no_streams,
                                     initial_mode=self.cfg.start_mode, mission=mission,
                                     uid=uid_for(self.scenario.vessel_name),
                                     **vehicle_settings(self.param_configs))
        if mission_file is not None:       # a .plan's geoFence and rallyPoints
            for mission_type, items in zip((MISSION_TYPE_FENCE, MISSION_TYPE_RALLY), load_fence_file(mission_file)):
                self.station.missions.install(items, mission_type)
            self.geofence.sync(self.station.missions)
        if mission:
            self.pilot.set_mission(mission)
            self._event(0.0, f"mission of {len(mission)} item{'s' if len(mission) != 1 else ''} from {mission_file}")
        self._auto_armed = not self.cfg.start_armed
        self._xy: tuple[float, float] | None = None      # the boat's last estimated position (NED)
        self._start_checked = True                         # False from the first fix to its AUTO check
        self.station.missions.acceptance = self._upload_refusal
        #: who was heard on the ground-station link, and what outside inputs changed (summary.json)
        self.gcs_seen = GcsSeen()
        self.outside = OutsideChanges()
        self._speed_changes = 0
        self._esc_status_wall = -math.inf
        self._cpu0: dict | None = None           # CPU seconds when the loop started (loop_cpu_s)
        self._log_static()

    # -- helpers ---------------------------------------------------------------------------

    def _log_static(self) -> None:
        """Force limits as lines, the reference path over the run, once."""
        if not self.sink.enabled:
            return
        box = self.scenario.force_box
        self.sink.set_time(0.0)
        for path, value in ((PATHS.tau_u_limit_max, box.tau_u_max_N), (PATHS.tau_u_limit_min, box.tau_u_min_N),
                            (PATHS.tau_r_limit_max, box.tau_r_max_Nm), (PATHS.tau_r_limit_min, box.tau_r_min_Nm)):
            self.sink.hline(path, value)
        ts = np.arange(0.0, self.t_final_s + 1e-9, 0.5)
        ref = [self.trajectory.sample(float(t)) for t in ts]
        self.sink.map_static(reference=[(r.x_m, r.y_m) for r in ref],
                             waypoints=getattr(self.trajectory, "waypoints", None))

    def _event(self, t_s: float, text: str, announce: bool = True) -> None:
        self.events.append((t_s, text))
        self.log(f"t={t_s:.2f} s: {text}")
        if announce and getattr(self, "station", None) is not None:
            self._gcs_send(self.station.text(text[:200], Severity.WARNING if text.startswith("FAILSAFE") else Severity.INFO))
        self.sink.event(text, "WARN" if text.startswith("FAILSAFE") else "INFO",
                        t_s=t_s if math.isfinite(t_s) else 0.0)

    @property
    def failsafe(self) -> str | None:
        """The reason of the STOP failsafe in force (its latest text), or None."""
        return self._fs_stop.reason

    def _failsafe_event(self, t_s: float, key: str, text: str, ending: bool = False) -> None:
        """A failsafe's event: logged and recorded always, its STATUSTEXT through the limiter."""
        self._event(t_s, text, announce=False)
        severity = Severity.INFO if ending else Severity.WARNING
        if self._fs_texts.offer(t_s, key, text, severity):
            self._gcs_send(self.station.text(text[:200], severity))

    def _set_failsafe(self, t_s: float, hit: tuple[failsafe.Failsafe, str] | None) -> None:
        """The STOP failsafe in force at ``t_s`` (``failsafe.first``), as events."""
        ev = self._fs_stop.update(t_s, *((hit[0].name, hit[1]) if hit is not None else (None, None)))
        if ev is None:
            return
        if ev.kind == EXIT:
            why = f"{ev.name} cleared after {ev.duration_s:.2f} s" if ev.counted else f"{ev.reason} cleared"
            self._failsafe_event(t_s, "stop", f"navigation OK ({why}): tracking", ending=True)
        else:
            was = ("" if ev.previous is None else f" ({ev.previous} ended after {ev.duration_s:.2f} s)"
                   if ev.counted else " (before the first fix)")
            self._failsafe_event(t_s, "stop", f"FAILSAFE: {ev.reason}: zero thrust{was}")

    def _failsafe_limits(self) -> failsafe.FailsafeLimits:
        """The runner's (STOP) failsafes' limits from the settings in force (rebuilt when they change)."""
        cfg = self.cfg
        if self._fs_limits[0] is not cfg:
            self._fs_limits = (cfg, failsafe.FailsafeLimits(nav_timeout_s=cfg.nav_timeout_s,
                                                            source_timeout_s=cfg.source_timeout_s))
        return self._fs_limits[1]

    def _send_command(self, raw) -> None:
        try:
            for f in encode_raw_command(raw, self.cfg.node_id, self.tid.next(RAW_COMMAND_DTID)):
                self.bus.send(f)
            self.counters["commands_sent"] += 1
        except Exception as exc:  # noqa: BLE001 - the loop must survive a bus hiccup
            self.counters["can_send_errors"] = self.counters.get("can_send_errors", 0) + 1
            if self.counters["can_send_errors"] == 1:
                self.log(f"CAN send failed: {exc}")

    def _context(self, meas) -> VehicleContext:
        fresh = meas is not None and self.failsafe is None
        x, y, psi = (meas.x_m, meas.y_m, meas.psi_rad) if meas is not None else (math.nan, math.nan, math.nan)
        if meas is not None:
            self._xy = (x, y)
        fence = self.geofence
        return VehicleContext(nav_fresh=fresh, mission_valid=True,
                              escs_reporting=time.monotonic() - self._esc_status_wall < 2.0,
                              x_m=x, y_m=y, psi_rad=psi, mission_count=len(self.pilot.mission) or None,
                              battery_low=self.battery_monitor.low_reason,
                              battery_critical=self.battery_monitor.critical_reason,
                              fence_breach=fence.breach(x, y) if fence.active else None, rally_xy=fence.rally_xy,
                              rally_include_home=fence.rally.include_home,
                              mission_refusal=functools.partial(self._mission_fence_refusal, (x, y))
                              if fence.active and meas is not None else None,
                              goal_refusal=functools.partial(fence.goal_refusal, (x, y))
                              if fence.active and meas is not None else None)

    def _check_start_in_auto(self, now_s: float, meas) -> None:
        """A scenario that starts in AUTO flies what AUTO's entry would have checked: with the
        fence on, a mission (or the scenario's trajectory) that leaves it is not flown: HOLD."""
        vm = self.station.vehicle
        for text in self.geofence.sync(self.station.missions):
            self._event(now_s, text, announce=False)
        if vm.mode != "AUTO" or not self.geofence.active or meas is None:
            return
        if self.pilot.mission:
            why = self._mission_fence_refusal((meas.x_m, meas.y_m), None)
        else:
            why = self.geofence.trajectory_refusal(self.trajectory, self.t_final_s)
        if why is not None:
            vm.set_mode("HOLD", now_s, self._context(meas), reason=f"AUTO refused at the start: {why}", force=True)
            self._event(now_s, f"Fence: AUTO refused at the start: {why}")

    def _upload_refusal(self, items, mission_type: int) -> str | None:
        """A mission uploaded while AUTO flies would replace the one flown at once: refused
        (MAV_MISSION_DENIED) when its planned reference from where the boat is leaves the fence."""
        if mission_type != MISSION_TYPE_MISSION or not items or self.station.vehicle.mode != "AUTO" or not self.geofence.active \
                or self._xy is None:
            return None
        why = self.geofence.mission_refusal(self.pilot.plan_mission(self._xy, 0, items=items),
                                            self.station.missions.numbering.offset)
        return None if why is None else f"Mission refused in AUTO: {why}"

    def _mark(self) -> VehicleMark:
        """What an outside input can change, now (``autopilot.outside``)."""
        vm, st = self.station.vehicle, self.station
        return VehicleMark(vm.mode, vm.armed, st.missions.changed, st.param_service.stats["sets_accepted"],
                           vm.guided_seq, vm.speed_changes, bool(getattr(self.gcs, "signing", False)),
                           vm.stats["manual_inputs"] if find_mode(vm.mode).uses_sticks else None,
                           vm.stats["gcs_losses"])

    def _mission_fence_refusal(self, start_xy: tuple[float, float], start_seq: int | None) -> str | None:
        """Why the active mission (the station's: an upload in this step counts), planned from
        ``start_xy`` and item ``start_seq`` (None: its current one), may not start."""
        missions = self.station.missions
        if not missions.mission:
            return None
        seq = missions.current_seq if start_seq is None else start_seq
        return self.geofence.mission_refusal(self.pilot.plan_mission(start_xy, seq, items=missions.mission),
                                             missions.numbering.offset)

    def _gcs_send(self, msgs) -> None:
        if self.gcs is None:
            return
        for msg in msgs:
            try:
                self.gcs.send(msg)
            except (OSError, ValueError):
                self.counters["gcs_send_errors"] = self.counters.get("gcs_send_errors", 0) + 1
                continue
            if self.tlog is not None:
                self.tlog.write(msg)

    def _ground_station(self, now_s: float, meas, ctx, raw, ref_row) -> None:
        """Receive and answer the ground station, stream telemetry, take its changes."""
        v = self.vehicle
        vm = self.station.vehicle
        v.t_s, v.raw, v.failsafe = now_s, raw, self.failsafe is not None
        v.armed, v.mode = vm.armed, vm.mode
        v.prearm_ok, v.escs_ok = vm.armed or not vm.prearm_failures(ctx), ctx.escs_reporting
        v.battery, v.battery_low = self.battery_monitor.state, self.battery_monitor.low_reason is not None
        v.geofence_bits = self.geofence.sys_status_bits(ctx.fence_breach is not None)
        if meas is not None:
            v.x_m, v.y_m, v.psi_rad, v.u_mps, v.v_mps, v.r_radps = (meas.x_m, meas.y_m, meas.psi_rad, meas.u_mps,
                                                                    meas.v_mps, meas.r_radps)
        if ref_row is not None:
            v.xd_m, v.yd_m = ref_row[0], ref_row[1]
            v.x_e_m, v.y_e_m = v.x_m - v.xd_m, v.y_m - v.yd_m
        if self.gcs is not None:
            for _ in range(GCS_MESSAGES_PER_STEP):  # bounded: a flood cannot stall the loop
                if (msg := self.gcs.recv(0.0)) is None:
                    break
                self.counters["gcs_received"] = self.counters.get("gcs_received", 0) + 1
                self.gcs_seen.heard(msg, now_s)
                if self.tlog is not None:
                    self.tlog.write(msg)
                before = self._mark()
                self._gcs_message(msg, now_s, ctx, v)
                self.outside.compare(before, self._mark(), now_s,
                                     f"system {msg.get_srcSystem()} ({msg.get_type()})")
        # the same services run without a link (modes, failsafes, events); _gcs_send drops
        # what they would send. A link failsafe can only trip once a ground station was heard.
        before = self._mark() if self.station.vehicle.gcs_seen else None
        self._gcs_send(self.station.poll(now_s, ctx, v))
        if before is not None and (after := self._mark()).link_failsafes != before.link_failsafes:
            self.outside.compare(before, after, now_s, "ground-station link failsafe")
        ev = self.station.drain_events()
        for t_ev, text in ev.texts:
            self._event(t_ev, text, announce=False)  # the services announced them already
        if ev.home_changed:        # a mission's NAV_RETURN_TO_LAUNCH goes to the new home
            self.pilot.home_xy = self.station.vehicle.rtl_xy
        if ev.mission_changed:
            self.pilot.set_mission(self.station.missions.mission, self.station.missions.current_seq)
        for text in self.geofence.sync(self.station.missions):
            self._event(now_s, text, announce=False)
        vm = self.station.vehicle
        if vm.speed_changes != self._speed_changes:      # DO_CHANGE_SPEED (or a mode change ending it)
            self._speed_changes = vm.speed_changes
            self.pilot.command_speed(vm.speed_mps, now_s)

    def _gcs_message(self, msg, now_s: float, ctx, v) -> None:
        """One message of the ground-station link: handled, its replies sent."""
        if msg.get_type() == "SETUP_SIGNING":
            # it reached us: signing was off, or it was signed with the key in force
            if getattr(msg, "target_system", 1) in (0, 1):
                self.gcs.enable_signing(bytes(msg.secret_key), requires_signature)
                self._event(now_s, "MAVLink signing enabled by the ground station")
            return
        try:
            replies = self.station.handle(msg, now_s, ctx, v)
        except Exception as exc:  # noqa: BLE001 - a message we failed to handle must not stop the boat
            n = self.counters["gcs_handler_errors"] = self.counters.get("gcs_handler_errors", 0) + 1
            if n == 1:
                self._event(now_s, f"ground-station message {msg.get_type()} not handled: {exc!r} (counted)")
            return
        self._gcs_send(replies)

    def _apply_params(self, now_s: float) -> None:
        """Parameter changes take effect here, at a step boundary (reset rules: docs/parameters.md)."""
        changes = self.param_table.pending_changes()
        if not changes:
            return
        res = apply_changes(self.param_configs, changes)
        for r in res.refused:
            self._event(now_s, f"parameter {r.name} = {r.value} refused ({r.reason}); {r.value_in_force} stays")
        if res.configs is not self.param_configs:
            new = res.configs
            self.param_configs = new
            self.controller = _rebuild_controller(self.controller, new, self.scenario,
                                                  switched=res.controller_switched)
            self.cfg = new.autopilot
            self.estimator.max_age_s = self.cfg.nav_timeout_s
            self.estimator.accel_offsets_mps2 = self.cfg.accel_offsets_mps2
            if getattr(self, "geofence", None) is not None:
                self.geofence.settings, self.geofence.rally = new.fence, new.rally
            # a parameter file is applied in __init__, before the pilot and the station exist
            # (they are then built from these configs)
            for obj, settings in ((getattr(self, "pilot", None), _pilot_settings),
                                  (getattr(getattr(self, "station", None), "vehicle", None), vehicle_settings)):
                if obj is not None:
                    for key, value in settings(new).items():
                        setattr(obj, key, value)
        for name in res.applied:
            self._event(now_s, f"parameter {name} = {self.param_table.get(name):g}")
        if self.param_file is not None and res.applied:
            save_params(self.param_file, self.param_table)

    def _drain_can(self) -> None:
        now_s = self.clock.now() if self.clock.now() > -math.inf else 0.0
        while True:
            try:
                msg = self.bus.recv(timeout=0.0)
            except Exception:  # noqa: BLE001
                break
            if msg is None:
                break
            dec = self.decoder.feed(msg)
            if dec is None or not self.can_monitor.feed(dec, now_s):
                continue
            if isinstance(dec, EscStatus) and dec.esc_index < self.n_esc:
                self.esc_rpm[dec.esc_index] = dec.rpm
                self._esc_status_wall = time.monotonic()
                self.counters["esc_status"] += 1
            elif isinstance(dec, BatteryInfo):
                self.battery_monitor.feed(dec, now_s)
        for t_s, reason in self.can_monitor.take_new():
            self._can_conflict(t_s, reason)
        if self._fs_can.name is not None and failsafe.can_conflict(failsafe.FailsafeInputs(
                now_s, can_conflict=self.can_monitor.condition(now_s)), self._failsafe_limits()) is None:
            ev = self._fs_can.update(now_s, None)
            self._failsafe_event(now_s, ev.name, f"{ev.name} cleared after {ev.duration_s:.2f} s (nothing "
                                                 f"offending on CAN for {self.can_monitor.hold_s:g} s)", ending=True)

    def _can_conflict(self, now_s: float, reason: str) -> None:
        """Someone else on the thruster bus: the event, its STATUSTEXT and the configured action."""
        vm = self.station.vehicle
        action = self.cfg.can_conflict_action
        before = self._mark()
        if action == "hold":
            result, _ = vm.set_mode("HOLD", now_s, self._context(self.estimator.measurement(now_s)),
                                    reason=reason, force=True)
            done = "HOLD" if result == 0 else f"HOLD refused ({result})"
        else:
            done = "disarmed" if vm.armed else "already disarmed"
            vm.disarm(now_s, reason)
        self.can_conflicts.append({"t_s": now_s, "reason": reason, "action": action, "result": done})
        self.outside.compare(before, self._mark(), now_s, f"CAN ({reason})")
        # a second kind of conflict while one holds is the same failsafe: an event, not an entry
        self._fs_can.update(now_s, failsafe.can_conflict.name, reason)
        self._failsafe_event(now_s, failsafe.can_conflict.name, f"FAILSAFE: {reason}: {done}")

    # -- one control step ------------------------------------------------------------------

    def step(self, now_s: float) -> None:
        self._t_last_s = now_s
        start = now_s if self.clock.lockstep else self.clock.now()
        meas = self.estimator.measurement(now_s)
        age = self.estimator.age_s(now_s)
        sig = ref_row = None
        hit = failsafe.first(failsafe.FailsafeInputs(
            now_s, nav_untrusted=self.trust.condition(now_s), nav_age_s=age, nav_started=self.t_start is not None,
            source_silence_s=time.monotonic() - self.last_input_wall), self._failsafe_limits(), failsafe.Response.STOP)
        if hit is None and self.t_start is None:
            self.t_start = now_s
            self._event(now_s, "first navigation fix: reference starts")
            self._start_checked = False
        self._set_failsafe(now_s, hit)
        for text, severity in self._fs_texts.due(now_s):
            self._gcs_send(self.station.text(text[:200], severity))
        self._apply_params(now_s)
        if not self._start_checked:
            self._start_checked = True
            self._check_start_in_auto(now_s, meas)
        self.battery_monitor.update(now_s, self.param_configs.battery)
        ctx = self._context(meas)
        vm = self.station.vehicle
        if not self._auto_armed and self.failsafe is None:
            # a scenario that starts armed stands for an operator who armed it: navigation is
            # checked, the ESC-feedback pre-arm check is the ground station's
            result, _ = vm.arm(now_s, dataclasses.replace(ctx, escs_reporting=True))
            self._auto_armed = result == 0
        demand = self.pilot.decide(now_s, (ctx.x_m, ctx.y_m), vm.mode, vm.armed and self.failsafe is None,
                                   hold_xy=vm.hold_xy, guided_xy=vm.guided_target, rtl_xy=vm.rtl_goal,
                                   manual=vm.manual_demand(now_s), psi_rad=ctx.psi_rad,
                                   speed_mps=math.hypot(meas.u_mps, meas.v_mps) if meas is not None else 0.0,
                                   surge_N=self._surge_N,
                                   station_heading_rad=vm.station_heading_rad if vm.station_heading_rad is not None
                                   else math.nan)
        self._gcs_send(self.station.progress(self.pilot.current_item(now_s), self.pilot.take_reached(now_s),
                                             complete=self.pilot.mission_complete))
        for t_ev, text in self.pilot.drain_events():
            self._event(t_ev, text)
        if (request := self.pilot.take_mode_request()) is not None:
            vm.set_mode(request[0], now_s, ctx, reason=request[1])
        if demand.kind == "track" and meas is not None:
            ref = demand.reference
            out = self.controller.step(meas, ref)
            alloc = self.allocator.allocate(out.tau_u_N, out.tau_r_Nm)
            raw = alloc.raw
            self._surge_N = alloc.achieved_tau_u_N
            sig = _signals_of(out)
            ref_row = (ref.x_m, ref.y_m, ref.vx_mps, ref.vy_mps)
        elif demand.kind == "manual":
            tu, tr = self.param_configs.box.saturate(demand.tau_u_N, demand.tau_r_Nm)
            raw = self.allocator.allocate(tu, tr).raw
        else:
            raw = (0,) * self.n_esc
            key = "failsafe_steps" if self.failsafe is not None else "idle_steps"
            self.counters[key] = self.counters.get(key, 0) + 1
        if demand.kind != "track":
            self._surge_N = 0.0
        raw = self.reversal_guard.apply(raw, now_s, demand.reversal_interval_s)
        self._send_command(raw)
        self._ground_station(now_s, meas, ctx, raw, ref_row)
        wall_end = time.monotonic()
        if self.clock.lockstep:
            self.latency_s.append(wall_end - self.tick_wall)
        self.counters["steps"] += 1
        wall_now = time.monotonic()
        period = (wall_now - self._last_step_wall) if (self._last_step_wall is not None and not self.clock.lockstep) \
            else self.scenario.dt_s
        self._last_step_wall = wall_now
        if sig is not None:
            self.tracking.add(now_s - self.t_start, out.x_e_m, out.y_e_m, out.saturated)
            if self.keep_rows:
                row = (now_s, meas.x_m, meas.y_m, meas.psi_rad, meas.u_mps, meas.v_mps, meas.r_radps, meas.v_dot_mps2,
                       *ref_row, *sig, *raw, *self.esc_rpm, age)
                self.rows.extend(row)
            else:
                self.reference_wall.extend((now_s, wall_now, ref_row[0], ref_row[1]))
            sink = self.sink
            if sink.enabled:
                sink.set_time(now_s)
                self._rr_table.append((*sig, *raw, *self.esc_rpm, age, period, self.schedule.overruns,
                                       ref_row[0], ref_row[1]))
                if sink.map_due():
                    sink.map(meas.x_m, meas.y_m, meas.psi_rad, target=(ref_row[0], ref_row[1]))
        self.schedule.complete(start, now_s if self.clock.lockstep else self.clock.now())
        if self.counters["steps"] % self._rss_every == 1:
            self.rss_samples.append((now_s, _rss_mb()))
        if self.counters["steps"] % self._node_every == 0:
            try:
                health = HEALTH_OK if self.failsafe is None else HEALTH_WARNING
                for f in encode_node_status(int(max(0.0, now_s)), health, MODE_OPERATIONAL, 0,
                                            self.cfg.node_id, self.tid.next(NODE_STATUS_DTID)):
                    self.bus.send(f)
            except Exception:  # noqa: BLE001
                pass

    # -- the loop --------------------------------------------------------------------------

    def _feed(self, msg) -> None:
        est = self.estimator
        now_s = self.clock.now() if self.clock.now() > -math.inf else 0.0
        if est.is_foreign(msg):
            est.feed(msg, now_s)   # counted as foreign, never used: not input, not the clock
            if len(self.trust.foreign_senders) > self._foreign_reported and self._foreign_reported < 8:
                self._foreign_reported += 1
                self._event(now_s, f"navigation from system {msg.get_srcSystem()} component "
                                   f"{msg.get_srcComponent()} ignored (the source is {est.source[0]}/{est.source[1]})")
            return
        used = est.feed(msg, now_s)
        if not used and est.trust.signature_problem(msg) is not None:
            return   # unsigned where signatures are required: not input, not the clock
        self.last_input_wall = time.monotonic()
        if used and msg.get_type() == "SYSTEM_TIME":
            self.tick_wall = self.last_input_wall
            self.clock.tick(msg.time_boot_ms / 1000.0)
        elif used and msg.get_type() == "GPS_RAW_INT":   # the trusted source's: passed on to the GCS
            self.vehicle.gps = gps_raw_of(msg, now_s)

    def run(self) -> int:
        mode = clock_name(self.clock.lockstep, getattr(self.clock, "speedup", None))
        self.log(f"{self.scenario.name}: controller {self.controller.name} at {1 / self.scenario.dt_s:g} Hz, {mode}")
        silent_logged = False
        gc.collect()
        gc.freeze()  # start-up objects out of the collector's way: no pauses in the loop
        self._cpu0 = loop_cpu_s()
        while not (self.stop is not None and self.stop.stop):
            msg = self.mav.recv(timeout_s=self.clock.receive_timeout(self.schedule.next_deadline_s))
            if msg is not None:
                self._feed(msg)
                silent_logged = False
            stepped = False
            while self.schedule.due(self.clock.now()):
                self.step(self.schedule.next_deadline_s if self.clock.lockstep else self.clock.now())
                stepped = True
            if stepped or msg is None:
                self._drain_can()  # ESC feedback, off the sensor-to-command path
            # before the first fix the state is "waiting for navigation" (whenever the SITL starts)
            silent = self.clock.lockstep and self.t_start is not None and failsafe.source_silent(failsafe.FailsafeInputs(
                source_silence_s=time.monotonic() - self.last_input_wall), self._failsafe_limits())
            if silent:
                if not silent_logged:
                    now = self.clock.now()
                    self._set_failsafe(now if now > -math.inf else 0.0, (failsafe.source_silent, silent))
                    self._send_command((0,) * self.n_esc)
                    silent_logged = True
        self.log(f"stopped by {self.stop.reason if self.stop else 'request'}")
        self.write()
        self.sink.close()
        return 0

    def failsafe_counts(self) -> dict[str, dict]:
        """Per registered failsafe, in priority order: entries, total and longest time held
        [s] (the runner's and the vehicle's; an active one up to the last step)."""
        now = self._t_last_s
        held = {**self.fs_counts.summary(now), **self.station.vehicle.failsafe_counts.summary(now)}
        return {f.name: held[f.name] for f in failsafe.failsafes() if f.name in held}

    def summary(self) -> dict:
        lat = sorted(self.latency_s)

        def q(p):
            return lat[min(len(lat) - 1, int(math.ceil(p * len(lat))) - 1)] if lat else None

        return {
            "scenario": self.scenario.name,
            "controller": self.controller.name,
            "mode": "lockstep" if self.clock.lockstep else "realtime",
            "loop": self.schedule.stats(),
            "tracking": self.tracking.summary(),
            "steady_after_s": self.steady_after_s,
            "t_start_s": self.t_start,
            "t_last_s": self._t_last_s,
            "stopped_by": self.stop.reason if self.stop is not None and self.stop.stop else None,
            "latency_tick_to_can_s": {"p50": q(0.5), "p99": q(0.99), "samples": len(lat)},
            "counters": self.counters,
            "failsafe_at_end": self.failsafe,
            "failsafes": self.failsafe_counts(),
            "failsafe_texts_not_sent": self._fs_texts.suppressed,
            "rss_mb": self.rss_samples,
            "events": self.events,
            "mavlink": dict(self.mav.stats),
            "gcs": dict(self.gcs.stats) if self.gcs is not None else None,
            "gcs_url": getattr(self.gcs, "url", None),
            "gcs_local_address": getattr(self.gcs, "local_address", None),
            "gcs_seen": self.gcs_seen.summary(),
            "outside_inputs": self.outside.summary(),
            "tlog": str(self.tlog.path) if self.tlog is not None else None,
            "recording": self.sink.drop_counts(),
            "loop_cpu_s": loop_cpu_s(self._cpu0),
            "can_decoder": dict(self.decoder.stats),
            "can_decoder_last_error": self.decoder.last_error,
            "navigation": dict(self.estimator.stats),
            "battery": self.battery_monitor.summary(),
            "trust": {"navigation_foreign_senders": sorted(self.trust.foreign_senders)[:64],
                      "navigation_resumed": self.trust.resumed, "navigation_backlog": self.trust.backlog,
                      "can": self.can_monitor.summary(), "can_conflicts": self.can_conflicts},
        }

    def write(self) -> None:
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        cols = (["t_s", "x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps", "v_dot_mps2",
                 "xd_m", "yd_m", "vxd_mps", "vyd_mps"] + [f"sig_{s}" for s in SIGNALS]
                + [f"raw_{i}" for i in range(self.n_esc)] + [f"esc_rpm_{i}" for i in range(self.n_esc)] + ["nav_age_s"])
        data = np.frombuffer(self.rows, dtype=float).reshape(-1, len(cols)) if self.rows else np.zeros((0, len(cols)))
        np.savez_compressed(self.out_dir / "autopilot.npz", columns=np.array(cols), data=data,
                            reference_wall=np.frombuffer(self.reference_wall, dtype=float).reshape(-1, 4),
                            loop_period_s=np.asarray(self.schedule.periods_s),
                            loop_step_s=np.asarray(self.schedule.durations_s))
        json_files.write(self.out_dir / "autopilot.json", self.summary())

