"""``usv bench``: speed figures as JSON (targets in README "Benchmarks").

- ``controller_step_us``: median time of one controller step, per controller, measured
  over ``--steps`` steps of the paper scenario's closed loop (inputs are real states);
- ``inprocess_realtime_factor``: simulated seconds per wall second of the in-process
  runner on the paper scenario (controller ``asmc``), including logging.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

from autopilot.control.interface import Measurement
from sitl.dynamics import Hull
from tools.inprocess import run_inprocess
from tools.scenario import DEFAULT_SCENARIO, load_scenario

TARGETS = {"controller_step_us": 20.0, "inprocess_realtime_factor": 300.0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=20000, help="controller steps timed per controller")
    p.add_argument("--tf", type=float, default=600.0, help="simulated seconds for the runner figure")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO, help="scenario name or .toml path")


def controller_step_us(scenario, name: str, steps: int) -> float:
    """Median wall time of ``step`` in microseconds along a real closed-loop trajectory."""
    ctrl = scenario.make_controller(name)
    hull = Hull(scenario.vessel, scenario.make_environment())
    traj = scenario.make_trajectory()
    dt = scenario.dt_s
    x = list(scenario.initial_state)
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


def main(args: argparse.Namespace) -> int:
    if args.steps < 100 or not args.tf > 0:
        raise ValueError("--steps must be >= 100 and --tf > 0")
    sc = load_scenario(args.scenario)
    from autopilot.control.registry import CONTROLLERS

    step = {name: round(controller_step_us(sc, name, args.steps), 2) for name in CONTROLLERS}
    t0 = time.perf_counter()
    run_inprocess(sc, "asmc", t_final_s=args.tf)
    wall = time.perf_counter() - t0
    doc = {
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "scenario": sc.name,
        "control_rate_hz": sc.control_rate_hz,
        "controller_step_us": step,
        "inprocess_realtime_factor": round(args.tf / wall, 1),
        "targets": TARGETS,
    }
    print(json.dumps(doc, indent=2))
    return 0
