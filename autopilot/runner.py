"""The autopilot runner: MAVLink navigation in, DroneCAN thruster commands out.

``AutopilotRunner`` is the thin shell around one ``autopilot.step.AutopilotStep`` (the
stages: navigation intake, failsafes, parameters, modes, control, allocation and the CAN
command, ground station, record): it owns the links (the navigation MAVLink link, the CAN
bus with its framing, ``drivers.dronecan_codec``, the ground-station link and ``.tlog``),
the clock and the loop, and runs the step at a fixed rate on one clock:

- lockstep: the clock is the simulated time of the last ``SYSTEM_TIME`` tick the SITL
  sent; a step runs as soon as its deadline has come on that clock;
- real time: the clock is the monotonic wall clock (times a speed-up factor).

Both use the same loop (receive until the next deadline, then run every step that is
due); ``core.scheduler`` keeps the deadlines without drift and counts overruns. Every step
sends one command; ESC and battery feedback are drained after the steps, off the
sensor-to-command path. A navigation source silent for ``source_timeout_s`` of wall time
in lockstep stops the thrusters at once (the step's failsafe; docs/failsafes.md).
"""


from __future__ import annotations

import gc
import math
import os
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from core.process_args import clock_name, loop_cpu_s, stage_clock
from core.recording import PATHS
from core.recording_sink import RecordingSink
from core.scheduler import FixedRateSchedule, steps_per_period
from core.stage_times import AP_RECEIVE, AUTOPILOT_STAGES
from drivers.dronecan_codec import (HEALTH_OK, HEALTH_WARNING, MODE_OPERATIONAL, NODE_STATUS_DTID, Decoder,
                                    Publication, TransferIdCounter, frames_of)
from drivers import json_files
from drivers.protocols import CanPort, Clock, MavlinkPort
from drivers.tlog import TlogWriter

from .recorder import columns
from .setup import AutopilotSetup
from .step import AutopilotStep, load_mission_file  # noqa: F401 (load_mission_file: tools.run checks a file)


def _rss_mb() -> float:
    """Resident memory of this process [MB] (Linux /proc; NaN elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return math.nan


class AutopilotRunner:
    def __init__(self, setup: AutopilotSetup, mav: MavlinkPort, bus: CanPort, clock: Clock, controller: str | None = None,
                 out_dir: Path | None = None, stop=None, log: Callable[[str], None] | None = None,
                 sink: RecordingSink | None = None, t_final_s: float | None = None,
                 gcs: MavlinkPort | None = None, tlog: TlogWriter | None = None,
                 param_file: Path | None = None, mission_file: Path | None = None) -> None:
        self.scenario = scenario = setup.view
        self.mav = mav
        self.bus = bus
        self.clock = clock
        self.out_dir = out_dir
        self.stop = stop
        self.log = log or (lambda line: print(f"autopilot: {line}", file=sys.stderr, flush=True))
        self.tlog = tlog
        # the full per-step log (autopilot.npz) only for runs with an end (lockstep); the
        # recording and the running metrics keep memory flat in long real-time runs
        self._stage_clock, self._stage_cpu = stage_clock()
        self.pipeline = AutopilotStep(setup, controller, keep_rows=clock.lockstep, t_final_s=t_final_s, sink=sink,
                                      gcs=gcs, tlog=tlog, param_file=param_file, mission_file=mission_file,
                                      log=self.log, wall_s=time.monotonic(), clock_ns=self._stage_clock)
        self.times = self.pipeline.times      # each stage's cost per step (core.stage_times)
        self.sink = self.pipeline.sink
        self.schedule = FixedRateSchedule(scenario.dt_s, 0.0, tolerance_s=clock.tolerance_s)
        self.decoder = Decoder()
        self.tid = TransferIdCounter()
        self.latency_s: list[float] = []
        self.link_counters: dict[str, int] = {"commands_sent": 0}
        self._node_every = steps_per_period(1.0 / setup.config.node_status_rate_hz, scenario.dt_s)
        self._rss_every = int(round(10.0 / scenario.dt_s))   # a memory sample every 10 s
        self.rss_samples: list[tuple[float, float]] = []   # (t_s, resident MB) every 10 s
        self._last_step_wall: float | None = None
        # the stages' mean cost [us] on the recording, once a simulated second
        self._times_every = steps_per_period(1.0, scenario.dt_s)
        self._rr_times = self.sink.series([PATHS.stage("autopilot", name) for name in AUTOPILOT_STAGES])
        self._cpu0: dict | None = None           # CPU seconds when the loop started (loop_cpu_s)

    # -- what the tests and tools read (the step's) -------------------------------------------

    @property
    def controller(self):
        return self.pipeline.control.controller

    @property
    def station(self):
        return self.pipeline.station

    @property
    def pilot(self):
        return self.pipeline.pilot

    @property
    def estimator(self):
        return self.pipeline.nav.estimator

    @property
    def param_table(self):
        return self.pipeline.params.table

    @property
    def param_configs(self):
        return self.pipeline.params.configs

    @property
    def cfg(self):
        return self.pipeline.cfg

    @property
    def failsafe(self) -> str | None:
        return self.pipeline.failsafe

    @property
    def events(self) -> list:
        return self.pipeline.events

    @property
    def battery_monitor(self):
        return self.pipeline.can.battery

    @property
    def esc_rpm(self) -> list[int]:
        return self.pipeline.can.esc_rpm

    @property
    def gcs(self):
        return self.pipeline.gcs.gcs

    @gcs.setter
    def gcs(self, link) -> None:
        self.pipeline.gcs.gcs = link

    @property
    def last_input_wall(self) -> float:
        return self.pipeline.nav.last_input_wall

    @last_input_wall.setter
    def last_input_wall(self, wall_s: float) -> None:
        self.pipeline.nav.last_input_wall = wall_s

    @property
    def counters(self) -> dict:
        return {**self.pipeline.summary()["counters"], **self.link_counters}

    # -- the wires ----------------------------------------------------------------------------

    def _now(self) -> float:
        now = self.clock.now()
        return now if now > -math.inf else 0.0

    def _send(self, pub: Publication) -> None:
        """The step's command on the bus."""
        try:
            for f in frames_of(pub, self.tid.next(pub.dtid)):
                self.bus.send(f)
            self.link_counters["commands_sent"] += 1
        except Exception as exc:  # noqa: BLE001 - the loop must survive a bus hiccup
            n = self.link_counters["can_send_errors"] = self.link_counters.get("can_send_errors", 0) + 1
            if n == 1:
                self.log(f"CAN send failed: {exc}")

    def _drain_can(self) -> None:
        now_s = self._now()
        step = self.pipeline
        while True:
            try:
                msg = self.bus.recv(timeout=0.0)
            except Exception:  # noqa: BLE001
                break
            if msg is None:
                break
            step.feed_can(self.decoder.feed(msg), now_s, time.monotonic())
        step.after_can(now_s, time.monotonic())

    def _feed(self, msg) -> None:
        tick = self.pipeline.feed_mavlink(msg, self._now(), time.monotonic())
        if tick is not None:
            self.clock.tick(tick)

    def step(self, now_s: float) -> None:
        lockstep = self.clock.lockstep
        start = now_s if lockstep else self.clock.now()
        wall = time.monotonic()
        period = (wall - self._last_step_wall) if (self._last_step_wall is not None and not lockstep) \
            else self.scenario.dt_s
        self._last_step_wall = wall
        step = self.pipeline
        step.step(now_s, self._send, wall, period, self.schedule.overruns)
        if lockstep:
            self.latency_s.append(time.monotonic() - step.nav.tick_wall)
        self.schedule.complete(start, now_s if lockstep else self.clock.now())
        n = step.counters["steps"]
        if n % self._times_every == 0 and self.sink.enabled:
            self.sink.set_time(now_s)
            self._rr_times.append(tuple(self.times.window_means_us()))
        if n % self._rss_every == 1:
            self.rss_samples.append((now_s, _rss_mb()))
        if n % self._node_every == 0:
            try:
                health = HEALTH_OK if step.failsafe is None else HEALTH_WARNING
                for f in frames_of(Publication(NODE_STATUS_DTID, (int(max(0.0, now_s)), health, MODE_OPERATIONAL, 0),
                                               step.cfg.node_id), self.tid.next(NODE_STATUS_DTID)):
                    self.bus.send(f)
            except Exception:  # noqa: BLE001
                pass

    # -- the loop --------------------------------------------------------------------------

    def run(self) -> int:
        step = self.pipeline
        mode = clock_name(self.clock.lockstep, getattr(self.clock, "speedup", None))
        self.log(f"{self.scenario.name}: controller {step.control.name} at {1 / self.scenario.dt_s:g} Hz, {mode}")
        silent_logged = False
        gc.collect()
        gc.freeze()  # start-up objects out of the collector's way: no pauses in the loop
        self._cpu0 = loop_cpu_s()
        clock_ns = self._stage_clock
        waits = 0 if self._stage_cpu else 1      # a CPU clock does not run while the link waits
        mav, times = self.mav, self.times
        while not (self.stop is not None and self.stop.stop):
            t0, w0 = clock_ns(), mav.waited_ns
            msg = mav.recv(timeout_s=self.clock.receive_timeout(self.schedule.next_deadline_s))
            if msg is not None:
                self._feed(msg)
                silent_logged = False
            times.pending(AP_RECEIVE, clock_ns() - t0 - waits * (mav.waited_ns - w0))   # the wait left out
            stepped = False
            while self.schedule.due(self.clock.now()):
                self.step(self.schedule.next_deadline_s if self.clock.lockstep else self.clock.now())
                stepped = True
            if stepped or msg is None:
                t0 = clock_ns()
                self._drain_can()  # ESC feedback, off the sensor-to-command path
                times.pending(AP_RECEIVE, clock_ns() - t0)
            # before the first fix the state is "waiting for navigation" (whenever the SITL starts)
            if self.clock.lockstep and not silent_logged:
                reason = step.source_silence(time.monotonic())
                if reason is not None:
                    step.silent(self._now(), reason)
                    self._send(step.stop_command())
                    silent_logged = True
        self.log(f"stopped by {self.stop.reason if self.stop else 'request'}")
        self.write()
        self.sink.close()
        return 0

    def failsafe_counts(self) -> dict[str, dict]:
        return self.pipeline.failsafe_counts()

    def summary(self) -> dict:
        lat = sorted(self.latency_s)

        def q(p):
            return lat[min(len(lat) - 1, int(math.ceil(p * len(lat))) - 1)] if lat else None

        doc = self.pipeline.summary()
        doc["counters"].update(self.link_counters)
        gcs = self.pipeline.gcs.gcs
        return {
            "scenario": doc["scenario"],
            "controller": doc["controller"],
            "mode": "lockstep" if self.clock.lockstep else "realtime",
            "loop": {**self.schedule.stats(), "stages_us": self.times.summary(),
                     "stages_clock": "thread_cpu" if self._stage_cpu else "monotonic"},
            **{k: doc[k] for k in ("tracking", "steady_after_s", "t_start_s", "t_last_s")},
            "stopped_by": self.stop.reason if self.stop is not None and self.stop.stop else None,
            "latency_tick_to_can_s": {"p50": q(0.5), "p99": q(0.99), "samples": len(lat)},
            **{k: doc[k] for k in ("counters", "failsafe_at_end", "failsafes", "failsafe_texts_not_sent")},
            "rss_mb": self.rss_samples,
            "events": doc["events"],
            "mavlink": dict(self.mav.stats),
            "gcs": dict(gcs.stats) if gcs is not None else None,
            "gcs_url": getattr(gcs, "url", None),
            "gcs_local_address": getattr(gcs, "local_address", None),
            **{k: doc[k] for k in ("gcs_seen", "outside_inputs")},
            "tlog": str(self.tlog.path) if self.tlog is not None else None,
            "recording": self.sink.drop_counts(),
            "loop_cpu_s": loop_cpu_s(self._cpu0),
            "can_decoder": dict(self.decoder.stats),
            "can_decoder_last_error": self.decoder.last_error,
            **{k: doc[k] for k in ("navigation", "battery", "trust")},
        }

    def write(self) -> None:
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        rec = self.pipeline.recorder
        np.savez_compressed(self.out_dir / "autopilot.npz", columns=np.array(columns(rec.n_esc)), data=rec.data(),
                            reference_wall=np.frombuffer(rec.reference_wall, dtype=float).reshape(-1, 4),
                            loop_period_s=np.asarray(self.schedule.periods_s),
                            loop_step_s=np.asarray(self.schedule.durations_s))
        json_files.write(self.out_dir / "autopilot.json", self.summary())
