"""The envelope experiment of issue 10: controllers over the paper-plant grid and the Otter.

An in-process closed loop of its own (``tools/inprocess.py`` belongs to the sweeps work),
with what the extended controller needs to be measured honestly:

- ``allocate``: the demand goes through ``TwinThrusterAllocator`` (the autopilot's
  allocator) and, with ``thruster_lag``, through the SITL propeller-speed lag and ESC
  deadband (``sitl.thrusters.Thruster``): the plant gets what two fixed propellers give;
- ``nav_hz``: the state the controller sees is sampled and held at the GNSS/INS rate
  (10 Hz on the Otter), the IMU sway acceleration ``v_dot`` at the control rate;
- ``mass_scale``, ``damping_scale``: the controller's nominal model is scaled (model
  error); the plant is unchanged.

``python -m tools.envelope_experiment --help``; results and their commands:
docs/controller_extended.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from autopilot.allocation import TwinThrusterAllocator
from autopilot.control.asmc_extended import EXTENDED_OPTIONS, make_asmc_extended
from autopilot.control.registry import make_controller
from core.interface import Measurement, NominalModel
from core.thrusters import generalised_forces
from sitl.dynamics import Hull
from sitl.thrusters import Thruster
from core.scenario import Scenario, load_scenario
from tools.compose import compose
from drivers import json_files

RADII_M = (50.0, 100.0, 300.0, 500.0)
SPEEDS_MPS = (1.0, 2.0, 5.0, 9.0)
MODEL_ERRORS = ((1.0, 1.0), (0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2))


def envelope_scenario(radius_m: float, speed_mps: float) -> Scenario:
    """The issue's cell: paper plant, circle ``x = R sin(U t/R)``, ``y = R cos(U t/R)``
    from rest at the origin, ``t_f = 600 s``, steady window ``t > 300 s``."""
    sc = load_scenario("paper_circle")
    traj = {"type": "circle", "radius_m": radius_m, "speed_mps": speed_mps, "clockwise": False,
            "phase_rad": math.pi / 2}
    return sc.with_overrides(name=f"R{radius_m:g}_U{speed_mps:g}", trajectory_table=traj,
                             t_final_s=600.0, steady_after_s=300.0)


def scaled_vessel(vessel, mass_scale: float, damping_scale: float):
    """The vessel as the controller believes it: inertia and damping terms scaled."""
    return dataclasses.replace(
        vessel, m11=vessel.m11 * mass_scale, m22=vessel.m22 * mass_scale, m33=vessel.m33 * mass_scale,
        m23=vessel.m23 * mass_scale, m32=vessel.m32 * mass_scale,
        d11=vessel.d11 * damping_scale, d22=vessel.d22 * damping_scale, d33=vessel.d33 * damping_scale,
        d23=vessel.d23 * damping_scale, d32=vessel.d32 * damping_scale,
        d11_quad=vessel.d11_quad * damping_scale, d22_quad=vessel.d22_quad * damping_scale,
        d33_quad=vessel.d33_quad * damping_scale, crossflow_cd=vessel.crossflow_cd * damping_scale,
        **{k: getattr(vessel, k) * damping_scale for k in ("d22_r", "d23_v", "d23_r", "d32_v", "d32_r", "d33_v")})


def build_controller(sc: Scenario, name: str, mass_scale: float = 1.0, damping_scale: float = 1.0,
                     off: tuple[str, ...] = ()):
    """Controller ``name`` built with the (scaled) nominal model; ``off`` switches options
    of ``asmc_extended`` off."""
    both = compose(sc)
    ap = both.autopilot
    believed = scaled_vessel(sc.vessel, mass_scale, damping_scale)
    if name == "asmc_extended":
        return make_asmc_extended(believed, sc.dt_s, reference_speed_mps=ap.reference_speed_bound_mps(),
                                  options={k: (k not in off) for k in EXTENDED_OPTIONS},
                                  nav_period_s=1.0 / both.sitl.sensors.nav_rate_hz)
    nominal: NominalModel = believed.nominal_model()
    gains = ap.smc_gains() if name == "smc_baseline" else None
    return make_controller(name, nominal, sc.vessel.force_box(), sc.dt_s, sc.controller_table, gains)


@dataclass
class CaseResult:
    steady_max_error_m: float
    miac_x_m: float
    miac_y_m: float
    tau_r_at_limit: float      # fraction of steady steps with the realised |tau_r| at its limit
    tau_r_sign_changes_per_s: float
    r_max_radps: float          # largest |yaw rate| in the steady window (a spin shows here)
    diverged_at_s: float | None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def run_case(sc: Scenario, controller, allocate: bool = False, thruster_lag: bool = False,
             nav_hz: float | None = None, t_final_s: float | None = None) -> CaseResult:
    """One closed-loop run; see the module docstring for the switches."""
    both = compose(sc)
    env = both.sitl.make_environment()
    hull = Hull(sc.vessel, env)
    traj = both.autopilot.make_trajectory()
    dt = sc.dt_s
    tf = t_final_s if t_final_s is not None else sc.t_final_s
    n = int(round(tf / dt)) + 1
    specs = sc.vessel.thrusters
    alloc = TwinThrusterAllocator(specs) if allocate else None
    props = [Thruster(s) for s in specs] if (allocate and thruster_lag) else None
    box = sc.vessel.force_box()
    if alloc is not None:
        r_lo, r_hi = alloc.yaw_range_Nm()
    else:
        r_lo, r_hi = box.tau_r_min_Nm, box.tau_r_max_Nm
    nav_every = 1 if not nav_hz else max(1, int(round(1.0 / (nav_hz * dt))))
    x = list(both.sitl.initial_state)
    held = list(x)
    tau_u = tau_r = 0.0
    t_arr = np.arange(n) * dt
    ex = np.full(n, np.nan)
    ey = np.full(n, np.nan)
    tr = np.full(n, np.nan)
    rr = np.zeros(n)
    diverged = None
    for k in range(n):
        t = k * dt
        ref = traj.sample(t)
        xdot = hull.derivative(t, x, tau_u, tau_r)
        if k % nav_every == 0:
            held = list(x)
        out = controller.step(Measurement(held[0], held[1], held[2], held[3], held[4], held[5], xdot[4]), ref)
        ex[k] = x[0] - ref.x_m
        ey[k] = x[1] - ref.y_m
        if alloc is None:
            tau_u, tau_r = out.tau_u_N, out.tau_r_Nm
            tr[k] = tau_r
        else:
            res = alloc.allocate(out.tau_cu_N, out.tau_cr_Nm)
            tr[k] = res.achieved_tau_r_Nm  # the allocated (steady-state) moment: the limit metric
            if props is None:
                tau_u, tau_r = res.achieved_tau_u_N, res.achieved_tau_r_Nm
            else:
                for p, c in zip(props, res.raw):
                    p.step(c, dt)
                tau_u, tau_r = generalised_forces([p.thrust_N() for p in props], specs)
        rr[k] = x[5]
        x = hull.step(t, x, tau_u, tau_r, dt, sc.substeps)
        if not all(math.isfinite(v) and abs(v) < 1e7 for v in x):
            diverged = t + dt
            ex[k + 1:] = ey[k + 1:] = 1e7
            tr[k + 1:] = 0.0
            break
    e = np.hypot(ex, ey)
    w = t_arr >= (sc.steady_after_s if tf > sc.steady_after_s else 0.5 * tf)
    trw = tr[w]
    at_lim = np.mean((trw >= r_hi * (1 - 1e-3)) | (trw <= r_lo * (1 - 1e-3)))
    big = np.abs(trw) > 0.05 * r_hi
    sg = np.sign(trw[big])
    flips = np.count_nonzero(sg[1:] != sg[:-1]) if sg.size > 1 else 0
    span = max(dt, t_arr[w][-1] - t_arr[w][0])
    return CaseResult(float(e[w].max()), float(np.mean(np.abs(ex))), float(np.mean(np.abs(ey))),
                      float(at_lim), float(flips / span), float(np.max(np.abs(rr[w]))), diverged)


def envelope(name: str, mass_scale=1.0, damping_scale=1.0, off=(), allocate=False,
             radii=RADII_M, speeds=SPEEDS_MPS, t_final_s=None) -> dict[str, CaseResult]:
    out = {}
    for rad in radii:
        for spd in speeds:
            sc = envelope_scenario(rad, spd)
            ctrl = build_controller(sc, name, mass_scale, damping_scale, off)
            out[sc.name] = run_case(sc, ctrl, allocate=allocate, t_final_s=t_final_s)
    return out


def otter(name: str, scenario: str, mass_scale=1.0, damping_scale=1.0, off=(), nav_hz=10.0,
          thruster_lag=True, t_final_s=None) -> CaseResult:
    sc = load_scenario(scenario)
    ctrl = build_controller(sc, name, mass_scale, damping_scale, off)
    return run_case(sc, ctrl, allocate=True, thruster_lag=thruster_lag, nav_hz=nav_hz, t_final_s=t_final_s)


def _fmt(res: dict[str, CaseResult]) -> str:
    good = [k for k, v in res.items() if v.steady_max_error_m < 1.0]
    bad = {k: round(v.steady_max_error_m, 3) for k, v in res.items() if v.steady_max_error_m >= 1.0}
    worst_lim = max(v.tau_r_at_limit for v in res.values())
    spins = {k: round(v.r_max_radps, 2) for k, v in res.items() if v.r_max_radps > 1.0}
    return (f"{len(good)}/{len(res)} below 1 m; failing {bad}; max tau_r-at-limit {worst_lim:.3f}; "
            f"cells with |r| > 1 rad/s: {spins}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.envelope_experiment", description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("envelope", "otter", "cell"))
    ap.add_argument("--controller", default="asmc_extended")
    ap.add_argument("--off", default="", help=f"comma-separated options of asmc_extended to switch off ({','.join(EXTENDED_OPTIONS)})")
    ap.add_argument("--model-error", default="1,1", help="mass_scale,damping_scale or 'all' (the issue's four plus none)")
    ap.add_argument("--allocate", action="store_true", help="envelope: allocate through the paper vessel's thrusters")
    ap.add_argument("--radius", type=float, default=50.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--tf", type=float, default=None)
    ap.add_argument("--nav-hz", type=float, default=10.0, help="otter: navigation rate (0 = control rate)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    off = tuple(s for s in a.off.split(",") if s)
    errs = MODEL_ERRORS if a.model_error == "all" else (tuple(float(v) for v in a.model_error.split(",")),)
    t0 = time.time()
    report = {}
    for ms, ds in errs:
        key = f"mass{ms:g}_damp{ds:g}"
        if a.what == "envelope":
            res = envelope(a.controller, ms, ds, off, a.allocate, t_final_s=a.tf)
            report[key] = {k: v.as_dict() for k, v in res.items()}
            print(f"{a.controller} off={off} {key}: {_fmt(res)}", flush=True)
        elif a.what == "cell":
            sc = envelope_scenario(a.radius, a.speed)
            res = run_case(sc, build_controller(sc, a.controller, ms, ds, off), allocate=a.allocate, t_final_s=a.tf)
            report[key] = res.as_dict()
            print(f"{a.controller} off={off} {key} {sc.name}: {res.as_dict()}", flush=True)
        else:
            for scn in ("otter_circle", "otter_survey"):
                res = otter(a.controller, scn, ms, ds, off, nav_hz=a.nav_hz or None, t_final_s=a.tf)
                report[f"{key}/{scn}"] = res.as_dict()
                print(f"{a.controller} off={off} {key} {scn}: {json_files.dumps(res.as_dict(), indent=None)}", flush=True)
    if a.json:
        print(json_files.dumps(report, indent=1))
    print(f"({time.time() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
