"""Current (Gauss-Markov), wind (Blendermann), waves (JONSWAP, shaping filter) and their config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.environment import Sum
from sitl.environment.config import COMPONENT_NAMES, component_seed, components_from_table
from sitl.environment.current import GaussMarkov, GaussMarkovCurrent, gauss_markov_coefficients
from sitl.environment.waves import (
    WaveForces,
    encounter_frequency,
    hs_fully_developed_m,
    jonswap_spectrum,
    shaping_filter_discrete,
)
from sitl.environment.wind import Wind, blendermann_coefficients

RHO = 1.224
AT_REST_NORTH = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def _run_gm(mu: float, sigma: float, h: float, n: int, seed: int) -> np.ndarray:
    gm = GaussMarkov(mu, sigma)
    xi = np.random.default_rng(seed).standard_normal(n).tolist()
    out = np.empty(n)
    for k in range(n):
        out[k] = gm.step(h, xi[k])
    return out


# ----------------------------------------------------------------------------- Gauss-Markov
def test_current_speed_stationary_mean_variance_and_correlation():
    mu, sigma, mean, h, n = 0.5, 0.2, 1.0, 0.5, 100_000
    c = GaussMarkovCurrent(mean, sigma, mu, 0.0, 10.0, 0.3, 0.0, 0.0, seed=11)
    v = np.empty(n)
    for k in range(n):
        c.advance(k * h, h)
        v[k] = c.speed_mps
    std_theory = sigma / math.sqrt(2.0 * mu)  # 0.2
    assert c.speed_stationary_std == pytest.approx(std_theory)
    assert abs(v.mean() - mean) < 0.01  # estimator std ~0.0018
    assert v.std() == pytest.approx(std_theory, rel=0.05)
    d = v - v.mean()
    lag1 = float(np.dot(d[:-1], d[1:]) / np.dot(d, d))
    assert lag1 == pytest.approx(math.exp(-mu * h), abs=0.02)


def test_exact_discretisation_composes_and_variance_is_step_independent():
    mu, sigma = 1.0, 0.3
    # two steps of h are one step of 2h, exactly
    for h in (0.01, 0.3, 2.0):
        p1, q1 = gauss_markov_coefficients(mu, sigma, h)
        p2, q2 = gauss_markov_coefficients(mu, sigma, 2 * h)
        assert p1 * p1 == pytest.approx(p2, rel=1e-12)
        assert p1 * p1 * q1 * q1 + q1 * q1 == pytest.approx(q2 * q2, rel=1e-12)
    var_theory = sigma**2 / (2 * mu)
    for h, n in ((0.02, 200_000), (0.5, 60_000), (4.0, 60_000)):
        x = _run_gm(mu, sigma, h, n, seed=3)
        assert x.var() == pytest.approx(var_theory, rel=0.08), h
    # contrast: Euler-Maruyama at mu h = 1 doubles the variance (sigma^2 / (mu (2 - mu h)))
    x, xi = 0.0, np.random.default_rng(3).standard_normal(60_000)
    e = np.empty(xi.size)
    for k, z in enumerate(xi):
        x = (1 - mu * 1.0) * x + sigma * math.sqrt(1.0) * z
        e[k] = x
    assert e.var() == pytest.approx(2 * var_theory, rel=0.08)


def test_random_walk_limit_and_clamping():
    assert gauss_markov_coefficients(0.0, 0.1, 4.0) == (1.0, pytest.approx(0.2))
    c = GaussMarkovCurrent(0.3, 0.05, 0.0, 0.2, 0.4, 0.0, 0.0, 0.0, seed=5)
    v = np.empty(20_000)
    for k in range(v.size):
        c.advance(k * 0.1, 0.1)
        v[k] = c.speed_mps
    assert v.min() >= 0.2 and v.max() <= 0.4
    assert np.any(v == 0.2) and np.any(v == 0.4)  # both clamps were active
    with pytest.raises(ValueError, match="speed_max_mps"):
        GaussMarkovCurrent(0.3, 0.05, 0.0)  # unbounded random walk
    with pytest.raises(ValueError, match="speed_min_mps <= mean_speed_mps"):
        GaussMarkovCurrent(0.5, 0.0, 0.1, 0.0, 0.4)


def test_current_direction_convention_and_no_force():
    # flows TOWARDS the east: sets a north-heading boat to starboard
    c = GaussMarkovCurrent(0.5, 0.0, 0.0, 0.0, 1.0, math.pi / 2)
    n, e = c.velocity_ned()
    assert n == pytest.approx(0.0, abs=1e-12) and e == pytest.approx(0.5)
    assert c.current_ned(12.0) == c.velocity_ned()
    u, v = c.velocity_body(0.0)
    assert u == pytest.approx(0.0, abs=1e-12) and v == pytest.approx(0.5)
    u, v = c.velocity_body(math.pi / 2)  # heading east: a following current
    assert u == pytest.approx(0.5) and v == pytest.approx(0.0, abs=1e-12)
    u, v = c.velocity_body(math.pi)  # heading south: east is to port
    assert u == pytest.approx(0.0, abs=1e-12) and v == pytest.approx(-0.5)
    assert c.forces_body(0.0, AT_REST_NORTH) == (0.0, 0.0, 0.0)
    assert c.bound() == (0.0, 0.0, 0.0)
    assert c.direction_rad == pytest.approx(math.pi / 2)


def _stream(make, n=200, dt=0.1):
    env = make()
    out = []
    state = [0.0, 0.0, 0.4, 1.0, 0.1, 0.0]
    for k in range(n):
        env.advance(k * dt, dt)
        f = env.forces_body(k * dt, state)
        if isinstance(env, GaussMarkovCurrent):
            f = env.current_ned(k * dt)
        out.append(f)
    return np.array(out)


@pytest.mark.parametrize("factory", [
    lambda s: GaussMarkovCurrent(0.3, 0.05, 0.1, 0.0, 1.0, 0.0, 0.05, 0.1, seed=s),
    lambda s: Wind(8.0, 0.5, gust_sigma_mps=1.5, gust_mu=0.2, seed=s),
    lambda s: WaveForces(0.4, 2.0, 0.1, (50.0, 50.0, 5.0), (1.0, 0.0, 0.0), (0.5, 0.5, 0.1), 0.05, seed=s),
], ids=["current", "wind", "waves"])
def test_reproducible_with_seed_and_different_with_another(factory):
    a = _stream(lambda: factory(42))
    b = _stream(lambda: factory(42))
    c = _stream(lambda: factory(43))
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


# ----------------------------------------------------------------------------- wind
def test_head_and_stern_wind_on_a_boat_at_rest():
    V = 10.0
    q = 0.5 * RHO * V * V
    head = Wind(V, 0.0)  # from the north, boat heading north
    du, dv, dr = head.forces_body(0.0, AT_REST_NORTH)
    assert du < 0.0  # pushed backwards
    assert du == pytest.approx(-q * 0.55 * 0.3)
    assert dv == pytest.approx(0.0, abs=1e-9) and dr == pytest.approx(0.0, abs=1e-9)
    assert head.relative_wind(AT_REST_NORTH) == (pytest.approx(V), pytest.approx(0.0))
    stern = Wind(V, math.pi)  # from the south
    du, dv, dr = stern.forces_body(0.0, AT_REST_NORTH)
    assert du == pytest.approx(+q * 0.80 * 0.3)
    assert dv == pytest.approx(0.0, abs=1e-9) and dr == pytest.approx(0.0, abs=1e-9)


def test_beam_wind_signs():
    V = 10.0
    q = 0.5 * RHO * V * V
    # from the east = from starboard for a north-heading boat: gamma = -pi/2, pushed to port
    w = Wind(V, math.pi / 2)
    assert w.relative_wind(AT_REST_NORTH)[1] == pytest.approx(-math.pi / 2)
    du, dv, dr = w.forces_body(0.0, AT_REST_NORTH)
    assert abs(du) < 1e-9 and dv == pytest.approx(-q * 0.90 * 0.8)
    # s_L = 0: C_N = -0.18 (pi/2 - pi/2) C_Y = 0 at the beam
    assert dr == pytest.approx(0.0, abs=1e-9)
    # from the west (port): pushed to starboard
    assert Wind(V, -math.pi / 2).forces_body(0.0, AT_REST_NORTH)[1] == pytest.approx(q * 0.90 * 0.8)
    # a north wind on a boat heading east comes from port: pushed to starboard (south)
    assert Wind(V, 0.0).forces_body(0.0, [0, 0, math.pi / 2, 0, 0, 0])[1] > 0.0
    # lateral area centroid forward: a starboard beam wind turns the bow to port (d_r < 0)
    assert Wind(V, math.pi / 2, s_L_m=0.2).forces_body(0.0, AT_REST_NORTH)[2] < 0.0


def test_wind_depends_only_on_relative_direction():
    w1 = Wind(7.0, 0.7)
    w2 = Wind(7.0, 0.0)
    f1 = w1.forces_body(0.0, [3.0, 4.0, 0.7 + 0.3, 0.0, 0.0, 0.0])
    f2 = w2.forces_body(0.0, [0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    assert f1 == pytest.approx(f2, abs=1e-12)


def test_blendermann_signs_and_symmetry():
    p = dict(A_Fw_m2=0.3, A_Lw_m2=0.8, L_m=2.0, s_L_m=0.1, CD_t=0.9, CD_lAF_bow=0.55,
             CD_lAF_stern=0.8, delta=0.55)
    g = np.linspace(0.0, math.pi, 721)
    cx, cy, cn = blendermann_coefficients(g, **p)
    cxm, cym, cnm = blendermann_coefficients(-g, **p)
    np.testing.assert_allclose(cxm, cx, atol=1e-15)   # C_X even
    np.testing.assert_allclose(cym, -cy, atol=1e-15)  # C_Y odd
    np.testing.assert_allclose(cnm, -cn, atol=1e-15)  # C_N odd (|gamma| in the lever)
    assert blendermann_coefficients(0.0, **p)[0] == pytest.approx(-0.55)
    assert blendermann_coefficients(math.pi, **p)[0] == pytest.approx(+0.80)
    assert blendermann_coefficients(-math.pi, **p)[0] == pytest.approx(+0.80)
    assert blendermann_coefficients(math.pi / 2, **p)[1] == pytest.approx(0.9)
    assert blendermann_coefficients(-math.pi / 2, **p)[1] == pytest.approx(-0.9)
    # head sector pushes astern, stern sector ahead; C_X continuous (0) at the switch
    assert np.all(cx[g < math.pi / 2 - 1e-9] < 0) and np.all(cx[g > math.pi / 2 + 1e-9] > 0)
    assert blendermann_coefficients(math.pi / 2, **p)[0] == pytest.approx(0.0, abs=1e-15)
    # the Blendermann lever moves from forward (head winds) to aft (stern winds)
    c_n, c_y = blendermann_coefficients(0.2, **p)[2], blendermann_coefficients(0.2, **p)[1]
    assert c_n / c_y == pytest.approx(0.1 / 2.0 - 0.18 * (0.2 - math.pi / 2))


def test_relative_wind_from_boat_motion():
    still = Wind(0.0, 0.0)
    du, dv, dr = still.forces_body(0.0, [0, 0, 1.0, 2.0, 0.0, 0.0])  # 2 m/s ahead into still air
    assert du == pytest.approx(-0.5 * RHO * 4.0 * 0.55 * 0.3)
    assert abs(dv) < 1e-12 and abs(dr) < 1e-12
    # sliding sideways to starboard into still air: air from starboard, pushed to port
    assert still.forces_body(0.0, [0, 0, 0.0, 0.0, 1.0, 0.0])[1] == pytest.approx(-0.5 * RHO * 0.9 * 0.8)
    # running downwind at the wind speed: no relative wind, no force
    tail = Wind(2.0, math.pi)  # from the south, boat heading north at 2 m/s
    assert tail.forces_body(0.0, [0, 0, 0.0, 2.0, 0.0, 0.0]) == pytest.approx((0.0, 0.0, 0.0), abs=1e-20)


def test_gust_statistics_and_bound():
    w = Wind(8.0, 0.0, gust_sigma_mps=1.0, gust_mu=0.5, seed=9)
    n, h = 40_000, 0.5
    s = np.empty(n)
    for k in range(n):
        w.advance(k * h, h)
        s[k] = w.wind_speed_mps
    assert s.mean() == pytest.approx(8.0, abs=0.05)
    assert s.std() == pytest.approx(1.0, rel=0.05)
    d = s - s.mean()
    assert np.dot(d[:-1], d[1:]) / np.dot(d, d) == pytest.approx(math.exp(-0.5 * h), abs=0.02)
    # bound(): the worst angle at V_mean + 3 sigma = 11 m/s; exceeded only by rare gusts
    assert np.mean(s > 11.0) < 0.003
    b = np.array(w.bound())
    at_bound_speed = Wind(11.0, 0.0)
    assert b == pytest.approx(np.array(at_bound_speed.bound()))
    for psi in np.linspace(-math.pi, math.pi, 997):
        f = np.abs(at_bound_speed.forces_body(0.0, [0, 0, psi, 0, 0, 0]))
        assert np.all(f <= b * (1 + 1e-9))
    q = 0.5 * RHO * 121.0
    assert b[0] >= q * 0.80 * 0.3 * (1 - 1e-12)  # at least the stern value (oblique is a bit worse)
    assert b[1] >= q * 0.9 * 0.8                              # at least the beam value
    with pytest.raises(ValueError, match="gust_mu"):
        Wind(5.0, 0.0, gust_sigma_mps=1.0, gust_mu=0.0)


# ----------------------------------------------------------------------------- waves
def test_jonswap_integral_and_peak():
    w = np.linspace(1e-3, 30.0, 300_001)
    for Hs, w0 in ((1.0, 1.0), (0.3, 2.1), (2.5, 0.6)):
        S = jonswap_spectrum(w, Hs, w0)
        m0 = np.trapezoid(S, w)
        ratio = m0 * 16.0 / Hs**2
        assert ratio == pytest.approx(1.0024, abs=0.001)  # measured: +0.24 % for gamma 3.3
        assert abs(w[np.argmax(S)] - w0) < 2e-4            # the peak is at w0
    # environment.md's literal alpha = 0.2 Hs^2 w0^4 / g^2, with (1 - 0.287 ln gamma): 36 % low
    lit = np.trapezoid(jonswap_spectrum(w, 1.0, 1.0, alpha_factor=0.2), w) * 16.0
    assert lit == pytest.approx(0.6415, abs=0.001)
    # gamma = 1 is Pierson-Moskowitz: exactly Hs^2 / 16
    assert np.trapezoid(jonswap_spectrum(w, 1.0, 1.0, gamma=1.0), w) * 16.0 == pytest.approx(1.0, abs=1e-4)
    assert jonswap_spectrum(0.0, 1.0, 1.0) == 0.0
    assert isinstance(jonswap_spectrum(1.0, 1.0, 1.0), float)


def test_encounter_frequency_and_fully_developed_height():
    assert encounter_frequency(1.0, 0.0, 0.3) == pytest.approx(1.0)
    assert encounter_frequency(1.0, 2.0, math.pi) == pytest.approx(1.0 + 2.0 / 9.81)  # head seas
    assert encounter_frequency(1.0, 2.0, 0.0) == pytest.approx(1.0 - 2.0 / 9.81)      # following
    assert hs_fully_developed_m(10.0) == pytest.approx(0.21 * 100 / 9.81)


def test_shaping_filter_discretisation_is_exact():
    w0, lam = 1.3, 0.1
    phi1, L1 = shaping_filter_discrete(w0, lam, 0.2)
    phi2, L2 = shaping_filter_discrete(w0, lam, 0.4)
    np.testing.assert_allclose(phi1 @ phi1, phi2, atol=1e-12)
    np.testing.assert_allclose(phi1 @ L1 @ L1.T @ phi1.T + L1 @ L1.T, L2 @ L2.T, atol=1e-12)
    # small-step limit: Q ~ B B^T h with B = [0, 1]
    _, Ls = shaping_filter_discrete(w0, lam, 1e-4)
    assert (Ls @ Ls.T)[1, 1] == pytest.approx(1e-4, rel=1e-3)


@pytest.mark.parametrize("h", [0.25, 1.0])
def test_shaping_filter_output_variance_and_drift(h):
    Hs, w0, lam = 1.0, 2.0, 0.1
    wf = WaveForces(Hs, w0, lam, (1.0, 1.0, 1.0), drift_mean=(5.0, -2.0, 1.0),
                    drift_sigma=(1.0, 0.5, 0.2), drift_mu=0.2, seed=21)
    # sigma_w from the spectrum peak, K_w = 2 lambda w0 sigma_w
    assert wf.sigma_w == pytest.approx(math.sqrt(jonswap_spectrum(w0, Hs, w0)))
    assert wf.K_w == pytest.approx(2 * lam * w0 * wf.sigma_w)
    var_theory = wf.K_w**2 / (4 * lam * w0)
    assert wf.elevation_std_m**2 == pytest.approx(var_theory)
    assert var_theory * 16 / Hs**2 == pytest.approx(0.311, abs=0.002)  # peak matching: 31 % of m0
    n = 60_000 if h == 0.25 else 30_000
    y = np.empty((n, 3))
    d = np.empty((n, 3))
    for k in range(n):
        wf.advance(k * h, h)
        y[k] = wf.elevation_m()
        d[k] = wf.drift()
    assert y.var() == pytest.approx(var_theory, rel=0.06)
    for i in range(3):
        assert y[:, i].var() == pytest.approx(var_theory, rel=0.12)
    assert abs(np.corrcoef(y[:, 0], y[:, 1])[0, 1]) < 0.05  # independent axes
    np.testing.assert_allclose(d.mean(axis=0), [5.0, -2.0, 1.0], atol=0.06)
    np.testing.assert_allclose(d.std(axis=0), [1.0, 0.5, 0.2], rtol=0.08)
    f = wf.forces_body(0.0, AT_REST_NORTH)
    assert f == pytest.approx(tuple(np.array(wf.elevation_m()) + np.array(wf.drift())))


def test_wave_variance_match_and_bound():
    wf = WaveForces(0.8, 1.5, 0.1, (100.0, 50.0, 10.0), (2.0, 0.0, -1.0), (1.0, 0.0, 0.5), 0.05,
                    sigma_match="variance")
    assert wf.elevation_std_m == pytest.approx(0.8 / 4)
    assert wf.force_std() == pytest.approx((20.0, 10.0, 2.0))
    assert wf.bound() == pytest.approx((3 * 20 + 2 + 3, 3 * 10, 3 * 2 + 1 + 1.5))
    with pytest.raises(ValueError, match="lambda_"):
        WaveForces(0.5, 1.0, 1.2, (1, 1, 1))
    with pytest.raises(ValueError, match="gains_per_m"):
        WaveForces(0.5, 1.0, 0.1, (1, 1))


def test_components_sum_with_environment_protocol():
    env = Sum([Wind(5.0, 0.0, seed=1), GaussMarkovCurrent(0.2, seed=2),
               WaveForces(0.2, 2.0, 0.1, (10, 10, 1), seed=3)])
    env.advance(0.0, 0.05)
    assert len(env.forces_body(0.05, AT_REST_NORTH)) == 3
    assert all(b >= 0 for b in env.bound())


# ----------------------------------------------------------------------------- config
FULL = {
    "disturbance": "paper",  # not ours: left to the caller
    "current": {"mean_speed_mps": 0.3, "mean_direction_rad": 1.57, "sigma_speed": 0.02,
                "mu_speed": 0.01, "speed_max_mps": 0.6},
    "wind": {"speed_mps": 6.0, "direction_rad": 0.0, "gust_sigma_mps": 1.0, "gust_mu": 0.1},
    "waves": {"Hs_m": 0.3, "w0_radps": 2.1, "gains_per_m": [100.0, 100.0, 10.0],
              "drift_mean": [2.0, 0.0, 0.0]},
}


def test_components_from_table_builds_in_order():
    parts = components_from_table(FULL, "environment", 7)
    assert [type(p) for p in parts] == [GaussMarkovCurrent, Wind, WaveForces]
    assert COMPONENT_NAMES == ("current", "wind", "waves")
    assert parts[1].speed_mps == 6.0 and parts[2].gains_per_m == (100.0, 100.0, 10.0)
    assert components_from_table({}, "environment", 7) == []


@pytest.mark.parametrize("sub, patch, message", [
    ("wind", {"speed_mps": -3}, r"\[environment\.wind\]\.speed_mps must be >= 0, got -3"),
    ("wind", {"speed_mps": "fast"}, r"\[environment\.wind\]\.speed_mps must be a finite number"),
    ("wind", {"A_Fw_m2": 0.0}, r"\[environment\.wind\]\.A_Fw_m2 must be > 0, got 0.0"),
    ("wind", {"gust_sigma_mps": 1.0, "gust_mu": 0.0}, r"\[environment\.wind\]: gust_mu must be > 0"),
    ("current", {"sigma_speed": -0.1}, r"\[environment\.current\]\.sigma_speed must be >= 0"),
    ("current", {"speed_max_mps": 0.1}, r"\[environment\.current\]: need speed_min_mps"),
    ("current", {"seed": 1.5}, r"\[environment\.current\]\.seed must be an integer"),
    ("waves", {"gains_per_m": [1, 2]}, r"\[environment\.waves\]\.gains_per_m must be an array of three"),
    ("waves", {"lambda": 1.5}, r"\[environment\.waves\]\.lambda must be in \(0, 1\), got 1.5"),
    ("waves", {"drift_sigma": [1, -1, 0]}, r"\[environment\.waves\]\.drift_sigma entries must be >= 0"),
    ("waves", {"sigma_match": "rms"}, r"\[environment\.waves\]\.sigma_match must be one of 'peak', 'variance'"),
    ("waves", {"w0_radps": 0}, r"\[environment\.waves\]\.w0_radps must be > 0, got 0"),
])
def test_config_errors_name_the_field(sub, patch, message):
    table = {sub: {**FULL[sub], **patch}}
    with pytest.raises(ValueError, match=message):
        components_from_table(table, "environment", 0)


def test_config_unknown_required_and_not_a_table():
    with pytest.raises(ValueError, match=r"unknown field \[environment\.wind\]\.speed \(known: A_Fw_m2, .*speed_mps"):
        components_from_table({"wind": {"speed": 3.0}}, "environment", 0)
    with pytest.raises(ValueError, match=r"\[environment\.waves\]\.gains_per_m is required"):
        components_from_table({"waves": {"Hs_m": 0.3, "w0_radps": 2.0}}, "environment", 0)
    with pytest.raises(ValueError, match=r"\[environment\.current\] must be a table"):
        components_from_table({"current": 0.3}, "environment", 0)


def test_component_seeds_are_independent_of_other_components():
    assert component_seed(7, "wind") == component_seed(7, "wind")
    assert component_seed(7, "wind") != component_seed(7, "waves")
    assert component_seed(7, "wind") != component_seed(8, "wind")
    assert 0 <= component_seed(-1, "wind") < 2**63
    alone = components_from_table({"wind": FULL["wind"]}, "environment", 7)[0]
    crowd = components_from_table(FULL, "environment", 7)[1]
    other = components_from_table({"wind": FULL["wind"]}, "environment", 8)[0]
    fixed = components_from_table({"wind": {**FULL["wind"], "seed": 123}}, "environment", 7)[0]
    direct = Wind(6.0, 0.0, gust_sigma_mps=1.0, gust_mu=0.1, seed=123)
    a, b, c, e, f = ([], [], [], [], [])
    for k in range(50):
        for w, out in ((alone, a), (crowd, b), (other, c), (fixed, e), (direct, f)):
            w.advance(k * 0.1, 0.1)
            out.append(w.gust_mps)
    assert a == b and a != c and e == f
