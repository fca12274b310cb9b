"""The composed controller: properties, variants, parameters, and the paper's closed loop."""

import dataclasses
import math
import random

import numpy as np
import pytest

from core.fields import ConfigError
from autopilot.control.asmc import AsmcController, AsmcParams
from core.interface import ForceBox, Measurement, NominalModel, Reference
from autopilot.control.registry import CONTROLLERS, make_controller
from tools.inprocess import run_inprocess
from core.scenario import load_scenario


def _ctrl(**kw):
    return AsmcController(AsmcParams(**kw), NominalModel(), ForceBox(), 0.02)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_extreme_finite_inputs_never_give_nan_and_stay_in_box(name):
    box = ForceBox()
    ctrl = make_controller(name, NominalModel(), box, 0.02)
    rng = random.Random(11)
    big = [0.0, 1e-9, 1.0, 1e3, 1e6, 1e12]
    for _ in range(3000):
        def v():
            return rng.choice(big) * rng.choice((-1.0, 1.0)) * rng.random()
        meas = Measurement(v(), v(), v(), v(), v(), v(), v())
        ref = Reference(v(), v(), v(), v(), v(), v())
        out = ctrl.step(meas, ref)
        assert math.isfinite(out.tau_u_N) and math.isfinite(out.tau_r_Nm)
        assert box.tau_u_min_N <= out.tau_u_N <= box.tau_u_max_N
        assert box.tau_r_min_Nm <= out.tau_r_Nm <= box.tau_r_max_Nm
        assert not math.isnan(out.tau_cu_N) and not math.isnan(out.tau_cr_Nm)


def test_state_reset_and_initial_values():
    c = _ctrl()
    assert c.state.du_hat_N == 0.1 and c.state.dr_hat_Nm == 0.1  # d*_u0, d*_r0 of Table 2
    c.step(Measurement(0, 0, 0, 0, 0, 0), Reference(0, 300, 9, 0, 0, -0.27))
    assert c.state.int_u_e_m != 0.0
    c.reset()
    assert c.state.int_u_e_m == 0.0 and c.state.theta1_hat == 0.0 and c.state.du_hat_N == 0.1


def test_table2_defaults():
    p = AsmcParams()
    assert (p.lam, p.big_m, p.gamma1, p.gamma2, p.eps1, p.eps2, p.rho1, p.rho2) == (4.5, 2.0, 0.1, 0.1, 1.0, 0.05, 0.1, 0.1)
    assert (p.Gamma1, p.kappa1, p.Gamma2, p.kappa2, p.varsigma1, p.varsigma2) == (2.8, 0.06, 2.0, 0.005, 10.0, 5.0)
    assert (p.phi1, p.phi2, p.ks1, p.ks2, p.du0, p.dr0, p.K_zeta_u, p.K_zeta_r) == (0.8, 0.5, 1.0, 1.0, 0.1, 0.1, 4.0, 4.0)
    assert (p.sigma_u, p.sigma_r, p.A_u, p.A_r) == (0.1, 0.1, 1.0, 1.0)
    assert p.B_u == p.D_u and p.B_r == p.D_r  # the proof's B = D (errata row 6)


def test_bad_parameters_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="variant"):
        AsmcParams(variant="bogus")
    with pytest.raises(ValueError, match="eps2"):
        AsmcParams(eps2=0.0)
    with pytest.raises(ConfigError, match=r"\[controller.asmc\].lamda"):
        make_controller("asmc", NominalModel(), ForceBox(), 0.02, {"asmc": {"lamda": 3.0}})
    with pytest.raises(ConfigError, match=r"\[controller.asmc\].lam must be a number"):
        make_controller("asmc", NominalModel(), ForceBox(), 0.02, {"asmc": {"lam": "fast"}})
    with pytest.raises(ConfigError, match="unknown controller"):
        make_controller("pid", NominalModel(), ForceBox(), 0.02)


def test_overrides_reach_nested_rbf_grid():
    c = make_controller("asmc", NominalModel(), ForceBox(), 0.02, {"asmc": {"rbf": {"centres_u": [0.0, 5.0], "width_u": 3.0}}})
    assert c.params.rbf.centres_u == (0.0, 5.0) and c.params.rbf.width_u == 3.0
    assert make_controller("asmc_corrected", NominalModel(), ForceBox(), 0.02).params.variant == "corrected"


def test_guard_on_small_alpha_u_keeps_yaw_command_finite():
    c = _ctrl()
    # boat pointing away from a reference moving across it: alpha_u passes through zero
    out = c.step(Measurement(0, 0, math.pi / 2, 0, 0, 0, 0), Reference(0, 0, 1e-12, 0, 0, 0))
    assert abs(out.alpha_u_mps) < 1e-6 and math.isfinite(out.tau_cr_Nm)


@pytest.fixture(scope="module")
def paper(paper_runs):
    """The scenario and the paper runs of both variants (shared with the session: tests/conftest.py)."""
    sc = paper_runs.scenario
    assert sc.t_final_s == 600.0
    return sc, {name: paper_runs[name] for name in ("asmc", "asmc_corrected")}


#: the paper scenario in process, 600 s (tests/baselines/reproduce.json holds them to the last
#: digit): what the bounds below allow is the figure + 10 %
MEASURED = {"asmc": {"miac_x_m": 1.2524916814489755, "miac_y_m": 15.05325089178009,
                     "steady_max_error_m": 0.9506859028791655},
            "asmc_corrected": {"steady_max_error_m": 0.14136304184346637}}
MARGIN = 0.10


@pytest.mark.slow
def test_paper_faithful_reproduces_table3(paper):
    """Acceptance: MIAC within 10 % of the measured 1.252 / 15.053 m (published 0.318 / 17.11 m:
    MIAC_y 12 % below, MIAC_x above, docs/controller.md says why), MIAC_x below the baseline's
    published 2.259 m, the steady error within 10 % of 0.951 m."""
    sc, logs = paper
    s = logs["asmc"].summary(200.0)
    for key, measured in MEASURED["asmc"].items():
        assert abs(s[key] - measured) <= MARGIN * measured, (key, s[key], measured)
    assert s["miac_x_m"] < 2.259 and abs(s["miac_y_m"] - 17.11) / 17.11 < 0.15
    assert logs["asmc"].diverged_at_s is None


@pytest.mark.slow
@pytest.mark.parametrize("name", ["asmc", "asmc_corrected"])
def test_paper_scenario_bounds(paper, name):
    sc, logs = paper
    log = logs[name]
    sig = log.signals
    box = sc.vessel.force_box()
    # applied forces never leave the box of eq (2)
    assert np.all((sig["tau_u_N"] >= box.tau_u_min_N) & (sig["tau_u_N"] <= box.tau_u_max_N))
    assert np.all((sig["tau_r_Nm"] >= box.tau_r_min_Nm) & (sig["tau_r_Nm"] <= box.tau_r_max_Nm))
    # after 200 s the position error stays below 1 m
    late = log.t_s >= 200.0
    assert np.max(np.hypot(sig["x_e_m"][late], sig["y_e_m"][late])) < 1.0
    # adaptive estimates stay bounded and do not grow once tracking (last 300 s)
    for key in ("du_hat_N", "dr_hat_Nm", "theta1_hat", "theta2_hat"):
        v = sig[key]
        assert np.all(np.isfinite(v)) and np.all(v >= 0.0) and np.max(v) < 1e3
        assert np.max(v[log.t_s >= 300.0]) <= 1.01 * np.max(v[log.t_s < 300.0]) + 1e-9
    # the auxiliary states act while saturated and stay near their dead zone
    assert np.max(np.abs(sig["zeta_u"])) <= AsmcParams().sigma_u + 1e-12
    # tau_u saturates at the beginning (paper Fig. 7)
    assert sig["tau_cu_N"][0] > box.tau_u_max_N and sig["tau_u_N"][0] == box.tau_u_max_N


@pytest.mark.slow
def test_corrected_variant_tracks_tighter_in_steady_state(paper):
    _, logs = paper
    faithful = logs["asmc"].summary(200.0)
    corrected = logs["asmc_corrected"].summary(200.0)
    # 0.141 m against 0.951 m: a seventh (was bounded at "less than half")
    measured = MEASURED["asmc_corrected"]["steady_max_error_m"]
    assert corrected["steady_max_error_m"] <= measured * (1.0 + MARGIN)
    assert corrected["steady_max_error_m"] / faithful["steady_max_error_m"] <= \
        measured / MEASURED["asmc"]["steady_max_error_m"] * (1.0 + MARGIN)


@pytest.mark.slow
def test_model_v_dot_source_also_converges():
    sc = load_scenario("paper_circle")
    sc2 = dataclasses.replace(sc, controller_table={"asmc": {"v_dot_source": "model"}})
    log = run_inprocess(sc2, "asmc", t_final_s=300.0)
    assert log.summary(200.0)["steady_max_error_m"] < 5.0
