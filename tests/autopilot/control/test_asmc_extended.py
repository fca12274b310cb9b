"""asmc_extended (issue 10): the pivot-point model, the gain rule, low speed, one envelope
cell and one Otter run in process (allocator, propeller lag, 10 Hz navigation)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from autopilot.control.asmc_extended import EXTENDED_OPTIONS, make_asmc_extended
from autopilot.control.extended_model import PivotModel
from autopilot.control.registry import CONTROLLERS, entry
from autopilot.setup import autopilot_setup
from core.scenario import load_scenario
from core.interface import Measurement, Reference
from core.vessel import load_vessel
from sitl.dynamics import Hull
from tools.envelope_experiment import build_controller, envelope_scenario, otter, run_case, scaled_vessel


def test_pivot_point_sway_has_no_yaw_moment():
    # the Otter without its cross-flow term, whose v-r coupling the nominal model leaves out
    # (it carries the term's pure-sway and pure-yaw limits): then the plant is the model
    full = load_vessel("otter")
    nm = full.nominal_model()
    otter_v = dataclasses.replace(full, crossflow_length_m=0.0, crossflow_draft_m=0.0, crossflow_cd=0.0,
                                  d22_quad=nm.d22_quad, d33_quad=nm.d33_quad)
    m = PivotModel(otter_v.nominal_model())
    hull = Hull(otter_v)
    x = [0.0, 0.0, 0.3, 1.7, 0.2, 0.12]
    for tau_r in (-70.0, 0.0, 70.0):
        d = hull.derivative(0.0, x, 100.0, tau_r)
        vp_dot = d[4] + m.x_p_m * d[5]
        assert vp_dot == pytest.approx(m.sway_rhs(x[3], x[4] + m.x_p_m * x[5], x[5]) / m.m22, abs=1e-12)
        assert d[5] == pytest.approx((m.yaw_rhs(x[3], x[4] + m.x_p_m * x[5], x[5]) + tau_r) / m.m33p, abs=1e-12)
    assert m.x_p_m == pytest.approx(12.25 / 162.5)


def test_rule_figures_for_the_shipped_vessels():
    ctl = make_asmc_extended(load_vessel("otter"), 0.02, reference_speed_mps=1.8)
    g = ctl.gains
    assert g.U_top == pytest.approx(3.09, abs=0.01)         # 239.6 N against 77.55 U
    assert g.lam == pytest.approx(0.8 * (g.U_top - 1.8))
    assert g.omega_i == pytest.approx(1.0 / (4 * (0.02 + 0.1 + 0.1)))
    paper = make_asmc_extended(load_vessel("cybership2_paper_twin"), 0.02, reference_speed_mps=1.0)
    assert paper.gains.U_top == pytest.approx(14.29, abs=0.01)


def test_options_and_registry():
    v = load_vessel("otter")
    with pytest.raises(ValueError, match="unknown option"):
        make_asmc_extended(v, 0.02, 1.0, options={"nope": False})
    ctl = autopilot_setup(load_scenario("otter_circle").autopilot_view()).make_controller("asmc_extended")
    assert ctl.name == "asmc_extended" and ctl.model.m23 == 12.25 and ctl.sat.allocator is not None
    assert ctl.params.reference_speed_mps == pytest.approx(1.8, abs=0.01)
    same = make_asmc_extended(load_vessel("otter"), 0.02, reference_speed_mps=ctl.params.reference_speed_mps)
    assert ctl.gains == same.gains
    assert "asmc_extended" in CONTROLLERS and entry("asmc_extended").ctrl_type == 4
    assert set(EXTENDED_OPTIONS) == {"pivot", "realisable", "rule", "low_speed", "observer", "rest", "rate_envelope"}


def test_stop_is_finite_and_continuous():
    """A reference standing still at the boat: alpha_u = 0 exactly; the yaw moment is finite
    and changes continuously as the boat drifts through the point (no guard sign jump)."""
    ctl = make_asmc_extended(load_vessel("otter"), 0.02, reference_speed_mps=1.5)
    ref = Reference(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    prev = None
    for i in range(-20, 21):
        ctl.reset()
        out = ctl.step(Measurement(0.01 * i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), ref)
        assert math.isfinite(out.tau_cr_Nm) and abs(out.tau_cr_Nm) < 74.0
        if prev is not None:
            assert abs(out.tau_cr_Nm - prev) < 2.0
        prev = out.tau_cr_Nm


def test_envelope_cell_with_model_error():
    sc = envelope_scenario(300.0, 5.0)
    for ms, ds in ((1.0, 1.0), (1.2, 0.8)):
        res = run_case(sc, build_controller(sc, "asmc_extended", ms, ds))
        assert res.diverged_at_s is None and res.steady_max_error_m < 1.0


def test_scaled_vessel_keeps_the_plant():
    v = load_vessel("otter")
    s = scaled_vessel(v, 0.8, 1.2)
    assert s.m23 == pytest.approx(9.8) and s.d33_quad == pytest.approx(v.d33_quad * 1.2) and v.m23 == 12.25
    assert s.nominal_model().d22_quad == pytest.approx(v.nominal_model().d22_quad * 1.2)   # the cross-flow too
    assert dataclasses.replace(s, name="x").thrusters == v.thrusters


def test_otter_circle_in_process_through_the_allocator():
    res = otter("asmc_extended", "otter_circle", t_final_s=120.0)
    # 0.202 m measured on the Otter as its reference has it (0.13 m on the hull before it:
    # no Munk moment, no linear sway damping); bound: the measured figure plus 10 %
    assert res.steady_max_error_m < 0.222
    assert res.tau_r_at_limit < 0.10 and res.tau_r_sign_changes_per_s < 1.0


def test_the_realisable_saturation_is_the_vessel_allocators():
    from autopilot.allocation import TwinThrusterAllocator

    ctl = make_asmc_extended(load_vessel("otter"), 0.02, reference_speed_mps=1.5)
    res = TwinThrusterAllocator(load_vessel("otter").thrusters).allocate(300.0, 10.0)
    assert ctl.sat.realised(300.0, 10.0) == (res.achieved_tau_u_N, res.achieved_tau_r_Nm)
    assert res.achieved_tau_u_N < 240.0
    no_thrusters = make_asmc_extended(dataclasses.replace(load_vessel("otter"), thrusters=()), 0.02, 1.5)
    assert no_thrusters.sat.realised(300.0, 10.0) == (300.0, 10.0)


def test_steady_sideslip_balances_the_sway_equation():
    """The heading term's feedforward: ``v`` of the steady turn solves ``Y(u, v, r) = 0``."""
    for name in ("cybership2", "otter"):
        m = PivotModel(load_vessel(name).nominal_model())
        u, r = 0.4, 0.08
        beta = m.steady_sideslip_rad(u, r)
        vp = u * math.tan(beta)
        assert m.sway_rhs(u, vp, r) == pytest.approx(0.0, abs=1e-9)
        assert beta < 0.0 and m.steady_sideslip_rad(0.0, r) == 0.0


def test_cybership2_full_model_and_rule():
    """The third hull: the full model of vessels.md section 2; g < 0 below 0.9 m/s (d23),
    which is why the heading term alone steers it there (docs/controller_extended.md, d)."""
    v = load_vessel("cybership2")
    assert (v.m23, v.d23, v.d32, v.d22_quad, v.yaw_coupling) == (1.0948, 7.25, -0.0313, 36.47287, "uv")
    ctl = make_asmc_extended(v, 0.02, reference_speed_mps=0.4)
    assert ctl.gains.U_top == pytest.approx(1.0, abs=0.02)          # 7.95 N of thrust against the drag
    m = ctl.model
    assert m.yaw_coefficient(0.4, 0.4, 0.0, 0.0) < 0.0 < m.yaw_coefficient(1.0, 1.0, 0.0, 0.0)


def test_cybership2_circle_tracks_from_the_vessel_file_alone():
    from core.scenario import read_scenario_data
    from tools.inprocess import run_inprocess

    data, _, _ = read_scenario_data("cybership2_circle")
    assert "asmc_extended" not in data.get("controller", {})        # no per-vessel gains
    sc = load_scenario("cybership2_circle")
    log = run_inprocess(sc, "asmc_extended", t_final_s=140.0)
    s = log.summary(60.0)
    assert log.diverged_at_s is None
    assert s["steady_max_error_m"] < 0.26    # 0.229 m measured (t_f 140 s; 0.175 m before the cross quadratic damping) + 10 %
    steady = log.t_s > 60.0
    assert (abs(log.signals["tau_r_Nm"][steady]) > 0.7).mean() < 0.10
