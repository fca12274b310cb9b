"""The SITL runner: the simulated boat behind the wires a real boat has.

``SitlRunner`` wires the pure cores (hull, environment, sensors,
thrusters, ESC emulation) to a MAVLink link (sensor messages out) and a CAN bus (DroneCAN
``RawCommand`` in, ``esc.Status`` and ``NodeStatus`` out), and steps them at the
scenario's control period ``T``.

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
import math
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np
from pymavlink import mavutil

from core.scheduler import steps_per_period
from core.thrusters import AMBIENT_K, generalised_forces
from drivers.dronecan_codec import (BATTERY_INFO_DTID, BATTERY_STATUS_FLAG_IN_USE, BATTERY_STATUS_FLAG_OVERLOAD,
                                    ESC_STATUS_DTID, HEALTH_OK, HEALTH_WARNING, MODE_OPERATIONAL, NODE_STATUS_DTID, Decoder,
                                    RawCommand, TransferIdCounter, encode_battery_info, encode_esc_status,
                                    encode_node_status)
from drivers.mavlink_link import MavlinkLink
from drivers import json_files
from core.recording import PATHS
from core.recording_sink import RecordingConfig, RecordingSink
from drivers.signals import StopFlag
from core.process_args import check_speedup, clock_name, loop_cpu_s

from .battery import Battery, propulsion_power_W
from .dynamics import Hull
from .setup import SitlSetup
from .thrusters import EscEmulator


_MAV = mavutil.mavlink


class SitlRunner:
    """One simulated run; ``run()`` returns the process exit code."""

    def __init__(self, setup: SitlSetup, mav: MavlinkLink, bus, lockstep: bool = True, speedup: float | None = None,
                 out_dir: Path | None = None, stop: StopFlag | None = None,
                 log: Callable[[str], None] | None = None, t_final_s: float | None = None,
                 sink: RecordingSink | None = None) -> None:
        check_speedup(speedup)
        self.setup = setup
        scenario = setup.view        # the SITL's view of the scenario, nothing more
        vessel = scenario.vessel
        if not vessel.thrusters:
            raise ValueError(f"vessel {vessel.name} has no [[thrusters]]: the SITL drives the hull through its ESCs")
        self.scenario = scenario
        self.mav = mav
        self.bus = bus
        self.lockstep = lockstep
        # real time: 1x unless told; lockstep: unpaced unless told (then at most N x real time)
        self.speedup = float(speedup) if speedup is not None else (None if lockstep else 1.0)
        self.out_dir = out_dir
        self.stop = stop or StopFlag()
        self.log = log or (lambda line: print(f"sitl: {line}", file=sys.stderr, flush=True))
        self.cfg = setup.config
        self.env = setup.make_environment()
        self.hull = Hull(vessel, self.env)
        from .sensors import SensorSuite

        self.sensors = SensorSuite(setup.sensors)
        self.esc = EscEmulator(vessel.thrusters, command_timeout_s=self.cfg.esc_timeout_s)
        self.decoder = Decoder()
        self.tid = TransferIdCounter()
        self.dt = scenario.dt_s
        self.n_steps = int(round((t_final_s if t_final_s is not None else scenario.t_final_s) / self.dt))
        self.autopilot_present = lockstep
        self.sink = sink if sink is not None else RecordingSink(RecordingConfig(mode="off"))
        self._rr_table = self.sink.series([PATHS.true_d_u, PATHS.true_d_v, PATHS.true_d_r]
                                          + [PATHS.thruster(i, "thrust") for i in range(len(vessel.thrusters))]
                                          + [PATHS.true_x, PATHS.true_y])
        self._rr_map_every = steps_per_period(0.2, self.dt)
        self._esc_every = steps_per_period(1.0 / self.cfg.esc_status_rate_hz, self.dt)
        self._node_every = steps_per_period(1.0 / self.cfg.node_status_rate_hz, self.dt)
        # the power module: the vessel's [battery], drawn by the thrusters (reported, never limiting)
        self.battery = Battery(vessel.battery) if vessel.battery is not None else None
        self._battery_every = steps_per_period(1.0 / self.cfg.battery_info_rate_hz, self.dt)
        self._rr_battery = self.sink.series([PATHS.battery_voltage, PATHS.battery_current, PATHS.battery_soc]) \
            if self.battery is not None else None
        self.wait_s = 0.0
        self._cpu0: dict | None = None           # CPU seconds when the loop started (loop_cpu_s)
        self.counters = {"commands": 0, "lockstep_timeouts": 0, "free_running_steps": 0, "can_frames_in": 0,
                         "foreign_commands": 0}

    # -- CAN -------------------------------------------------------------------------------

    def _take_frame(self, msg, t_s: float) -> bool:
        """Feed one received frame; True if it completed the autopilot's RawCommand.

        The ESCs obey every RawCommand, whoever sent it, as real DroneCAN ESCs do (they
        do not filter by source node); one from another node than the autopilot's is also
        counted in ``foreign_commands`` and does not count as the autopilot's lockstep reply.
        """
        if msg is None:
            return False
        self.counters["can_frames_in"] += 1
        dec = self.decoder.feed(msg)
        if isinstance(dec, RawCommand):
            self.esc.command(list(dec.cmd), t_s)
            if dec.source_node_id != self.cfg.autopilot_node_id:
                self.counters["foreign_commands"] += 1
                return False
            self.counters["commands"] += 1
            return True
        return False

    def _drain(self, t_s: float) -> int:
        """Take every frame already received; returns the number of RawCommands."""
        n = 0
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                return n
            n += self._take_frame(msg, t_s)

    def _wait_command(self, t_s: float) -> None:
        """Lockstep: block until a RawCommand arrives (or the wall timeout)."""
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

    def _send_frames(self, frames) -> None:
        for f in frames:
            try:
                self.bus.send(f)
            except Exception as exc:  # a full or closed bus must not kill the simulation
                self.counters["can_send_errors"] = self.counters.get("can_send_errors", 0) + 1
                if self.counters["can_send_errors"] == 1:
                    self.log(f"CAN send failed: {exc}")

    def _publish_can(self, k: int, t_s: float) -> None:
        cfg = self.cfg
        node = cfg.esc_node_id
        if k % self._esc_every == 0:
            for i in range(len(self.scenario.vessel.thrusters)):
                st = self.esc.status(i)
                self._send_frames(encode_esc_status(i, st.rpm, st.voltage_V, st.current_A, st.temperature_K,
                                                    st.power_rating_pct, st.error_count, node,
                                                    self.tid.next(ESC_STATUS_DTID)))
        if k % self._node_every == 0:
            health = HEALTH_WARNING if self.esc.timed_out else HEALTH_OK  # while the ESCs are in timeout
            self._send_frames(encode_node_status(int(t_s), health, MODE_OPERATIONAL, 0, node,
                                                 self.tid.next(NODE_STATUS_DTID)))
        if self.battery is not None:
            self._publish_battery(k, t_s)

    def _publish_battery(self, k: int, t_s: float) -> None:
        """The power module's BatteryInfo (and its own NodeStatus), as a DroneCAN PMU sends them."""
        bat, cfg = self.battery, self.cfg
        node = cfg.battery_node_id
        if k % self._battery_every == 0:
            flags = BATTERY_STATUS_FLAG_IN_USE | (BATTERY_STATUS_FLAG_OVERLOAD if bat.limited_steps else 0)
            self._send_frames(encode_battery_info(
                bat.voltage_V, bat.current_A, AMBIENT_K, bat.remaining_Wh, bat.spec.energy_Wh, 100.0 * bat.soc,
                flags, 0, 0, node, self.tid.next(BATTERY_INFO_DTID), average_power_10sec_W=bat.average_power_W,
                model_name=f"SITL {bat.spec.cells_series}S Li-ion"))
        if k % self._node_every == 0:
            self._send_frames(encode_node_status(int(t_s), HEALTH_OK, MODE_OPERATIONAL, 0, node,
                                                 self.tid.next(NODE_STATUS_DTID)))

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
        dt = self.dt
        n = self.n_steps
        x = list(self.setup.initial_state)
        thrusters = sc.vessel.thrusters
        log_t = np.zeros(n + 1)
        log_x = np.zeros((n + 1, 6))
        log_tau = np.zeros((n + 1, 2))
        log_thrust = np.zeros((n + 1, len(thrusters)))
        log_dist = np.zeros((n + 1, 3))
        log_timeout = np.zeros(n + 1, dtype=bool)
        log_last_cmd = np.full(n + 1, np.nan)
        log_wall = np.full(n + 1, np.nan)   # monotonic wall time each state was sent (the run's truth report)
        mav = self.mav.mav
        hb_every = steps_per_period(1.0 / self.cfg.heartbeat_rate_hz, dt)
        tau_u = tau_r = 0.0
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
            dist = self.env.forces_body(t, x)   # the true disturbance at t_k: IMU and log
            d = self.hull.derivative(t, x, tau_u, tau_r, dist)
            burst = self.sensors.with_gps_raw(list(self.sensors.sample(t, x, (d[3], d[4]))))
            burst.append(mav.system_time_encode(0, int(round(t * 1000.0)) & 0xFFFFFFFF))
            self._send_mav(burst)  # the step's sensor messages and its tick, one datagram
            log_wall[k] = time.monotonic()
            sent_epoch_s = time.time() if self.sink.enabled else None   # the recording's wall time of x_k
            # off the critical path: the autopilot is computing this step's command now
            if k % hb_every == 0:
                self._send_mav(mav.heartbeat_encode(_MAV.MAV_TYPE_GPS, _MAV.MAV_AUTOPILOT_INVALID, 0, 0,
                                                    _MAV.MAV_STATE_ACTIVE))
            self._publish_can(k, t)
            if k == n:  # the final state: nothing more is applied
                k_done = k
                log_t[k], log_x[k], log_tau[k], log_thrust[k] = t, x, (tau_u, tau_r), self.esc.thrusts_N()
                log_dist[k] = dist
                log_timeout[k] = self.esc.timed_out
                log_last_cmd[k] = log_last_cmd[k - 1] if k else np.nan
                if self.sink.enabled:
                    self._record(k, t, x, dist, log_thrust[k], sent_epoch_s)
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
            self.esc.step(t, dt)
            thrusts = self.esc.thrusts_N()
            tau_u, tau_r = generalised_forces(thrusts, thrusters)
            log_t[k], log_x[k], log_tau[k], log_thrust[k] = t, x, (tau_u, tau_r), thrusts
            log_dist[k] = dist
            log_timeout[k] = self.esc.timed_out
            if self.sink.enabled:
                self._record(k, t, x, log_dist[k], thrusts, sent_epoch_s)
            if self.battery is not None:
                self._draw_power(thrusts, dt)
            last = self.esc.last_command_s
            log_last_cmd[k] = np.nan if last is None else last
            x = self.hull.step(t, x, tau_u, tau_r, dt, sc.substeps)
            k_done = k
            if not all(math.isfinite(v) for v in x):
                self.log(f"t={t:.2f} s: the simulation diverged (non-finite state)")
                self._write(log_t, log_x, log_tau, log_thrust, log_dist, log_timeout, log_last_cmd, log_wall, k,
                            wall0)
                return 3
        self._write(log_t, log_x, log_tau, log_thrust, log_dist, log_timeout, log_last_cmd, log_wall, k_done, wall0)
        self.sink.close()
        return 0

    def _record(self, k: int, t: float, x, dist, thrusts, wall_s: float | None = None) -> None:
        """The truth the autopilot cannot see: disturbance forces, thrusts, position, current, wind
        (on the wall clock at ``wall_s``, when the state was sent: real-time truth pairs on it)."""
        sink = self.sink
        sink.set_time(t, wall_s=wall_s)
        self._rr_table.append((*dist, *thrusts, x[0], x[1]))
        if k % self._rr_map_every:
            return
        cur = getattr(self.env, "current_ned", None)
        if cur is not None:
            sink.map_arrows(x[0], x[1], current=cur(t))
        for part in getattr(self.env, "parts", (self.env,)):
            vel = getattr(part, "velocity_ned", None)
            if vel is not None and hasattr(part, "gust_mps"):
                sink.map_arrows(x[0], x[1], wind=vel())

    def _draw_power(self, thrusts, dt: float) -> None:
        """The step's electrical load on the battery (and its Rerun row, at the step's time)."""
        bat = self.battery
        bat.step(propulsion_power_W(thrusts, self.scenario.vessel.thrusters) + bat.spec.hotel_power_W, dt)
        self._rr_battery.append((bat.voltage_V, bat.current_A, 100.0 * bat.soc))

    def _write(self, t, x, tau, thrust, dist, timeout, last_cmd, sent_wall, k_last: int, wall0: float) -> None:
        wall = time.monotonic() - wall0
        m = max(0, k_last + 1)
        summary = {
            "steps": m,
            "t_final_s": float(t[m - 1]) if m else 0.0,
            "completed": m == self.n_steps + 1,
            "stopped_by": self.stop.reason or None,
            "wall_s": wall,
            "lockstep_wait_s": self.wait_s,
            "realtime_factor": (float(t[m - 1]) / wall) if m and wall > 0 else None,
            "counters": self.counters,
            "esc": {"accepted": self.esc.accepted_count, "rejected": self.esc.rejected_count,
                    "timeouts": self.esc.timeout_count},
            "can_decoder": dict(self.decoder.stats),
            "can_decoder_last_error": self.decoder.last_error,
            "mavlink": dict(self.mav.stats),
            "recording": self.sink.drop_counts(),
            "loop_cpu_s": loop_cpu_s(self._cpu0),
        }
        if self.battery is not None:
            bat = self.battery
            summary["battery"] = {"soc": bat.soc, "voltage_V": bat.voltage_V, "remaining_Wh": bat.remaining_Wh,
                                  "limited_steps": bat.limited_steps, **bat.stats}
        self.log(f"done: {summary['t_final_s']:.2f} s simulated in {wall:.2f} s, "
                 f"{self.counters['commands']} commands, {self.decoder.stats.get('malformed', 0)} malformed CAN frames")
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(self.out_dir / "sitl.npz", t_s=t[:m], state=x[:m], tau=tau[:m], thrust_N=thrust[:m],
                            disturbance=dist[:m], esc_timed_out=timeout[:m], last_command_s=last_cmd[:m],
                            wall_s=sent_wall[:m])
        json_files.write(self.out_dir / "sitl.json", summary)

