"""The realistic-vessel scenarios (docs/otter.md): ``otter_circle`` and ``otter_survey``.

They load; their controller tables follow the documented scaling rule; and each controller
does what docs/otter.md reports, in process (``run_inprocess``: the one pipeline, the
figures of ``usv run --lockstep``). The bounds state behaviour seen in the runs the report's
tables come from (measured value and margin in each docstring): they are not tuned to pass.
One short two-process run (los_pid, 60 s) checks the best controller through the SITL and
autopilot processes too.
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
from tools.cli import main as usv
from tools.inprocess import run_inprocess
from core.scenario import load_scenario
from tools.compose import compose, load_composed

SCENARIOS = ("otter_circle", "otter_survey")
CONTROLLERS = ("asmc", "asmc_corrected", "smc_baseline", "los_pid")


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
    kmu, kmr = vs.m11 / 25.8, vs.m33 / 2.76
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
    # the turn is within the Otter's turning ability (docs/otter.md, "Survey")
    vs = sc.vessel
    U, R = traj.speed_mps, traj.turn_radius_m
    r = U / R
    steady_yaw_moment = vs.d33 * r + vs.d33_quad * r * r                      # 16.7 N m
    al = TwinThrusterAllocator(vs.thrusters)
    tau_u_cruise = vs.d11 * (U + 0.2)                                         # against the current
    lo, hi = al.surge_range_N(steady_yaw_moment)
    assert lo <= tau_u_cruise <= hi                                           # feasible together
    assert steady_yaw_moment < 0.5 * 0.395 * (2 * 119.8 - tau_u_cruise)       # < half of what is left
    sideslip = math.sqrt(vs.m11 * U * r / vs.d22_quad)                        # 0.31 m/s
    assert sideslip < 0.5


# -- the acceptance ----------------------------------------------------------------------------

@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.slow
def test_best_controller_stays_within_1m_after_convergence(scenario):
    """Acceptance: los_pid, from steady_after_s to the end of the pattern (circle: 0.227 m,
    survey: 0.502 m; bound 1 m)."""
    assert _steady_max(scenario, "los_pid") < 1.0
    sat, _ = _steady_sat(scenario, "los_pid")
    assert sat < 0.05


# -- what the other controllers do -------------------------------------------------------------

@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("controller", ["asmc", "asmc_corrected"])
@pytest.mark.slow
def test_the_papers_law_starves_surge_on_the_otters_propellers(scenario, controller):
    """Tens of metres (circle 27.1 / 31.3 m, survey 37.3 / 64.2 m; bound 10 m): the allocator
    keeps the chattering yaw moment and gives surge way, the boat falls behind, commanded
    surge saturates (54-83 % of the steps) and the disturbance-bound estimate keeps growing."""
    assert _steady_max(scenario, controller) > 10.0
    _, log = _run(scenario, controller)
    assert log.figures["saturated_fraction"] > 0.4
    dr = log.signals["dr_hat_Nm"]
    assert dr[-1] > 100.0 and dr[-1] > dr[len(dr) // 2]


@pytest.mark.slow
def test_circle_corrected_variant_chatters_more_than_the_faithful_one():
    """Its coefficient g = alpha_u - (m11/m22) u is about half the faithful alpha_u, so the
    same reaching term asks for about twice the yaw moment: a higher loop gain (clipped in
    91 % of the steady steps against 57 %)."""
    assert _steady_sat("otter_circle", "asmc_corrected")[0] > _steady_sat("otter_circle", "asmc")[0]


@pytest.mark.slow
def test_asmc_asks_for_force_pairs_the_propellers_cannot_produce():
    """The force box (eq 2) is a rectangle; the Otter's two propellers realise a parallelogram
    (yaw priority in allocation): 64 % / 89 % of the ASMC's saturated commands lie outside it,
    2-4 % of the baselines'."""
    sc, _ = _run("otter_circle", "los_pid")
    al = TwinThrusterAllocator(sc.vessel.thrusters)
    for controller, lo, hi in (("asmc", 0.5, 1.0), ("asmc_corrected", 0.5, 1.0), ("los_pid", 0.0, 0.05),
                               ("smc_baseline", 0.0, 0.05)):
        s = _run("otter_circle", controller)[1].signals
        infeasible = np.mean([not al.is_feasible(u, r) for u, r in zip(s["tau_u_N"][::10], s["tau_r_Nm"][::10])])
        assert lo <= infeasible <= hi, (controller, infeasible)


@pytest.mark.slow
def test_chatter_comes_from_the_sway_yaw_inertia_coupling():
    """With the paper's diagonal inertia (m23 = 0) the same gains stop chattering and track
    (0.63 / 0.62 m, never clipped; bound 1 m): the Otter's m23 = 11 kg m puts tau_r straight
    into the measured v_dot, i.e. into s2 (docs/otter.md)."""
    for controller in ("asmc", "asmc_corrected"):
        sat, at_limit = _steady_sat("otter_circle", controller, no_m23=True)
        assert sat < 0.05 and at_limit < 0.01
        assert _steady_max("otter_circle", controller, no_m23=True) < 1.0


@pytest.mark.slow
def test_circle_smc_baseline_within_1m():
    """0.60 m with its rule-based switching gains (bound 1 m), never clipped in the steady window."""
    assert _steady_max("otter_circle", "smc_baseline") < 1.0
    assert _steady_sat("otter_circle", "smc_baseline")[0] < 0.01


@pytest.mark.slow
def test_survey_smc_baseline_loses_the_port_turns():
    """Starboard turns 1.8-2.3 m, port turns 9.2-10.1 m: the switching gain from its rule
    covers the wind only (the Otter's quadratic damping is not in the rule), so it runs wide
    and needs ~30 s to recover."""
    sc, log = _run("otter_survey", "smc_baseline")
    t, e = _error(log)
    traj = compose(sc).autopilot.make_trajectory()
    v = traj.speed_mps
    segs = traj._segments
    turns = [(segs[i].t0_s, segs[i + 1].t0_s + segs[i + 1].length_m / v, segs[i].turn)
             for i in range(len(segs) - 1) if segs[i].kind == "arc" and segs[i + 1].kind == "arc"]
    assert len(turns) == 4
    peak = {+1.0: [], -1.0: []}
    for a, b, turn in turns:
        peak[turn].append(float(e[(t >= a) & (t < b + 20.0)].max()))
    assert max(peak[+1.0]) < 3.0
    assert min(peak[-1.0]) > 5.0


@pytest.mark.slow
def test_survey_final_stop():
    """After 297.1 s the reference stops dead at the last waypoint (a 1.5 m/s step). With full
    reverse thrust (134 N) and drag the Otter needs 0.46 m to stop from 1.5 m/s; asmc_extended
    stops within 0.75 m and smc_baseline within 1.0 m (bounds 0.85 m, 1.1 m), los_pid (a path
    follower with a 1 rad/s speed loop that turns round instead of reversing) overshoots 2.6 m."""
    t1 = _windows("otter_survey")[1]
    m11, d11, reverse = 85.5, 77.55, 134.0
    u_inf = reverse / d11
    t_stop = (m11 / d11) * math.log((1.5 + u_inf) / u_inf)
    d_min = (1.5 + u_inf) * (m11 / d11) * (1.0 - math.exp(-t_stop * d11 / m11)) - u_inf * t_stop
    assert d_min == pytest.approx(0.463, abs=0.005)
    stop = {}
    for controller in ("smc_baseline", "los_pid", "asmc_extended"):
        t, e = _error(_run("otter_survey", controller)[1])
        stop[controller] = float(e[t > t1].max())
    assert 0.95 * d_min < stop["asmc_extended"] < 0.85
    assert 0.95 * d_min < stop["smc_baseline"] < 1.1
    assert stop["los_pid"] > 1.0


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
