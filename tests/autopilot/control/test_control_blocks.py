"""Each block of the controller against hand-derived values (paper Section 3, errata)."""

import math
import random

import pytest

from autopilot.control.adaptive import disturbance_bound_rate, mlp_weight_rate, project
from autopilot.control.auxiliary import auxiliary_step
from core.interface import ForceBox, NominalModel
from autopilot.control.rbf import GaussianGrid
from autopilot.control.shunting import shunting_rate, shunting_steady_state
from autopilot.control.surge_law import surge_command, surge_surface
from autopilot.control.virtual_law import virtual_law
from autopilot.control.yaw_law import guard_coefficient, sway_surface, yaw_coefficient, yaw_command


def test_virtual_law_is_rotated_desired_velocity():
    rng = random.Random(1)
    for _ in range(200):
        psi = rng.uniform(-4, 4)
        x, y, xd, yd = (rng.uniform(-50, 50) for _ in range(4))
        vx, vy = rng.uniform(-9, 9), rng.uniform(-9, 9)
        lam, big_m = 4.5, 2.0
        vl = virtual_law(x, y, psi, 0.0, 0.0, xd, yd, vx, vy, 0.0, 0.0, lam, big_m)
        mu = math.sqrt((x - xd) ** 2 + (y - yd) ** 2 + big_m)
        a = vx - lam * (x - xd) / mu
        b = vy - lam * (y - yd) / mu
        # R(psi)^T [a, b]
        assert vl.alpha_u_mps == pytest.approx(math.cos(psi) * a + math.sin(psi) * b, abs=1e-12)
        assert vl.alpha_v_mps == pytest.approx(-math.sin(psi) * a + math.cos(psi) * b, abs=1e-12)
        # Remark 1: the pull towards the reference never exceeds lambda (from the law's output,
        # rotated back to NED: alpha_ned - v_d)
        c, s = math.cos(psi), math.sin(psi)
        a_n = c * vl.alpha_u_mps - s * vl.alpha_v_mps
        a_e = s * vl.alpha_u_mps + c * vl.alpha_v_mps
        assert math.hypot(a_n - vx, a_e - vy) < lam


def test_zero_error_gives_reference_velocity_in_body_frame():
    vl = virtual_law(10.0, 5.0, math.pi / 2, 0, 0, 10.0, 5.0, 3.0, 4.0, 0, 0, 4.5, 2.0)
    assert (vl.x_e_m, vl.y_e_m) == (0.0, 0.0)
    assert vl.alpha_u_mps == pytest.approx(4.0)   # heading east: east velocity is surge
    assert vl.alpha_v_mps == pytest.approx(-3.0)  # north velocity is to port


def test_position_errors_decay_when_velocity_errors_vanish():
    """Eq (10)-(11): with u = alpha_u, v = alpha_v the error obeys e_dot = -lambda e / mu."""
    x, y, psi, t, dt = 0.0, 0.0, 0.3, 0.0, 0.01
    ref = lambda t: (300 * math.sin(0.03 * t), 300 * math.cos(0.03 * t), 9 * math.cos(0.03 * t), -9 * math.sin(0.03 * t))
    e0 = None
    for _ in range(2000):
        xd, yd, vx, vy = ref(t)
        vl = virtual_law(x, y, psi, 0, 0, xd, yd, vx, vy, 0, 0, 4.5, 2.0)
        e = math.hypot(vl.x_e_m, vl.y_e_m)
        e0 = e if e0 is None else e0
        u, v = vl.alpha_u_mps, vl.alpha_v_mps
        x += dt * (u * math.cos(psi) - v * math.sin(psi))
        y += dt * (u * math.sin(psi) + v * math.cos(psi))
        psi += dt * 0.05
        t += dt
    # closes at (almost) lambda = 4.5 m/s while |e| >> sqrt(M)
    assert e0 - e == pytest.approx(4.5 * 20.0, rel=0.01)


def test_chi_is_the_derivative_of_alpha_v_plus_r_alpha_u():
    """Eq (23)-(24) with errata row 1: alpha_v_dot = chi - r alpha_u, checked by finite differences."""
    rng = random.Random(7)
    for _ in range(50):
        x, y, psi = rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-3, 3)
        u, v, r = rng.uniform(-3, 9), rng.uniform(-3, 3), rng.uniform(-0.5, 0.5)
        t = rng.uniform(0, 100)

        def at(tt):
            xx = x + (tt - t) * (u * math.cos(psi) - v * math.sin(psi))
            yy = y + (tt - t) * (u * math.sin(psi) + v * math.cos(psi))
            pp = psi + (tt - t) * r
            w = 0.03
            return virtual_law(xx, yy, pp, u, v, 300 * math.sin(w * tt), 300 * math.cos(w * tt),
                               300 * w * math.cos(w * tt), -300 * w * math.sin(w * tt),
                               -300 * w * w * math.sin(w * tt), -300 * w * w * math.cos(w * tt), 4.5, 2.0)

        h = 1e-5
        num = (at(t + h).alpha_v_mps - at(t - h).alpha_v_mps) / (2 * h)
        vl = at(t)
        # the straight-line motion used above has u, v constant but psi turning: the body
        # velocity stays (u, v), so the analytic formula applies exactly
        assert vl.chi_mps2 - r * vl.alpha_u_mps == pytest.approx(num, abs=1e-5)


@pytest.mark.parametrize("alpha", [-9.0, -1.0, 0.0, 0.5, 3.0, 9.0])
def test_shunting_steady_state(alpha):
    a, b = 1.0, 10.0
    beta = 0.0
    for _ in range(20000):
        beta += 0.001 * shunting_rate(beta, alpha, a, b, b)
    expected = b * alpha / (a + abs(alpha))   # errata row 6 with B = D
    assert beta == pytest.approx(expected, abs=1e-6)
    assert shunting_steady_state(alpha, a, b, b) == pytest.approx(expected)
    assert abs(beta) < b


def test_shunting_threshold_functions():
    # eq (14) with f(a) = max(a, 0), g(a) = max(-a, 0)
    assert shunting_rate(0.3, 2.0, 1.0, 5.0, 7.0) == pytest.approx(-0.3 + (5.0 - 0.3) * 2.0)
    assert shunting_rate(0.3, -2.0, 1.0, 5.0, 7.0) == pytest.approx(-0.3 - (7.0 + 0.3) * 2.0)


def test_rbf_separable_norm_equals_full_network():
    grid = GaussianGrid()
    rng = random.Random(3)
    for _ in range(50):
        u, v, r = rng.uniform(-5, 15), rng.uniform(-10, 10), rng.uniform(-1, 1)
        theta = grid.features(u, v, r)
        assert theta.shape == (grid.n_nodes,)
        assert grid.sq_norm(u, v, r) == pytest.approx(float(theta @ theta), rel=1e-12, abs=1e-300)
    assert grid.n_nodes == 8 * 5 * 5
    with pytest.raises(ValueError, match="width_u"):
        GaussianGrid(width_u=0.0)


def test_adaptive_rates_match_eqs_17_19():
    assert disturbance_bound_rate(2.0, 0.5, 1.0, 2.8, 0.06, 0.1) == pytest.approx(2.8 * (0.5 * math.tanh(0.5) - 0.06 * 1.9))
    assert mlp_weight_rate(3.0, 2.0, 0.7, 10.0, 0.8) == pytest.approx(10.0 * (0.5 * 4.0 * 0.7 - 0.8 * 3.0))
    assert project(-1.0, 10.0) == 0.0 and project(20.0, 10.0) == 10.0 and project(math.nan, 10.0) == 10.0


def test_auxiliary_state_leaves_zero_under_saturation_and_decays_after():
    zeta, dt, k, sigma = 0.0, 0.02, 4.0, 0.1
    for _ in range(50):  # saturated from below: commanded 400 N, applied 250 N
        zeta = auxiliary_step(zeta, s=2.0, dtau=-150.0, k=k, sigma=sigma, dt_s=dt)
    assert zeta == pytest.approx(-sigma)  # slides on the dead-zone boundary with the sign of dtau
    for n in range(1, 101):
        zeta = auxiliary_step(zeta, s=2.0, dtau=0.0, k=k, sigma=sigma, dt_s=dt)
    assert zeta == pytest.approx(-sigma * math.exp(-k * 100 * dt), rel=1e-9)  # exp(-K t) decay


def test_auxiliary_paper_dead_zone_never_acts():
    # errata row 3: as printed, a state starting at zero never leaves the dead zone
    zeta = 0.0
    for _ in range(100):
        zeta = auxiliary_step(zeta, 1.0, -500.0, 4.0, 0.1, 0.02, dead_zone_rule="paper")
    assert zeta == 0.0


def test_auxiliary_small_saturation_outside_dead_zone_is_exact():
    # frozen-coefficient exact step: zeta' = ss + (zeta - ss) exp(-a h)
    zeta, s, dtau, k, h = 0.5, 0.0, 0.01, 4.0, 0.02
    c = 0.5 * dtau * dtau
    a = k + c / zeta**2
    ss = dtau / a
    assert auxiliary_step(zeta, s, dtau, k, 0.1, h) == pytest.approx(ss + (zeta - ss) * math.exp(-a * h))


def test_surge_law_eq21():
    tau, nn = surge_command(s1=0.5, u_e_mps=0.2, beta_u_dot=0.3, f_u=-0.1, phi_sq=1.5, theta1_hat=2.0,
                            du_hat_N=3.0, zeta_u=-0.1, m11=25.8, gamma1=0.1, eps1=1.0, rho1=0.1, ks1=1.0)
    h1 = 25.8 * 0.3 - 0.1 * 25.8 * 0.2 - 25.8 * -0.1
    assert nn == pytest.approx(0.5 * 0.5 * 2.0 * 1.5)
    assert tau == pytest.approx(-nn + h1 - 3.0 * math.tanh(0.5) - 0.05 - 0.1)
    assert surge_surface(0.2, 4.0, 0.1) == pytest.approx(0.6)


def test_yaw_law_eq33_and_variants():
    assert yaw_coefficient("paper", 9.0, 8.0, 25.8, 33.8) == 9.0
    assert yaw_coefficient("corrected", 9.0, 8.0, 25.8, 33.8) == pytest.approx(9.0 - 25.8 / 33.8 * 8.0)
    assert guard_coefficient(0.0, 0.5) == 0.5 and guard_coefficient(-0.1, 0.5) == -0.5
    assert guard_coefficient(3.0, 0.5) == 3.0 and guard_coefficient(-3.0, 0.5) == -3.0
    s2 = sway_surface(0.2, 0.1, 0.5, 0.1)
    assert s2 == pytest.approx(0.1 + 0.05)
    tau, nn = yaw_command(s2, 0.2, 0.1, 0.05, 0.3, 0.4, -0.2, 1.2, 2.0, 1.5, 0.1, 9.0, 2.76, 0.1, 0.05, 0.1, 1.0)
    h2 = 2.76 * (0.4 - 0.05 * 0.3 - 0.1 * (0.2 - 0.1))
    inner = h2 - 0.5 * s2 * 2.0 * 1.2 - 1.5 * math.tanh(s2 / 0.05) - 0.1 * s2 + 0.1
    assert tau == pytest.approx(inner / 9.0 - 2.76 * -0.2)


def test_force_box_eq2():
    box = ForceBox()
    assert box.saturate(1e9, -1e9) == (250.0, -450.0)
    assert box.saturate(100.0, 20.0) == (100.0, 20.0)
    assert box.saturate(math.nan, math.inf) == (0.0, 450.0)
    with pytest.raises(ValueError):
        ForceBox(10.0, -10.0)


def test_nominal_model_eq4():
    m = NominalModel()
    assert m.f_u(2.0, 1.0, 0.1) == pytest.approx(33.8 / 25.8 * 0.1 - 0.72 / 25.8 * 2.0)
    assert m.f_v(2.0, 1.0, 0.1) == pytest.approx(-25.8 / 33.8 * 0.2 - 0.8896 / 33.8)
    assert m.f_r(2.0, 1.0, 0.1) == pytest.approx((25.8 - 33.8) / 2.76 * 0.2 - 1.9 / 2.76 * 0.1)
    m_uv = NominalModel(yaw_coupling="uv")
    assert m_uv.f_r(2.0, 1.0, 0.1) == pytest.approx((25.8 - 33.8) / 2.76 * 2.0 - 1.9 / 2.76 * 0.1)
