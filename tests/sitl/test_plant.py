"""The paper's plant against analytic cases (eqs 3, 4, 51, 52) and the RK4 integrator."""

import dataclasses
import math

import pytest

from sitl.dynamics import Hull
from sitl.environment import Calm, Sum
from sitl.environment.paper_disturbance import PaperDisturbance
from sitl.integrator import rk4_hold
from core.vessel import VesselFileError, load_vessel, vessel_from_dict

PAPER = load_vessel("cybership2_paper")
LINEAR = dataclasses.replace(PAPER, quadratic=(0.0, 0.0, 0.0), cubic=(0.0, 0.0, 0.0))


def simulate(hull, x, tau_u, tau_r, t_end, dt=0.02):
    t = 0.0
    for _ in range(int(round(t_end / dt))):
        x = hull.step(t, x, tau_u, tau_r, dt)
        t += dt
    return x


def test_table1_values_loaded():
    assert (PAPER.m11, PAPER.m22, PAPER.m33, PAPER.d11, PAPER.d22, PAPER.d33) == (25.8, 33.8, 2.76, 0.72, 0.8896, 1.9)
    assert PAPER.force_box().tau_u_max_N == 250.0 and PAPER.force_box().tau_r_min_Nm == -450.0


def test_steady_surge_speed_under_constant_thrust():
    """Straight ahead: d11 u + 0.2 d11 u^2 + 0.1 d11 u^3 = tau (eq 4 with eq 51)."""
    tau = 60.0
    x = simulate(Hull(PAPER), [0.0] * 6, tau, 0.0, 400.0)
    u = x[3]
    assert PAPER.d11 * (u + 0.2 * u * u + 0.1 * u**3) == pytest.approx(tau, rel=1e-6)
    assert x[1] == 0.0 and x[4] == 0.0 and x[5] == 0.0  # no sway or yaw without yaw moment


def test_linear_free_decay_matches_exponentials():
    u0, r0 = 2.0, 0.3
    x = simulate(Hull(LINEAR), [0, 0, 0, u0, 0.0, 0.0], 0.0, 0.0, 10.0)
    assert x[3] == pytest.approx(u0 * math.exp(-PAPER.d11 / PAPER.m11 * 10.0), rel=1e-9)
    x = simulate(Hull(LINEAR), [0, 0, 0, 0.0, 0.0, r0], 0.0, 0.0, 3.0)
    assert x[5] == pytest.approx(r0 * math.exp(-PAPER.d33 / PAPER.m33 * 3.0), rel=1e-9)
    assert x[2] == pytest.approx(r0 * PAPER.m33 / PAPER.d33 * (1 - math.exp(-PAPER.d33 / PAPER.m33 * 3.0)), rel=1e-9)


def test_kinematics_eq3_heading_east():
    hull = Hull(LINEAR)
    d = hull.derivative(0.0, [0, 0, math.pi / 2, 2.0, 1.0, 0.0], 0.0, 0.0)
    assert d[0] == pytest.approx(-1.0) and d[1] == pytest.approx(2.0)  # starboard of east is south


def test_coupling_terms_eq4():
    hull = Hull(LINEAR)
    u, v, r = 2.0, 0.5, 0.1
    d = hull.derivative(0.0, [0, 0, 0, u, v, r], 10.0, 5.0)
    assert d[3] == pytest.approx((PAPER.m22 * v * r - PAPER.d11 * u + 10.0) / PAPER.m11)
    assert d[4] == pytest.approx((-PAPER.m11 * u * r - PAPER.d22 * v) / PAPER.m22)
    assert d[5] == pytest.approx(((PAPER.m11 - PAPER.m22) * u * r - PAPER.d33 * r + 5.0) / PAPER.m33)
    uv = Hull(dataclasses.replace(LINEAR, yaw_coupling="uv"))
    assert uv.derivative(0.0, [0, 0, 0, u, v, r], 0, 5.0)[5] == pytest.approx(((PAPER.m11 - PAPER.m22) * u * v - PAPER.d33 * r + 5.0) / PAPER.m33)


def test_unmodeled_dynamics_eq51():
    hull = Hull(PAPER)
    fu, fv, fr = hull.unmodeled(2.0, -1.0, 0.5)
    assert fu == pytest.approx(-0.2 * 0.72 * 4 - 0.1 * 0.72 * 8)
    assert fv == pytest.approx(-0.2 * 0.8896 * 1 + 0.1 * 0.8896 * 1)
    assert fr == pytest.approx(-0.2 * 1.9 * 0.25 - 0.1 * 1.9 * 0.125)


def test_paper_disturbance_eq52_and_bound():
    d = PaperDisturbance()
    t = 3.7
    du, dv, dr = d.forces_body(t, [0] * 6)
    assert du == pytest.approx(1 + 1.5 * math.sin(0.2 * t) + 0.5 * math.cos(0.5 * t))
    assert dv == pytest.approx(1 + 1.2 * math.sin(0.1 * t) + 0.1 * math.cos(0.4 * t))
    assert dr == pytest.approx(1 + 1.3 * math.sin(0.5 * t) + 0.2 * math.cos(0.3 * t))
    bu, bv, br = d.bound()
    assert all(abs(x) <= b for x, b in zip((du, dv, dr), (bu, bv, br)))
    samples = [d.forces_body(k * 0.1, [0] * 6) for k in range(20000)]
    for i, b in enumerate((bu, bv, br)):
        assert max(abs(s[i]) for s in samples) <= b
    s = Sum([d, Calm(), d])
    assert s.forces_body(t, [0] * 6) == pytest.approx((2 * du, 2 * dv, 2 * dr))
    assert s.bound() == pytest.approx((2 * bu, 2 * bv, 2 * br))


def test_rk4_is_fourth_order():
    f = lambda t, y: [y[1], -y[0]]  # harmonic oscillator
    errs = []
    for n in (10, 20):
        y = rk4_hold(f, 0.0, [1.0, 0.0], 1.0, substeps=n)
        errs.append(abs(y[0] - math.cos(1.0)))
    assert errs[0] / errs[1] == pytest.approx(16.0, rel=0.1)
    with pytest.raises(ValueError):
        rk4_hold(f, 0.0, [1.0, 0.0], 1.0, substeps=0)


def test_substeps_converge_at_fourth_order():
    hull = Hull(PAPER, PaperDisturbance())
    x0 = [0, 0, 0, 5.0, 1.0, 0.2]
    ref = hull.step(0.0, x0, 100.0, 50.0, 0.02, substeps=64)
    errs = [max(abs(p - q) for p, q in zip(hull.step(0.0, x0, 100.0, 50.0, 0.02, substeps=n), ref)) for n in (1, 2, 4)]
    assert errs[0] < 1e-4
    assert errs[0] / errs[1] > 10.0 and errs[1] / errs[2] > 10.0


def test_vessel_file_errors_name_the_field(tmp_path):
    with pytest.raises(VesselFileError, match=r"\[mass\]\.m22"):
        vessel_from_dict({"mass": {"m11": 1.0, "m33": 1.0}, "damping": {"d11": 1, "d22": 1, "d33": 1}}, "v.toml")
    with pytest.raises(VesselFileError, match=r"\[damping\]\.d11 must be a finite number"):
        vessel_from_dict({"mass": {"m11": 1, "m22": 1, "m33": 1}, "damping": {"d11": "x", "d22": 1, "d33": 1}}, "v.toml")
    with pytest.raises(VesselFileError, match="unknown field 'masses'"):
        vessel_from_dict({"masses": {}}, "v.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[mass\nm11 = ")
    with pytest.raises(VesselFileError, match="not valid TOML"):
        load_vessel(bad)
    with pytest.raises(VesselFileError, match="unknown vessel 'nope'"):
        load_vessel("nope")


def test_the_hulls_rk4_step_module_is_the_template_written_out():
    """sitl/rk4_6.py is generated (``python -m sitl.integrator``): the same text as the
    template unrolled for 6 states, and the same numbers as a generated 6-state step."""
    from pathlib import Path

    from sitl import integrator, rk4_6

    assert (Path(__file__).resolve().parents[2] / "sitl" / "rk4_6.py").read_text() == integrator.module_source()
    f = lambda t, y: [y[1], -y[0], math.sin(t) * y[2], y[3] * y[4], -y[5], y[0] - y[3]]  # noqa: E731
    x = [1.0, 0.5, -0.25, 2.0, 0.125, -1.5]
    assert rk4_6.step(f, 0.3, x, 0.02) == integrator.generated(6)(f, 0.3, x, 0.02)
    assert rk4_hold(f, 0.3, x, 0.02, substeps=3) == rk4_hold(f, 0.3, tuple(x), 0.02, substeps=3)
