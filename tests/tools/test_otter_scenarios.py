"""The realistic-vessel scenarios (docs/otter.md): ``otter_circle`` and ``otter_survey``.

They load; their controller tables follow the documented scaling rule; and each controller
does what docs/otter.md reports, in process (``run_inprocess``: the one pipeline, the figures
of ``usv run --lockstep`` to the last digit: 10 Hz GNSS/INS, allocation, propellers). The
bounds state behaviour seen in the runs the report's tables come from (measured value and
margin in each docstring): they are not tuned to pass. One short two-process run (los_pid,
60 s) checks the best controller through the SITL and autopilot processes too.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math

import numpy as np
import pytest

from autopilot.allocation import TwinThrusterAllocator
from autopilot.control.asmc import AsmcParams
from autopilot.control.registry import make_controller
from tools.cli import main as usv
from tools.inprocess import run_inprocess
from core.scenario import load_scenario
from tools.compose import compose, load_composed
from sitl.dynamics import Hull

SCENARIOS = ("otter_circle", "otter_survey")
CONTROLLERS = ("asmc", "asmc_corrected", "smc_baseline", "los_pid", "asmc_extended")


@functools.lru_cache(maxsize=None)
def _run(scenario: str, controller: str, no_m23: bool = False):
    sc = load_scenario(scenario)
    if no_m23:  # diagnostic: the paper's diagonal inertia (m23 = m32 = 0)
        sc = sc.with_overrides(vessel=dataclasses.replace(sc.vessel, m23=0.0, m32=0.0))
    return sc, run_inprocess(sc, controller)


def _error(log) -> tuple[np.ndarray, np.ndarray]:
    return log.t_s, np.hypot(log.signals["x_e_m"], log.signals["y_e_m"])


def _windows(scenario: str):
    """(steady window end, pattern end): the survey's reference stops dead at its end."""
    sc = load_scenario(scenario)
    return sc.steady_after_s, getattr(compose(sc).autopilot.make_trajectory(), "duration_s", sc.t_final_s)


def _steady_max(scenario: str, controller: str, **kw) -> float:
    """Max position error from steady_after_s to the end of the pattern (circle: t_final)."""
    _, log = _run(scenario, controller, **kw)
    t, e = _error(log)
    t0, t1 = _windows(scenario)
    return float(e[(t >= t0) & (t <= t1)].max())


def _steady_sat(scenario: str, controller: str, **kw) -> tuple[float, float]:
    """(fraction of steady steps with either force clipped, with |tau_r| at its limit)."""
    sc, log = _run(scenario, controller, **kw)
    s = log.signals
    sel = log.t_s >= sc.steady_after_s
    sat = (s["tau_cu_N"][sel] != s["tau_u_N"][sel]) | (s["tau_cr_Nm"][sel] != s["tau_r_Nm"][sel])
    at_limit = np.abs(s["tau_r_Nm"][sel]) >= sc.vessel.force_box().tau_r_max_Nm - 1e-9
    return float(np.mean(sat)), float(np.mean(at_limit))


# -- the scenarios ---------------------------------------------------------------------------

def test_otter_scenarios_load_and_share_the_controller_tables():
    a, b = (load_composed(n) for n in SCENARIOS)
    for both, name in zip((a, b), SCENARIOS):
        sc = both.scenario
        assert sc.name == name and sc.vessel.name == "otter"
        assert sc.control_rate_hz == 50.0 and 0.0 < sc.steady_after_s < sc.t_final_s
        sens = both.sitl.sensors
        assert (sens.nav_rate_hz, sens.imu_rate_hz) == (10.0, 50.0)
        for ctrl in CONTROLLERS:
            both.autopilot.make_controller(ctrl)
    # gains are properties of the boat, designed once at its cruise speed
    assert a.scenario.controller_table == b.scenario.controller_table
    assert a.autopilot.make_controller("asmc").params == b.autopilot.make_controller("asmc").params


def test_asmc_parameters_follow_the_documented_scaling_rule():
    """docs/otter.md "Scaling rule": Table 2 carried from CyberShip II at 9 m/s to the Otter at
    its 2.0 m/s cruise speed, per-axis inertia ratios, rates unchanged, sqrt(M) = hull length."""
    p0 = AsmcParams()
    ap = load_composed("otter_circle").autopilot
    p = ap.make_controller("asmc").params
    vs = load_scenario("otter_circle").vessel
    kV, kT = 2.0 / 9.0, 1.0
    # the rule was applied once, at the yaw inertia the vessel file had then (41.44 kg m^2; the
    # reference's 42.65 is 2.9 % more): the gains were left as designed (docs/otter.md)
    kmu, kmr = vs.m11 / 25.8, 41.44 / 2.76
    assert vs.m33 == pytest.approx(41.44 * 1.029, rel=1e-3)
    kFu, kG, kA = kmu * kV / kT, kmr * kV / kT**2, kV / kT
    expected = {
        "lam": p0.lam * kV, "big_m": 2.0**2, "gamma1": p0.gamma1, "gamma2": p0.gamma2,
        "eps1": p0.eps1 * kV, "eps2": p0.eps2 * kA, "rho1": p0.rho1 * kmu / kT, "rho2": p0.rho2 * kmr / kT,
        "Gamma1": p0.Gamma1 * kFu / (kT * kV), "kappa1": p0.kappa1 * kV / kFu, "du0": p0.du0 * kFu,
        "Gamma2": p0.Gamma2 * kG / (kT * kA), "kappa2": p0.kappa2 * kA / kG, "dr0": p0.dr0 * kG,
        "varsigma1": p0.varsigma1 * kFu / (kV**3 * kT), "phi1": p0.phi1 * kV**3 / kFu,
        "varsigma2": p0.varsigma2 * kG / (kA**3 * kT), "phi2": p0.phi2 * kA**3 / kG,
        "K_zeta_u": p0.K_zeta_u, "K_zeta_r": p0.K_zeta_r, "ks1": p0.ks1, "ks2": p0.ks2,
        "sigma_u": p0.sigma_u * kFu, "sigma_r": p0.sigma_r * kG, "g_min_mps": p0.g_min_mps * kV,
        "A_u": 1.0, "A_r": 1.0, "B_u": 1.0 + 2.0, "D_u": 1.0 + 2.0, "B_r": 1.0 + 2.0, "D_r": 1.0 + 2.0,
    }
    for name, val in expected.items():
        assert getattr(p, name) == pytest.approx(val, rel=1e-3), name
    # Remark 1: the virtual law never asks for more than the Otter's top speed
    top_speed = vs.tau_u_N[1] / vs.d11
    assert ap.reference_speed_bound_mps() + p.lam < top_speed
    # errata row 7: the paper's node counts, width = spacing, over the operating range
    g = p.rbf
    for centres, width, lo, hi, n in ((g.centres_u, g.width_u, -1.0, 3.5, 8), (g.centres_v, g.width_v, -1.0, 1.0, 5),
                                      (g.centres_r, g.width_r, -0.5, 0.5, 5)):
        assert len(centres) == n and centres[0] == lo and centres[-1] == hi
        assert np.allclose(np.diff(centres), width, rtol=1e-3)
    # the baseline inherits the shared gains and takes its switching gains from its rule
    smc = ap.make_controller("smc_baseline").params
    assert (smc.lam, smc.big_m, smc.eps2) == (p.lam, p.big_m, p.eps2)
    assert (smc.k_u_N, smc.k_r_Nm) == pytest.approx(ap.smc_gains())


def test_survey_pattern_and_turning_arithmetic():
    both = load_composed("otter_survey")
    sc = both.scenario
    traj = both.autopilot.make_trajectory()
    assert len(traj.waypoints) == 10 and traj.speed_mps == 1.5 and traj.turn_radius_m == 10.0
    # 5 x 80 m legs, two 90 deg fillets of 10 m per 20 m cross leg: 445.7 m in 297.1 s
    assert traj.duration_s == pytest.approx(445.6637 / 1.5, rel=1e-6)
    assert 0.0 < sc.t_final_s - traj.duration_s <= 5.0          # ends just past the pattern
    x0 = both.sitl.initial_state
    assert math.hypot(*x0[:2]) < 5.0 and x0[3:] == (0.0, 0.0, 0.0)
    # the turn is within the Otter's turning ability (docs/otter.md, "Survey"): the plant's own
    # steady turn at U = 1.5 m/s, r = U / R = 0.15 rad/s (sway balance solved for v)
    vs = sc.vessel
    U, R = traj.speed_mps, traj.turn_radius_m
    v, tau_u, tau_r = steady_turn(vs, U, U / R)
    assert v == pytest.approx(-0.096, abs=0.001)                               # sideslip, 3.7 deg
    assert tau_r == pytest.approx(10.0, abs=0.05) and tau_u == pytest.approx(118.4, abs=0.1)
    al = TwinThrusterAllocator(vs.thrusters)
    tau_u_cruise = vs.d11 * (U + 0.2)                                         # against the current
    lo, hi = al.surge_range_N(tau_r)
    assert lo <= tau_u_cruise <= hi                                           # feasible together
    assert tau_r < 0.5 * 0.395 * (2 * 119.8 - tau_u_cruise)                   # < half of what is left
    # the circle's turn (1.8 m/s, R = 30 m) needs a small negative moment: unstable hull
    assert steady_turn(vs, 1.8, 0.06)[2] == pytest.approx(-1.26, abs=0.05)


def steady_turn(vs, u: float, r: float) -> tuple[float, float, float]:
    """``(v, tau_u, tau_r)`` of the plant's steady turn at ``(u, r)`` in calm water."""
    hull = Hull(vs)
    lo, hi = -1.0, 1.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hull.loads(0.0, (0, 0, 0, u, mid, r), (0.0, 0.0, 0.0))[6] > 0.0 else (lo, mid)
    loads = hull.loads(0.0, (0, 0, 0, u, lo, r), (0.0, 0.0, 0.0))
    return lo, -loads[4], -loads[7]


# -- the acceptance ---------------------------------------------------------------------------

#: in process (the one pipeline: usv run's figures), los_pid, from steady_after_s to the end of the pattern: (steady max error [m],
#: saturated fraction), measured (deterministic: the run gives them to the last digit; a change to
#: the Otter's hull or the runner moves them, measure again); bounded at the figure + MARGIN
LOS_PID_MEASURED = {"otter_circle": (0.16470997614903193, 0.0), "otter_survey": (0.3929235128037839, 0.010356403114063282)}
MARGIN = 0.10


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.slow
def test_best_controller_stays_within_1m_after_convergence(scenario):
    """Acceptance: within 1 m (circle 0.165 m, survey 0.393 m, each bounded at + 10 %; the
    saturated fraction at + 10 % or 0.001)."""
    err, sat_measured = LOS_PID_MEASURED[scenario]
    assert _steady_max(scenario, "los_pid") <= err * (1.0 + MARGIN) < 1.0
    sat, _ = _steady_sat(scenario, "los_pid")
    assert sat <= max(sat_measured * (1.0 + MARGIN), sat_measured + 0.001)


# -- what the other controllers do -------------------------------------------------------------

@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("controller", ["asmc", "asmc_corrected"])
@pytest.mark.slow
def test_the_papers_law_starves_surge_on_the_otters_propellers(scenario, controller):
    """Tens of metres (circle 64.6 / 62.0 m, survey 43.1 / 42.7 m; bound 30 m): the yaw moment
    chatters at its limit (56-73 % of the steady window), the allocator keeps it and gives surge
    way, the boat falls behind, commanded surge saturates (91-95 % of the steps; bound 85 %) and
    the disturbance-bound estimate keeps growing (210-224 at 300 s)."""
    assert _steady_max(scenario, controller) > 30.0
    _, log = _run(scenario, controller)
    assert log.figures["saturated_fraction"] > 0.85
    assert _steady_sat(scenario, controller)[1] > 0.4
    dr = log.signals["dr_hat_Nm"]
    assert dr[-1] > 100.0 and dr[-1] > dr[len(dr) // 2]


@pytest.mark.slow
def test_asmc_asks_for_force_pairs_the_propellers_cannot_produce():
    """The force box (eq 2) is a rectangle; the Otter's two propellers realise a parallelogram
    (yaw priority in allocation): 96 % / 98 % of the ASMC's box-saturated commands lie outside
    it (bound 90 %), 3 % of los_pid's and 5 % of smc_baseline's (lost on this hull; bounds 5 %, 7 %)."""
    sc, _ = _run("otter_circle", "los_pid")
    al = TwinThrusterAllocator(sc.vessel.thrusters)
    for controller, lo, hi in (("asmc", 0.9, 1.0), ("asmc_corrected", 0.9, 1.0), ("los_pid", 0.0, 0.05),
                               ("smc_baseline", 0.0, 0.07)):
        s = _run("otter_circle", controller)[1].signals
        infeasible = np.mean([not al.is_feasible(u, r) for u, r in zip(s["tau_u_N"][::10], s["tau_r_Nm"][::10])])
        assert lo <= infeasible <= hi, (controller, infeasible)


@pytest.mark.slow
def test_chatter_comes_from_the_sway_yaw_inertia_coupling():
    """With the paper's diagonal inertia (m23 = 0) the same gains stop chattering: the Otter's
    m23 = 12.25 kg m puts tau_r straight into the measured v_dot, i.e. into s2 (docs/otter.md).
    Without the relay the faithful law runs wider (1.94 m; bound 2.2 m), the corrected one
    holds 0.82 m (bound 0.9 m), propellers and 10 Hz navigation included."""
    for controller, bound in (("asmc", 2.2), ("asmc_corrected", 0.9)):
        sat, at_limit = _steady_sat("otter_circle", controller, no_m23=True)
        assert sat < 0.05 and at_limit < 0.01
        assert _steady_max("otter_circle", controller, no_m23=True) < bound


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.slow
def test_smc_baseline_is_lost_by_the_munk_moment_in_its_model(scenario):
    """53.8 m (circle) and 80.0 m (survey; bound 20 m): its nominal model carries the
    reference's Munk moment (yaw coupling "uv"), which its yaw law cancels from the measured
    sway velocity; the same law with the model's coupling "none" on the same hull holds
    3.30 m and 1.44 m (bounds 3.6 m, 1.6 m; docs/otter.md)."""
    assert _steady_max(scenario, "smc_baseline") > 20.0
    sc = load_scenario(scenario)
    nominal = dataclasses.replace(sc.vessel.nominal_model(), yaw_coupling="none")
    ctl = make_controller("smc_baseline", nominal, sc.vessel.force_box(), sc.dt_s, sc.controller_table,
                          compose(sc).autopilot.smc_gains())
    log = run_inprocess(sc, ctl)
    assert log.figures["steady_max_error_m"] < {"otter_circle": 3.6, "otter_survey": 1.6}[scenario]


@pytest.mark.slow
def test_survey_final_stop():
    """After 297.1 s the reference stops dead at the last waypoint (a 1.5 m/s step). With full
    reverse thrust (134 N) and drag the Otter needs 0.46 m to stop from 1.5 m/s; asmc_extended
    stops within 0.79 m (bound 0.87 m), los_pid (a path follower with a 1 rad/s speed loop that
    turns round instead of reversing) overshoots 2.79 m (bound: above 2 m)."""
    t1 = _windows("otter_survey")[1]
    m11, d11, reverse = 85.5, 77.55, 134.0
    u_inf = reverse / d11
    t_stop = (m11 / d11) * math.log((1.5 + u_inf) / u_inf)
    d_min = (1.5 + u_inf) * (m11 / d11) * (1.0 - math.exp(-t_stop * d11 / m11)) - u_inf * t_stop
    assert d_min == pytest.approx(0.463, abs=0.005)
    stop = {}
    for controller in ("los_pid", "asmc_extended"):
        t, e = _error(_run("otter_survey", controller)[1])
        stop[controller] = float(e[t > t1].max())
    assert 0.95 * d_min < stop["asmc_extended"] < 0.87, stop
    assert stop["los_pid"] > 2.0, stop


# -- one short run through the two processes -------------------------------------------------

@pytest.mark.slow
@pytest.mark.processes
def test_two_process_los_pid_on_the_otter_circle(tmp_path):
    """60 s of otter_circle through SITL + autopilot (10 Hz GNSS, thruster lag and deadband,
    allocation): the best controller is within 1 m after convergence there too."""
    out = tmp_path / "los"
    assert usv(["run", "otter_circle", "--controller", "los_pid", "--tf", "60", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["sitl"]["counters"]["commands"] == 3000 and s["failsafe_steps"] == 0
    assert s["steady_after_s"] == 30.0
    assert s["steady_max_error_m"] < 1.0


@pytest.mark.parametrize("name", ["otter_gcs", "otter_circle", "otter_survey", "paper_circle"])
def test_a_shipped_boats_accelerometer_calibration_is_its_simulated_imus_bias(name):
    """INS_ACCOFFS_* (the autopilot's ``accel_offset_*_mps2``) calibrate the simulated IMU: a
    shipped scenario states both, equal, as a calibrated boat has them (otter_gcs, the one a
    ground station connects to, has a biased IMU, so QGroundControl's accelerometer check
    reads a real calibration; the others an unbiased one)."""
    c = load_composed(name)
    assert c.autopilot.config.accel_offsets_mps2 == tuple(c.sitl.sensors.accel_bias_mps2)
    if name == "otter_gcs":
        assert any(c.autopilot.config.accel_offsets_mps2)
