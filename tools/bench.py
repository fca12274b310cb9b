"""``usv bench``: speed figures as JSON (targets in README "Benchmarks").

- ``controller_step_us``: median time of one controller step, per controller, measured
  over ``--steps`` steps of the paper scenario's closed loop (inputs are real states);
- ``mavlink_receive_us``: median CPU time (this thread) to receive one step's sensor burst
  (the SITL's five messages, one datagram) through the autopilot's navigation link;
- ``inprocess_realtime_factor``: simulated seconds per wall second of the in-process
  runner on the paper scenario (controller ``asmc``), including logging, and
  ``inprocess_realtime_factor_cpu`` the same per CPU second of the process (what a loaded
  machine still measures honestly; target >= 1000 for the campaigns, issue 9);
- ``lockstep_realtime_factor``: the same through the two processes (``usv run``, lockstep,
  ``--lockstep-tf`` simulated seconds): simulated seconds per wall second of the SITL loop;
- ``stages_us``: in that run, each stage's cost per step, p50 and p99 [us], of the
  autopilot's step (receive, navigation, failsafes, modes, guidance, control, allocation,
  CAN out, telemetry, recording) and the SITL's (receive, navigation, MAVLink out, CAN
  feedback, actuator, battery, truth log, recording, hull): ``core.stage_times``; the
  real-time run's the same (``realtime_loop.stages_us``);
- ``latency_tick_to_can_s``: in that run, from the autopilot receiving a step's tick
  (``SYSTEM_TIME``, sent right after the step's sensor messages) to its ``RawCommand``
  handed to the CAN bus, median and p99;
- ``realtime_loop``: a ``--realtime`` run of ``--realtime-tf`` seconds: the autopilot's
  loop period p50/p99 and ``jitter_p99_s`` (p99 of ``|period - T|``), overruns, missed
  steps, step time p50/p99, the operations the recording writers dropped, and ``pace_error``
  (the SITL's wall time over ``tf``, minus 1: how closely real time was kept);
- ``gcs_flood``: the same real-time run with ``--flood-frames`` random and mutated MAVLink
  frames (~3300 a second) sent to the autopilot's ground-station port: ``steps_fraction``
  (control steps run over those due, run or missed: the loop keeps its rate; target >= 0.9),
  overruns, missed, frames sent and the link's ``bad_data`` (what the autopilot read and
  refused);
- ``lockstep_realtime_factor_no_rerun`` and ``rerun_logging_slowdown``: the lockstep run
  again with ``--no-rerun``, and the relative slowdown Rerun logging costs (target < 0.2);
- ``realtime_memory_mb``: the autopilot's resident memory every 10 simulated seconds of a
  x10 real-time run of ``--memory-tf`` seconds (flat: no growth with run length), with that
  run's missed steps, steady maximum tracking error and recording drops;
- ``compiled_cores``: whether the hot-path modules (``core.native.COMPILED_MODULES``) run
  as their compiled extensions (built by default where there is a C compiler,
  docs/performance.md), and why not (``why_not``; ``stale``: sources edited since the build,
  which then run as pure Python);
- ``sweep``: ``usv sweep``'s local engine on ``--sweep-cases`` cases of ``--sweep-tf`` s
  (default 16 of 600 s: the Monte Carlo's cases; short cases measure start-up and the last
  case's tail, not the engine) (asmc, the initial position varied), workers started and
  warmed first:
  ``case_overhead_fraction`` (wall time beyond the cases' own run time, scheduling,
  pickling and writing the row, per case run time; target <= 0.05) with one worker, and
  ``speedup_2_workers`` (one worker's wall time over two workers'; target >= 1.8 on 2 cores);
  ``monte_carlo_1000_projected_s``: 1000 cases of ``--tf`` seconds on two workers, projected
  from this run's in-process case time, the one-worker overhead and the two-worker speed-up
  (target <= 300 s: the issue 9 Monte Carlo), and ``monte_carlo_1000_projected_idle_s`` the
  same from the case's CPU time on two idle cores (perfect scaling assumed: on a shared
  machine wall time and the speed-up measure the other jobs).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.machinery
import json
import os
import platform
import tempfile
from pathlib import Path
import statistics
import time

from core.interface import Measurement
from core.native import COMPILED_MODULES, compiled_status
from drivers import json_files
from sitl.dynamics import Hull
from tools.inprocess import run_inprocess
from core.scenario import DEFAULT_SCENARIO
from tools.compose import Composed, load_composed

TARGETS = {"controller_step_us": 20.0, "inprocess_realtime_factor": 1000.0, "lockstep_realtime_factor": 30.0,
           "latency_tick_to_can_s.p50": 0.001, "realtime_loop.jitter_p99_s": 0.002, "rerun_logging_slowdown": 0.2,
           "gcs_flood.steps_fraction": 0.9,
           "sweep.case_overhead_fraction": 0.05, "sweep.speedup_2_workers": 1.8,
           "sweep.monte_carlo_1000_projected_s": 300.0}


def compiled_cores() -> dict:
    """Which hot-path modules are imported as compiled extensions, and why not all
    (``core.native.compiled_status``: a pure-Python install, stale sources after an edit,
    a partial build, ``USV_PURE_PYTHON=1``)."""
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    compiled = [name for name in COMPILED_MODULES
                if (getattr(importlib.import_module(name), "__file__", None) or "").endswith(suffixes)]
    status = compiled_status()
    return {"in_use": len(compiled) == len(COMPILED_MODULES), "compiled": len(compiled),
            "of": len(COMPILED_MODULES), "stale": status["stale"], "why_not": None if status["in_use"] else
            status["reason"]}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=20000, help="controller steps timed per controller")
    p.add_argument("--tf", type=float, default=600.0, help="simulated seconds for the runner figure")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    p.add_argument("--lockstep-tf", type=float, default=120.0, help="simulated seconds of the two-process lockstep run")
    p.add_argument("--realtime-tf", type=float, default=20.0, help="seconds of the real-time run (0 skips it)")
    p.add_argument("--memory-tf", type=float, default=600.0,
                   help="simulated seconds of a x10 real-time run sampling the autopilot's memory (0 skips it)")
    p.add_argument("--flood-frames", type=int, default=20000,
                   help="frames of the gcs_flood figure's hostile ground station (0 skips it)")
    p.add_argument("--floor-s", type=float, default=10.0, help="seconds of the machine_timer_floor loop")
    p.add_argument("--inprocess-only", action="store_true", help="skip the two-process figures")
    p.add_argument("--sweep-cases", type=int, default=16, help="cases of the sweep figures (0 skips them)")
    p.add_argument("--sweep-tf", type=float, default=600.0,
                   help="simulated seconds of each sweep case (600: the issue 9 Monte Carlo's)")


def check_arguments(args: argparse.Namespace) -> None:
    """Each bad figure size one line naming its flag (exit 2), before anything runs."""
    import math

    if args.steps < 100:
        raise ValueError(f"--steps must be >= 100, got {args.steps}")
    if args.sweep_cases < 0:
        raise ValueError(f"--sweep-cases must be >= 0 (0 skips the sweep figures), got {args.sweep_cases}")
    if args.flood_frames < 0:
        raise ValueError(f"--flood-frames must be >= 0 (0 skips the flood figure), got {args.flood_frames}")
    if not (math.isfinite(args.floor_s) and args.floor_s > 0):
        raise ValueError(f"--floor-s must be a number of seconds > 0, got {args.floor_s:g}")
    for flag, value, zero_ok in (("--tf", args.tf, False), ("--sweep-tf", args.sweep_tf, False),
                                 ("--lockstep-tf", args.lockstep_tf, False), ("--realtime-tf", args.realtime_tf, True),
                                 ("--memory-tf", args.memory_tf, True)):
        if not (math.isfinite(value) and (value > 0 or (zero_ok and value == 0))):
            raise ValueError(f"{flag} must be a number of seconds {'>= 0 (0 skips it)' if zero_ok else '> 0'}, "
                             f"got {value:g}")


def controller_step_us(scenario: Composed, name: str, steps: int) -> float:
    """Median wall time of ``step`` in microseconds along a real closed-loop trajectory."""
    ctrl = scenario.autopilot.make_controller(name)
    hull = Hull(scenario.sitl.view.vessel, scenario.sitl.make_environment())
    traj = scenario.autopilot.make_trajectory()
    dt = scenario.sitl.view.dt_s
    x = list(scenario.sitl.initial_state)
    tau = (0.0, 0.0)
    clock = time.perf_counter_ns
    samples = []
    for k in range(steps):
        t = k * dt
        ref = traj.sample(t)
        meas = Measurement(x[0], x[1], x[2], x[3], x[4], x[5], hull.derivative(t, x, *tau)[4])
        t0 = clock()
        out = ctrl.step(meas, ref)
        samples.append(clock() - t0)
        tau = (out.tau_u_N, out.tau_r_Nm)
        x = hull.step(t, x, tau[0], tau[1], dt)
    return statistics.median(samples) / 1000.0


def sweep_figures(scenario: str, n_cases: int, tf_s: float) -> dict:
    """The local engine's per-case overhead (one worker) and two workers' speed-up (the
    workers use no BLAS: a case is scalar Python, numpy only builds its log)."""
    from tools.campaign.cases import build_cases, read_scenario_data
    from tools.campaign.engines import LocalEngine, run_cases
    from tools.campaign.grid import Axis
    from tools.campaign.store import ResultStore

    base = read_scenario_data(scenario)
    xs = ",".join(str(float(i)) for i in range(n_cases + 2))
    cases = build_cases(base, [Axis.parse(f"initial_state.x_m={xs}")], ["asmc"], tf_s=tf_s)
    warm, timed = cases[:2], cases[2:]
    out: dict = {"cases": n_cases, "tf_s": tf_s}
    with tempfile.TemporaryDirectory(prefix="usv-bench-sweep-") as tmp:
        for workers in (1, 2):
            store = ResultStore(Path(tmp) / str(workers), ["initial_state.x_m"])
            store.open([])
            with LocalEngine(workers) as engine:
                run_cases(engine, warm[:workers], lambda c, r: None)  # workers started, imports done
                t0 = time.perf_counter()
                run_cases(engine, timed, store.add)
                wall = time.perf_counter() - t0
            store.close()
            run_s = sum(r["wall_s"] for r in store.rows)
            out[f"wall_s_{workers}_worker{'s' if workers > 1 else ''}"] = round(wall, 3)
            if workers == 1:
                out["case_run_s_mean"] = round(run_s / n_cases, 4)
                out["case_overhead_s"] = round((wall - run_s) / n_cases, 5)
                out["case_overhead_fraction"] = round((wall - run_s) / run_s, 4)
    out["speedup_2_workers"] = round(out["wall_s_1_worker"] / out["wall_s_2_workers"], 3)
    return out


def machine_timer_floor(seconds: float = 10.0, rate_hz: float = 50.0) -> dict:
    """What this machine allows any user-space loop: a bare deadline loop (select with a
    timeout, no work) at ``rate_hz``, and gaps a spinning thread sees (> 2 ms). On a
    virtual machine whose vCPUs are preempted by the host both show the host's stalls;
    ``realtime_loop`` cannot be better than this."""
    import select
    import socket

    period = 1.0 / rate_hz
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        t0 = time.monotonic()
        last = t0
        periods = []
        for k in range(1, int(seconds * rate_hz) + 1):
            deadline = t0 + k * period
            while (rem := deadline - time.monotonic()) > 0:
                select.select([sock], [], [], rem)
            now = time.monotonic()
            periods.append(now - last)
            last = now
    periods.sort()
    gaps = 0
    worst = 0.0
    t0 = last = time.monotonic()
    while (now := time.monotonic()) - t0 < min(seconds, 5.0):
        if now - last > 0.002:
            gaps += 1
            worst = max(worst, now - last)
        last = now
    return {"period_p50_s": periods[len(periods) // 2], "period_p99_s": periods[int(0.99 * len(periods)) - 1],
            "jitter_p99_s": periods[int(0.99 * len(periods)) - 1] - period,
            "spin_gaps_over_2ms_per_s": gaps / min(seconds, 5.0), "spin_worst_gap_s": worst}


def hostile_datagrams(n: int, seed: int = 42):
    """``n`` datagrams a hostile ground station sends: half random bytes (1-64), half valid
    frames of system 255 (PARAM_SET, MISSION_COUNT, MISSION_CLEAR_ALL, a forced arm) with 1-3
    distinct bit errors past the start marker; the same ones for the same ``seed``."""
    import random

    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    templates = [mav.param_set_encode(1, 1, b"LOS_K_ALONG", 5.0, 9).pack(mav),
                 mav.mission_count_encode(1, 1, 7, 0).pack(mav), mav.mission_clear_all_encode(1, 1, 0).pack(mav),
                 mav.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0).pack(mav)]
    rng = random.Random(seed)
    for i in range(n):
        if i % 2:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 64)))
        else:
            buf = bytearray(rng.choice(templates))
            for bit in rng.sample(range(8, 8 * len(buf)), rng.randint(1, 3)):
                buf[bit // 8] ^= 1 << (bit % 8)
            yield bytes(buf)


def gcs_flood_figures(frames: int, tf_s: float) -> dict:
    """``usv run otter_gcs --realtime`` for ``tf_s`` with a hostile ground station: from the
    vehicle's first HEARTBEAT, ``frames`` datagrams at about 3300 a second, half random bytes,
    half valid frames (parameter set, mission count and clear, arm) with 1-3 bit errors."""
    import contextlib
    import socket
    import sys
    import threading

    from tools.cli import main as cli

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(60.0)
    port = sock.getsockname()[1]
    sent = {"frames": 0, "s": 0.0}

    def flood() -> None:
        try:
            _, target = sock.recvfrom(4096)           # the vehicle's first datagram: where it listens
        except OSError:
            return
        t0 = time.monotonic()
        for i, data in enumerate(hostile_datagrams(frames)):
            sock.sendto(data, target)
            sent["frames"] += 1
            if i % 100 == 99:
                time.sleep(0.03)
        sent["s"] = time.monotonic() - t0

    thread = threading.Thread(target=flood, daemon=True)
    thread.start()
    with tempfile.TemporaryDirectory(prefix="usv-bench-flood-") as tmp:
        with contextlib.redirect_stdout(sys.stderr):
            code = cli(["run", "otter_gcs", "--realtime", "--tf", repr(tf_s), "--no-rerun",
                        "--gcs", f"udpout:127.0.0.1:{port}", "--out", tmp])
        thread.join(5.0)
        sock.close()
        if code != 0:
            raise RuntimeError(f"the flooded real-time run failed (exit {code})")
        ap = json.loads((Path(tmp) / "autopilot.json").read_text())
    loop = ap["loop"]
    return {"frames_sent": sent["frames"], "flood_s": round(sent["s"], 2), "bad_data": ap["gcs"]["bad_data"],
            "steps_fraction": round(loop["steps"] / max(1, loop["steps"] + loop["missed"]), 4),
            "steps": loop["steps"], "overruns": loop["overruns"], "missed": loop["missed"]}


def two_process_figures(scenario: str, lockstep_tf: float, realtime_tf: float, speedup_long_tf: float = 0.0,
                        flood_frames: int = 0) -> dict:
    """Run ``usv run`` in lockstep (and in real time) and read the figures it wrote."""
    import contextlib
    import sys

    from tools.cli import main as cli

    def usv(argv):  # its own report goes to stderr: stdout carries only the bench JSON
        with contextlib.redirect_stdout(sys.stderr):
            return cli(argv)

    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="usv-bench-") as tmp:
        lock = Path(tmp) / "lockstep"
        if usv(["run", scenario, "--lockstep", "--tf", repr(lockstep_tf), "--out", str(lock)]) != 0:
            raise RuntimeError(f"the lockstep run failed: see {lock}")
        s = json.loads((lock / "summary.json").read_text())
        out["lockstep_realtime_factor"] = round(s["sitl"]["realtime_factor"], 1)
        out["latency_tick_to_can_s"] = {k: s["latency_tick_to_can_s"][k] for k in ("p50", "p99")}
        out["stages_us"] = stage_figures(s)
        bare = Path(tmp) / "lockstep-no-rerun"
        if usv(["run", scenario, "--lockstep", "--no-rerun", "--tf", repr(lockstep_tf), "--out", str(bare)]) != 0:
            raise RuntimeError(f"the lockstep run without Rerun failed: see {bare}")
        rtf_bare = json.loads((bare / "summary.json").read_text())["sitl"]["realtime_factor"]
        out["lockstep_realtime_factor_no_rerun"] = round(rtf_bare, 1)
        out["rerun_logging_slowdown"] = round(rtf_bare / s["sitl"]["realtime_factor"] - 1.0, 3)
        if realtime_tf > 0:
            rt = Path(tmp) / "realtime"
            if usv(["run", scenario, "--realtime", "--tf", repr(realtime_tf), "--out", str(rt)]) != 0:
                raise RuntimeError(f"the real-time run failed: see {rt}")
            rs = json.loads((rt / "summary.json").read_text())
            loop = rs["loop"]
            out["realtime_loop"] = {k: loop[k] for k in ("rate_hz", "steps", "overruns", "missed", "period_p50_s",
                                                         "period_p99_s", "jitter_p99_s", "step_p50_s", "step_p99_s")}
            out["realtime_loop"]["recording_drops"] = _drops(rs)
            out["realtime_loop"]["stages_us"] = stage_figures(rs)
            out["realtime_loop"]["pace_error"] = round(rs["sitl"]["wall_s"] / realtime_tf - 1.0, 4)
            if speedup_long_tf > 0:
                long = Path(tmp) / "realtime-long"
                if usv(["run", scenario, "--realtime", "--speedup", "10", "--no-calibrate", "--tf", repr(speedup_long_tf),
                        "--out", str(long)]) != 0:
                    raise RuntimeError(f"the long real-time run failed: see {long}")
                rss = json.loads((long / "autopilot.json").read_text())["rss_mb"]
                ls = json.loads((long / "summary.json").read_text())
                out["realtime_memory_mb"] = {"t_s": [round(t, 1) for t, _ in rss], "rss_mb": [round(m, 1) for _, m in rss],
                                             "steps": ls["loop"]["steps"], "missed": ls["loop"]["missed"],
                                             "steady_max_error_m": ls.get("steady_max_error_m"),
                                             "recording_drops": _drops(ls)}
    if realtime_tf > 0 and flood_frames > 0:
        out["gcs_flood"] = gcs_flood_figures(flood_frames, max(realtime_tf, flood_frames / 3000.0 + 5.0))
    return out


def stage_figures(summary: dict) -> dict:
    """``{process: {stage: {p50, p99}}}`` [us] from a run's ``summary.json`` ``loop.stages_us``."""
    stages = (summary.get("loop") or {}).get("stages_us") or {}
    return {proc: {name: {"p50": v["p50"], "p99": v["p99"]} for name, v in (part or {}).items()}
            for proc, part in stages.items()}


def _drops(summary: dict) -> int:
    """Operations the run's recording writers dropped (a real-time loop never waits for them)."""
    return sum(part.get("dropped", 0) for part in (summary.get("recording_drops") or {}).values())


def mavlink_receive_us(bursts: int = 2000) -> float:
    """Median CPU time [us] to receive one step's sensor burst (the SITL's five messages in
    one datagram, as ``sitl.sensors`` sends them) through the autopilot's navigation link:
    the socket read, framing, decoding and pymavlink's bookkeeping."""
    import select
    import socket

    from drivers.mavlink_link import MavlinkLink, free_udp_port
    from autopilot.navigation.estimator import MESSAGES

    port = free_udp_port()
    with MavlinkLink(f"udpin:127.0.0.1:{port}", bookkeeping=False) as rx, MavlinkLink(f"udpout:127.0.0.1:{port}", source_component=220) as tx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        rx.accept_only((*MESSAGES, "HEARTBEAT"))
        m = tx.mav
        data = b"".join(x.pack(m) for x in (
            m.global_position_int_encode(1000, 634305000, 103951000, 0, 0, 900, 0, 0, 9000),
            m.attitude_encode(1000, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1),
            m.highres_imu_encode(1_000_000, 0.1, 0.2, 9.8, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0),
            m.gps_raw_int_encode(1_000_000, 3, 634305000, 103951000, 0, 80, 120, 900, 0, 12),
            m.system_time_encode(0, 1000)))
        clock = time.thread_time_ns
        samples = []
        for _ in range(bursts):
            raw.sendto(data, ("127.0.0.1", port))
            select.select([rx], [], [], 1.0)   # arrived: the wait is not the figure
            t0 = clock()
            while (msg := rx.recv(0.0)) is not None and msg.get_type() != "SYSTEM_TIME":
                pass
            samples.append(clock() - t0)
    return statistics.median(samples) / 1000.0


def main(args: argparse.Namespace) -> int:
    check_arguments(args)
    both = load_composed(args.scenario)
    sc = both.scenario
    from autopilot.control.registry import CONTROLLERS

    step = {name: round(controller_step_us(both, name, args.steps), 2) for name in CONTROLLERS}
    t0, c0 = time.perf_counter(), time.process_time()
    run_inprocess(both, "asmc", t_final_s=args.tf)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    doc = {
        "machine": {"python": platform.python_version(), "processor": platform.machine(), "cpus": os.cpu_count()},
        "scenario": sc.name,
        "control_rate_hz": sc.control_rate_hz,
        "controller_step_us": step,
        "mavlink_receive_us": round(mavlink_receive_us(), 1),
        "inprocess_realtime_factor": round(args.tf / wall, 1),
        "inprocess_realtime_factor_cpu": round(args.tf / cpu, 1),
        "compiled_cores": compiled_cores(),
        "targets": TARGETS,
    }
    if args.sweep_cases > 0:
        sw = doc["sweep"] = sweep_figures(args.scenario, args.sweep_cases, args.sweep_tf)
        # 1000 cases of --tf s on 2 workers: this process's case time, the engine's overhead
        overhead = 1.0 + max(sw["case_overhead_fraction"], 0.0)
        sw["monte_carlo_1000_projected_s"] = round(1000 * wall * overhead / sw["speedup_2_workers"], 1)
        # the same from CPU time, on two otherwise idle cores scaling perfectly (a loaded
        # machine's wall time and speed-up measure its load, not the sweep)
        sw["monte_carlo_1000_projected_idle_s"] = round(1000 * cpu * overhead / 2.0, 1)
    if not args.inprocess_only:
        doc["machine_timer_floor"] = machine_timer_floor(args.floor_s)
        doc.update(two_process_figures(args.scenario, args.lockstep_tf, args.realtime_tf, args.memory_tf,
                                       args.flood_frames))
    print(json_files.dumps(doc))
    return 0
