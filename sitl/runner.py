"""The SITL runner: the simulated boat behind the wires a real boat has.

``SitlRunner`` is the thin shell around one ``sitl.step.SitlStep`` (the stages: navigation
source, CAN feedback, command intake, actuator, battery, hull and environment, truth log):
it owns the links (MAVLink out, the CAN bus in and out, framing with
``drivers.dronecan_codec``), the wall clock and the loop, and calls the step's stages in
the lockstep order at the scenario's control period ``T``.

Time: the SITL is the time master. Each step ``k`` at ``t_k = k T`` it publishes the
sensor messages due, then ``SYSTEM_TIME(time_boot_ms = t_k)`` as the step's tick, then

- lockstep: waits for the autopilot's ``RawCommand`` for that step (deterministic, as fast
  as the machine allows). If none arrives within ``lockstep_timeout_s`` of wall time the
  autopilot is taken as gone and the simulation runs free (its ESC timeout then stops the
  thrusters, in simulated time); a later command puts it back in lockstep;
  With a ``speedup`` N the lockstep is also paced: a step never ends before
  ``(k + 1) T / N`` of wall time (at most N times real time, for a ground station or a
  person watching), and after a stall of the host it resumes the pace without catching up.
  Pacing changes only when a step ends, never what it computes: a paced run equals an
  unpaced one;
- real time: waits for the wall-clock deadline ``t0 + (k + 1) T / speedup``, taking
  whatever commands arrive meanwhile.

Then the ESCs and the hull advance over ``[t_k, t_k + T]`` with the commands held.
"""


from __future__ import annotations

import gc
import sys
import time
from pathlib import Path
from typing import Callable

from drivers import json_files
from core.process_args import check_speedup, clock_name, loop_cpu_s, stage_clock
from core.recording import PATHS
from core.scheduler import steps_per_period
from core.stage_times import SITL_CAN_FEEDBACK, SITL_MAVLINK_OUT, SITL_NAVIGATION, SITL_RECEIVE, SITL_STAGES
from core.recording_sink import RecordingSink
from drivers.dronecan_codec import Decoder, TransferIdCounter, frames_of
from drivers.protocols import CanPort, MavlinkPublisher
from drivers.signals import StopFlag

from .setup import SitlSetup
from .step import SitlStep


class SitlRunner:
    """One simulated run; ``run()`` returns the process exit code."""

    def __init__(self, setup: SitlSetup, mav: MavlinkPublisher, bus: CanPort, lockstep: bool = True, speedup: float | None = None,
                 out_dir: Path | None = None, stop: StopFlag | None = None,
                 log: Callable[[str], None] | None = None, t_final_s: float | None = None,
                 sink: RecordingSink | None = None) -> None:
        check_speedup(speedup)
        self.setup = setup
        self.scenario = scenario = setup.view        # the SITL's view of the scenario, nothing more
        self._stage_clock, self._stage_cpu = stage_clock()
        self.plant = SitlStep(setup, sink, clock_ns=self._stage_clock)
        self.times = self.plant.times        # each stage's cost per step (core.stage_times)
        self._times_every = steps_per_period(1.0, scenario.dt_s)
        self._rr_times = self.plant.sink.series([PATHS.stage("sitl", name) for name in SITL_STAGES])
        self.mav = mav
        self.bus = bus
        self.lockstep = lockstep
        # real time: 1x unless told; lockstep: unpaced unless told (then at most N x real time)
        self.speedup = float(speedup) if speedup is not None else (None if lockstep else 1.0)
        self.out_dir = out_dir
        self.stop = stop or StopFlag()
        self.log = log or (lambda line: print(f"sitl: {line}", file=sys.stderr, flush=True))
        self.cfg = setup.config
        self.sink = self.plant.sink
        self.decoder = Decoder()
        self.tid = TransferIdCounter()
        self.dt = scenario.dt_s
        self.n_steps = int(round((t_final_s if t_final_s is not None else scenario.t_final_s) / self.dt))
        self.autopilot_present = lockstep
        self.wait_s = 0.0
        self._cpu0: dict | None = None           # CPU seconds when the loop started (loop_cpu_s)
        self.counters = {"commands": 0, "lockstep_timeouts": 0, "free_running_steps": 0, "can_frames_in": 0,
                         "foreign_commands": 0}

    # -- CAN -------------------------------------------------------------------------------

    def _take_frame(self, msg, t_s: float, timed: bool = True) -> bool:
        """Feed one received frame; True if it completed the autopilot's command (the plant's
        command intake: ``sitl/command_intake.py``); ``timed``: its cost is the receive stage's."""
        if msg is None:
            return False
        t0 = self._stage_clock()
        self.counters["can_frames_in"] += 1
        dec = self.decoder.feed(msg)
        ok = dec is not None and self.plant.command(dec, t_s)
        if timed:
            self.times.pending(SITL_RECEIVE, self._stage_clock() - t0)
        return ok

    def _drain(self, t_s: float) -> int:
        """Take every frame already received; returns the number of the autopilot's commands."""
        n = 0
        t0 = self._stage_clock()
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                self.times.pending(SITL_RECEIVE, self._stage_clock() - t0)
                return n
            n += self._take_frame(msg, t_s, False)

    def _wait_command(self, t_s: float) -> None:
        """Lockstep: block until the autopilot's command arrives (or the wall timeout)."""
        deadline = time.monotonic() + self.cfg.lockstep_timeout_s
        while not self.stop.stop:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.counters["lockstep_timeouts"] += 1
                self.autopilot_present = False
                self.log(f"t={t_s:.2f} s: no thruster command for {self.cfg.lockstep_timeout_s:g} s (wall): "
                         f"running free; the ESCs stop after their {self.cfg.esc_timeout_s:g} s timeout")
                return
            if self._take_frame(self.bus.recv(timeout=min(remaining, 0.1)), t_s):
                return

    def _pace(self, k: int, t_s: float) -> None:
        """Paced lockstep: end step ``k`` no earlier than its wall-clock slot; after a stall
        (more than one step late) the slots restart from now rather than catching up."""
        slot = self.dt / self.speedup
        deadline = self._pace_origin + (k + 1) * slot
        now = time.monotonic()
        if now > deadline + slot:
            self._pace_origin = now - (k + 1) * slot
            return
        self._wait_deadline(deadline, t_s)

    def _wait_deadline(self, wall_deadline: float, t_s: float) -> None:
        while not self.stop.stop:
            remaining = wall_deadline - time.monotonic()
            if remaining <= 0.0:
                return
            self._take_frame(self.bus.recv(timeout=min(remaining, 0.05)), t_s)

    def _publish_can(self, k: int) -> None:
        for pub in self.plant.feedback_due(k):
            try:
                for f in frames_of(pub, self.tid.next(pub.dtid)):
                    self.bus.send(f)
            except Exception as exc:  # a full or closed bus must not kill the simulation
                self.counters["can_send_errors"] = self.counters.get("can_send_errors", 0) + 1
                if self.counters["can_send_errors"] == 1:
                    self.log(f"CAN send failed: {exc}")

    # -- MAVLink ---------------------------------------------------------------------------

    def _send_mav(self, msg) -> None:
        try:
            if isinstance(msg, list):
                self.mav.send_many(msg)
            else:
                self.mav.send(msg)
        except (OSError, ValueError) as exc:
            self.counters["mavlink_send_errors"] = self.counters.get("mavlink_send_errors", 0) + 1
            if self.counters["mavlink_send_errors"] == 1:
                self.log(f"MAVLink send failed: {exc}")

    # -- the loop --------------------------------------------------------------------------

    def run(self) -> int:
        sc = self.scenario
        plant = self.plant
        dt = self.dt
        n = self.n_steps
        times = self.times
        gc.collect()
        gc.freeze()  # start-up objects out of the collector's way: no pauses in the loop
        self._cpu0 = loop_cpu_s()
        wall0 = self._pace_origin = time.monotonic()
        self.log(f"{sc.name}: {sc.vessel.name}, {n} steps of {dt:g} s, {clock_name(self.lockstep, self.speedup)}")
        k_done = -1
        for k in range(n + 1):
            if self.stop.stop:
                self.log(f"stopped by {self.stop.reason} at t={k * dt:.2f} s")
                break
            t = k * dt
            self._drain(t)
            times.start()
            msgs = plant.publish(k)
            times.lap(SITL_NAVIGATION)
            self._send_mav(msgs)  # the step's sensor messages and its tick, one datagram
            plant.log.add_wall(time.monotonic())
            sent_epoch_s = time.time() if self.sink.enabled else None   # the recording's wall time of x_k
            # off the critical path: the autopilot is computing this step's command now
            if (hb := plant.heartbeat(k)) is not None:
                self._send_mav(hb)
            times.lap(SITL_MAVLINK_OUT)
            self._publish_can(k)
            times.lap(SITL_CAN_FEEDBACK)
            if k == n:  # the final state: nothing more is applied
                k_done = k
                plant.finish(k, sent_epoch_s)
                break
            if self.lockstep and self.autopilot_present:
                w0 = time.monotonic()
                self._wait_command(t)
                self.wait_s += time.monotonic() - w0
                if self.speedup is not None:
                    self._pace(k, t)
            else:
                if self.lockstep:
                    self.counters["free_running_steps"] += 1
                    if self._drain(t):
                        self.autopilot_present = True  # commands are back: lockstep again
                else:
                    self._wait_deadline(wall0 + (k + 1) * dt / self.speedup, t)
            ok = plant.advance(k, sent_epoch_s)
            times.commit()
            if k % self._times_every == 0 and self.sink.enabled:
                self.sink.set_time(t, wall_s=sent_epoch_s)
                self._rr_times.append(tuple(times.window_means_us()))
            k_done = k
            if not ok:
                self.log(f"t={t:.2f} s: the simulation diverged (non-finite state or beyond 1e9)")
                self._write(k, wall0)
                return 3
        self._write(k_done, wall0)
        self.sink.close()
        return 0

    def _write(self, k_last: int, wall0: float) -> None:
        wall = time.monotonic() - wall0
        m = max(0, k_last + 1)
        t_final = (m - 1) * self.dt if m else 0.0
        counters = dict(self.counters)
        counters.update(self.plant.intake.counters)
        summary = {
            "steps": m,
            "t_final_s": float(t_final),
            "completed": m == self.n_steps + 1,
            "stopped_by": self.stop.reason or None,
            "wall_s": wall,
            "lockstep_wait_s": self.wait_s,
            "loop": {"steps": m, "stages_us": self.times.summary(),
                     "stages_clock": "thread_cpu" if self._stage_cpu else "monotonic"},
            "realtime_factor": (float(t_final) / wall) if m and wall > 0 else None,
            "counters": counters,
            **self.plant.summary(),
            "can_decoder": dict(self.decoder.stats),
            "can_decoder_last_error": self.decoder.last_error,
            "mavlink": dict(self.mav.stats),
            "recording": self.sink.drop_counts(),
            "loop_cpu_s": loop_cpu_s(self._cpu0),
        }
        self.log(f"done: {summary['t_final_s']:.2f} s simulated in {wall:.2f} s, "
                 f"{counters['commands']} commands, {self.decoder.stats.get('malformed', 0)} malformed CAN frames")
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.plant.log.save(self.out_dir / "sitl.npz")
        json_files.write(self.out_dir / "sitl.json", summary)
