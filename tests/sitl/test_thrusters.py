"""Thruster core (sitl/thrusters.py): thrust curve, ESC mapping, lag, timeout, forces."""

import math
import random

import pytest

from core.thrusters import AMBIENT_K, RAW_MAX, ThrusterSpec, generalised_forces, generalised_forces_3dof
from sitl.thrusters import EscEmulator, Thruster

# vessels.md section 3
OTTER_PORT = ThrusterSpec(name="port", x_m=-0.8, y_m=-0.395, k_pos=0.01108, k_neg=0.006445,
                          n_max_radps=104.0, n_min_radps=-102.0, time_constant_s=0.1, deadband=0.02)
OTTER_STBD = ThrusterSpec(name="starboard", x_m=-0.8, y_m=0.395, k_pos=0.01108, k_neg=0.006445,
                          n_max_radps=104.0, n_min_radps=-102.0, time_constant_s=0.1, deadband=0.02)
OTTER = (OTTER_PORT, OTTER_STBD)


def test_otter_thrust_curve_limits_and_asymmetry():
    sp = OTTER_PORT
    assert sp.thrust_max_N == pytest.approx(0.01108 * 104**2)          # 119.8 N
    assert sp.thrust_min_N == pytest.approx(-0.006445 * 102**2)        # -67.1 N
    assert sp.thrust_max_N == pytest.approx(120, abs=0.5)
    assert sp.thrust_min_N == pytest.approx(-67, abs=0.5)
    assert sp.steady_thrust_from_raw(RAW_MAX) == pytest.approx(sp.thrust_max_N)
    assert sp.steady_thrust_from_raw(-RAW_MAX) == pytest.approx(sp.thrust_min_N)
    # T = k n|n| with k by sign; symmetric n gives asymmetric thrust
    assert sp.thrust_from_n(50.0) == pytest.approx(0.01108 * 2500)
    assert sp.thrust_from_n(-50.0) == pytest.approx(-0.006445 * 2500)
    assert sp.thrust_from_n(0.0) == 0.0


def test_raw_command_mapping_and_deadband():
    sp = OTTER_PORT
    db = sp.deadband_raw
    assert db == math.floor(0.02 * 8191) == 163
    assert sp.n_cmd_from_raw(RAW_MAX) == pytest.approx(104.0)
    assert sp.n_cmd_from_raw(-RAW_MAX) == pytest.approx(-102.0)
    assert sp.n_cmd_from_raw(4000) == pytest.approx(4000 / 8191 * 104.0)
    assert sp.n_cmd_from_raw(-4000) == pytest.approx(-4000 / 8191 * 102.0)
    for c in (0, 1, -1, db, -db):
        assert sp.n_cmd_from_raw(c) == 0.0
    assert sp.n_cmd_from_raw(db + 1) == pytest.approx((db + 1) / 8191 * 104.0)
    assert sp.n_cmd_from_raw(-(db + 1)) == pytest.approx(-(db + 1) / 8191 * 102.0)
    # clamped, never beyond the limits
    assert sp.n_cmd_from_raw(100000) == pytest.approx(104.0)
    assert sp.n_cmd_from_raw(-100000) == pytest.approx(-102.0)


def test_lag_63_percent_at_one_time_constant_and_exact_for_any_dt():
    th = Thruster(OTTER_PORT)
    n_cmd = OTTER_PORT.n_cmd_from_raw(RAW_MAX)
    th.step(RAW_MAX, 0.1)
    assert th.n_radps == pytest.approx(n_cmd * (1 - math.exp(-1.0)), rel=1e-12)
    assert th.n_radps / n_cmd == pytest.approx(0.632, abs=1e-3)
    # many small steps equal one big step (exact solution, not Euler)
    a, b = Thruster(OTTER_PORT), Thruster(OTTER_PORT)
    for _ in range(1000):
        a.step(5000, 0.0005)
    b.step(5000, 0.5)
    assert a.n_radps == pytest.approx(b.n_radps, rel=1e-12)
    # a huge step lands on the command, no overshoot / instability
    c = Thruster(OTTER_PORT, n_radps=-102.0)
    c.step(RAW_MAX, 1e6)
    assert c.n_radps == n_cmd
    assert c.thrust_N() == pytest.approx(OTTER_PORT.thrust_max_N)
    # zero dt changes nothing; negative dt is an error
    c.step(0, 0.0)
    assert c.n_radps == n_cmd
    with pytest.raises(ValueError):
        c.step(0, -0.1)


def test_zero_time_constant_is_instantaneous():
    sp = ThrusterSpec(name="t", y_m=0.0, k_pos=1.0, k_neg=1.0, n_max_radps=10, n_min_radps=-10, time_constant_s=0.0)
    th = Thruster(sp)
    th.step(-RAW_MAX, 1e-3)
    assert th.n_radps == -10.0 and th.thrust_N() == -100.0


def _run(esc, t0, t1, dt, cmd=None):
    t = t0
    while t < t1 - 1e-12:
        if cmd is not None:
            esc.command(cmd, t)
        esc.step(t, dt)
        t += dt
    return t


def test_esc_timeout_stops_and_resumes():
    esc = EscEmulator(OTTER, command_timeout_s=0.3)
    assert esc.timed_out  # no command yet: stopped
    dt = 0.01
    t = _run(esc, 0.0, 2.0, dt, cmd=[6000, -6000])
    assert not esc.timed_out
    full = [s.steady_thrust_from_raw(c) for s, c in zip(OTTER, (6000, -6000))]
    assert esc.thrusts_N() == pytest.approx(full, rel=1e-6)
    # commands stop: still running until the timeout, then zero within a few T_n
    t_stop = t
    t = _run(esc, t, t_stop + 0.29, dt)
    assert not esc.timed_out
    t = _run(esc, t, t_stop + 0.3 + 5 * 0.1, dt)
    assert esc.timed_out and esc.timeout_count == 1
    assert all(abs(f) < 0.01 * 120 for f in esc.thrusts_N())
    # commands resume: recovers
    t = _run(esc, t, t + 1.0, dt, cmd=[6000, -6000])
    assert not esc.timed_out
    assert esc.thrusts_N() == pytest.approx(full, rel=1e-3)
    assert esc.status(0).error_count == 1  # the timeout event


def test_esc_rejects_bad_commands_without_raising():
    esc = EscEmulator(OTTER)
    assert esc.command([1000, 2000], 0.0)
    bad = [[1000], [1, 2, 3], [], [8192, 0], [0, -8192], [1.5, 0], [True, 0], [None, 0],
           ["1", 0], None, 42, "ab", [float("nan"), 0]]
    for b in bad:
        assert esc.command(b, 0.01) is False
    assert esc.command([0, 0], float("nan")) is False
    assert esc.rejected_count == len(bad) + 1
    assert esc.accepted_count == 1
    assert esc.status(1).error_count == len(bad) + 1
    # the last good command stays in force
    esc.step(0.05, 10.0)
    assert esc.thrusts_N() == pytest.approx([OTTER_PORT.steady_thrust_from_raw(1000),
                                             OTTER_STBD.steady_thrust_from_raw(2000)])


def test_esc_status_figures():
    esc = EscEmulator(OTTER)
    s0 = esc.status(0)
    assert (s0.rpm, s0.power_rating_pct, s0.temperature_K) == (0, 0, AMBIENT_K)
    assert s0.current_A == pytest.approx(OTTER_PORT.idle_current_A)
    t = 0.0
    for _ in range(600):  # 10 min at full thrust, port forward / starboard reverse
        esc.command([RAW_MAX, -RAW_MAX], t)
        esc.step(t, 1.0)
        t += 1.0
    s0, s1 = esc.status(0), esc.status(1)
    assert s0.rpm == round(104 * 60 / (2 * math.pi)) == 993
    assert s1.rpm == round(-102 * 60 / (2 * math.pi))
    assert s0.power_rating_pct == 100 and 0 < s1.power_rating_pct < 100
    assert s0.voltage_V == OTTER_PORT.voltage_nominal_V
    # I = I0 + |T|^1.5 / sqrt(2 rho A) / eta / V
    p_i = 119.84128**1.5 / math.sqrt(2 * 1025 * math.pi * 0.2**2 / 4)
    assert s0.current_A == pytest.approx(0.2 + p_i / 0.5 / 24.0, rel=1e-6)
    assert s0.current_A > s1.current_A > 0.2
    assert s0.temperature_K > s1.temperature_K > AMBIENT_K
    assert s0.temperature_K == pytest.approx(AMBIENT_K + 0.05 * p_i, rel=0.02)  # R_th * P_loss, eta 0.5


def test_generalised_forces_sign():
    # a starboard thruster pushing forward turns the boat to port: negative yaw moment
    assert generalised_forces([0.0, 10.0], OTTER) == pytest.approx((10.0, -3.95))
    assert generalised_forces([10.0, 0.0], OTTER) == pytest.approx((10.0, 3.95))
    assert generalised_forces([10.0, 10.0], OTTER) == pytest.approx((20.0, 0.0))
    rng = random.Random(3)
    l1, l2 = -0.395, 0.395
    for _ in range(100):
        t1, t2 = rng.uniform(-67, 120), rng.uniform(-67, 120)
        tu, tr = generalised_forces([t1, t2], OTTER)
        assert tu == pytest.approx(t1 + t2)
        assert tr == pytest.approx(-l1 * t1 - l2 * t2)  # Fossen's Otter formula
    assert generalised_forces_3dof([5.0, 7.0], OTTER)[1] == 0.0
    with pytest.raises(ValueError):
        generalised_forces([1.0], OTTER)


@pytest.mark.parametrize("change, msg", [
    ({"k_neg": 0.0}, "k_neg must be > 0"),
    ({"k_pos": -1.0}, "k_pos must be > 0"),
    ({"n_min_radps": 5.0}, "n_min_radps must be < 0"),
    ({"n_max_radps": 0.0}, "n_max_radps must be > 0"),
    ({"deadband": 1.0}, "deadband must be in [0, 1)"),
    ({"time_constant_s": -0.1}, "time_constant_s must be >= 0"),
    ({"efficiency": 1.5}, "efficiency must be in (0, 1]"),
    ({"y_m": float("nan")}, "y_m must be a finite number"),
    ({"name": ""}, "name must be a non-empty string"),
])
def test_spec_validation(change, msg):
    base = dict(name="t", y_m=0.3, k_pos=0.01, k_neg=0.01, n_max_radps=100, n_min_radps=-100, time_constant_s=0.1)
    base.update(change)
    with pytest.raises(ValueError) as exc:
        ThrusterSpec(**base)
    assert str(exc.value).startswith(msg)
