"""The LOS + PID baseline (``autopilot.control.los_pid``): hand-derived steps, saturation,
anti-windup, the gain rule, configuration, and the closed loop on the paper scenario."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from core.fields import ConfigError
from core.interface import ForceBox, Measurement, NominalModel, Reference
from core.angles import wrap_pi
from autopilot.control.los_pid import LosPid, LosPidParams, LosPidState
from autopilot.control.registry import make_controller

DT = 0.02
MODEL = NominalModel()
BOX = ForceBox()


def make(params: LosPidParams | None = None, model: NominalModel = MODEL, box: ForceBox = BOX) -> LosPid:
    return LosPid(params if params is not None else LosPidParams.from_model(model), model, box, DT)


def line_ref(x: float = 0.0, y: float = 0.0, vx: float = 2.0, vy: float = 0.0) -> Reference:
    return Reference(x, y, vx, vy, 0.0, 0.0)


# ---------------------------------------------------------------- gain rule and params


def test_gain_rule_numbers_on_the_paper_hull():
    p = LosPidParams.from_model(MODEL)
    # speed loop, w_u = 1 rad/s: P = m11 w_u, I = m11 w_u^2 / 4
    assert p.speed_kp_Ns_per_m == pytest.approx(25.8)
    assert p.speed_ki_N_per_m == pytest.approx(6.45)
    # rate loop, w_r = 5 rad/s: P = m33 w_r, I = m33 w_r^2 / 4, D = 0
    assert p.rate_kp_Nms_per_rad == pytest.approx(13.8)
    assert p.rate_ki_Nm_per_rad == pytest.approx(17.25)
    assert p.rate_kd_Nms2_per_rad == 0.0
    # outer loops a factor 4 below: K_psi = w_r/4, lookahead time 4/K_psi, k_along = w_u/4
    assert p.k_psi_per_s == pytest.approx(1.25)
    assert p.lookahead_time_s == pytest.approx(3.2)
    assert p.k_along_per_s == pytest.approx(0.25)


def test_gain_rule_scales_with_model_and_bandwidths():
    m = NominalModel(m11=50.0, m33=10.0)
    p = LosPidParams.from_model(m, speed_bandwidth_radps=2.0, rate_bandwidth_radps=8.0, loop_separation=2.0)
    assert p.speed_kp_Ns_per_m == pytest.approx(100.0)
    assert p.speed_ki_N_per_m == pytest.approx(50.0)
    assert p.rate_kp_Nms_per_rad == pytest.approx(80.0)
    assert p.rate_ki_Nm_per_rad == pytest.approx(160.0)
    assert p.k_psi_per_s == pytest.approx(4.0)
    assert p.lookahead_time_s == pytest.approx(0.5)
    assert p.k_along_per_s == pytest.approx(1.0)
    # the speed loop on m11 u_dot = tau is critically damped: m11 s^2 + P s + I = m11 (s + w/2)^2
    assert p.speed_kp_Ns_per_m ** 2 == pytest.approx(4.0 * m.m11 * p.speed_ki_N_per_m)


def test_defaults_are_the_rule_on_the_default_model():
    a, b = LosPidParams(), LosPidParams.from_model(NominalModel())
    for f in dataclasses.fields(LosPidParams):
        assert getattr(a, f.name) == pytest.approx(getattr(b, f.name)), f.name


@pytest.mark.parametrize("field,value", [
    ("speed_max_mps", 0.0), ("lookahead_min_m", -1.0), ("k_psi_per_s", 0.0), ("r_max_radps", 0.0),
    ("rate_d_filter_hz", 0.0), ("sideslip_min_speed_mps", 0.0), ("ref_speed_min_mps", 0.0),
    ("rate_kp_Nms_per_rad", -1.0), ("speed_ki_N_per_m", -0.1), ("k_along_per_s", -0.1),
    ("lookahead_time_s", math.nan), ("rate_ki_Nm_per_rad", math.inf), ("rate_ff_coupling", 1),
])
def test_invalid_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        LosPidParams(**{field: value})


def test_invalid_bandwidth_and_period():
    with pytest.raises(ValueError, match="rate_bandwidth_radps"):
        LosPidParams.from_model(MODEL, rate_bandwidth_radps=0.0)
    with pytest.raises(ValueError, match="dt_s"):
        LosPid(LosPidParams(), MODEL, BOX, 0.0)


def test_registry_builds_it_with_overrides():
    c = make_controller("los_pid", MODEL, BOX, DT, {"los_pid": {"k_psi_per_s": 2.0, "rate_ff_coupling": False}})
    assert isinstance(c, LosPid) and c.name == "los_pid" and c.dt_s == DT
    assert c.params.k_psi_per_s == 2.0 and c.params.rate_ff_coupling is False
    assert c.params.speed_kp_Ns_per_m == pytest.approx(25.8)
    with pytest.raises(ConfigError, match="controller.los_pid"):
        make_controller("los_pid", MODEL, BOX, DT, {"los_pid": {"no_such_gain": 1.0}})
    with pytest.raises(ConfigError, match="speed_max_mps"):
        make_controller("los_pid", MODEL, BOX, DT, {"los_pid": {"speed_max_mps": -1.0}})


# ---------------------------------------------------------------- hand-derived steps


@pytest.mark.parametrize("a,expected", [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3.0 * math.pi, math.pi),
    (-1.5 * math.pi, 0.5 * math.pi), (2.0 * math.pi + 0.1, 0.1), (-2.0 * math.pi - 0.1, -0.1),
    (1.0e3, math.remainder(1.0e3, 2.0 * math.pi)),
])
def test_wrap_pi(a, expected):
    w = wrap_pi(a)
    assert -math.pi < w <= math.pi
    assert w == pytest.approx(expected, abs=1e-12)


def test_on_the_point_moving_with_it_is_pure_feed_forward_straight():
    c = make()
    out = c.step(Measurement(5.0, 7.0, 0.0, 2.0, 0.0, 0.0), line_ref(5.0, 7.0, 2.0, 0.0))
    st = c.state
    assert st.along_track_m == 0.0 and st.cross_track_m == 0.0
    assert st.heading_error_rad == 0.0 and st.r_cmd_radps == 0.0 and st.U_cmd_mps == pytest.approx(2.0)
    assert out.tau_u_N == pytest.approx(MODEL.d11 * 2.0)      # FF only: d11 U_cmd
    assert out.tau_r_Nm == 0.0
    assert out.tau_cu_N == out.tau_u_N and out.tau_cr_Nm == out.tau_r_Nm
    assert (out.x_e_m, out.y_e_m) == (0.0, 0.0) and out.u_e_mps == pytest.approx(0.0)
    for name in ("v_e_mps", "s1", "s2", "alpha_u_mps", "du_hat_N", "theta1_hat", "zeta_u", "beta_r"):
        assert math.isnan(getattr(out, name)), name
    # the integrators saw zero error
    assert st.i_u_N == 0.0 and st.i_r_Nm == 0.0


def test_on_the_point_of_a_turning_reference_is_pure_feed_forward():
    # heading north-east at 3 m/s, turning: a = omega x v with omega = 0.05 rad/s
    w, U = 0.05, 3.0
    chi = math.pi / 4.0
    vx, vy = U * math.cos(chi), U * math.sin(chi)
    ref = Reference(1.0, 2.0, vx, vy, -w * vy, w * vx)
    c = make()
    out = c.step(Measurement(1.0, 2.0, chi, U, 0.0, w), ref)
    assert c.state.heading_error_rad == pytest.approx(0.0, abs=1e-15)
    assert c.state.r_cmd_radps == pytest.approx(w)               # omega_ref feed-forward
    # FF_r = -m33 f_r(u, v, r_cmd) = d33 w + (m22 - m11) u w;  FF_u = d11 U
    assert out.tau_r_Nm == pytest.approx(MODEL.d33 * w + (MODEL.m22 - MODEL.m11) * U * w)
    assert out.tau_r_Nm == pytest.approx(-MODEL.m33 * MODEL.f_r(U, 0.0, w))
    assert out.tau_u_N == pytest.approx(MODEL.d11 * U)


def test_rate_feed_forward_options():
    # on the point of a turning reference with a sideslip; zero P and a negligible heading gain,
    # so tau_r is the feed-forward at r_cmd = omega_ref + K_psi * (-beta)
    w, U, v = 0.05, 3.0, 0.5
    ref = Reference(0.0, 0.0, U, 0.0, 0.0, U * w)
    meas = Measurement(0.0, 0.0, 0.0, U, v, w)
    zero = dataclasses.replace(LosPidParams(), k_psi_per_s=1e-9, rate_kp_Nms_per_rad=0.0)
    r_cmd = w - 1e-9 * math.atan2(v, U)
    c0 = make(zero)
    assert c0.step(meas, ref).tau_r_Nm == pytest.approx(MODEL.d33 * r_cmd + (MODEL.m22 - MODEL.m11) * U * r_cmd)
    c1 = make(dataclasses.replace(zero, rate_ff_coupling=False))
    assert c1.step(meas, ref).tau_r_Nm == pytest.approx(MODEL.d33 * r_cmd)
    uv = NominalModel(yaw_coupling="uv")
    c2 = make(zero, model=uv)
    assert c2.step(meas, ref).tau_r_Nm == pytest.approx(-uv.m33 * uv.f_r(U, v, r_cmd))
    assert c2.step(meas, ref).tau_r_Nm == pytest.approx(MODEL.d33 * r_cmd + 8.0 * U * v)


@pytest.mark.parametrize("side", [+1.0, -1.0])
def test_cross_track_offset_turns_towards_the_path(side):
    # path north at 2 m/s, boat 2 m to starboard (east, side=+1) or port of the point, heading north
    c = make()
    out = c.step(Measurement(0.0, 2.0 * side, 0.0, 2.0, 0.0, 0.0), line_ref())
    st = c.state
    assert st.cross_track_m == pytest.approx(2.0 * side) and st.along_track_m == 0.0
    la = max(5.0, 3.2 * 2.0)                                   # 6.4 m
    course = math.atan2(-2.0 * side, la)
    assert st.course_cmd_rad == pytest.approx(course)
    assert st.heading_error_rad == pytest.approx(course)
    r_cmd = 1.25 * course                                      # -0.379 rad/s to port for side=+1
    assert st.r_cmd_radps == pytest.approx(r_cmd)
    assert math.copysign(1.0, r_cmd) == -side
    # FF (d33 + (m22 - m11) u) r_cmd + P r_cmd, integrator still zero
    assert out.tau_r_Nm == pytest.approx((1.9 + 8.0 * 2.0 + 13.8) * r_cmd)
    assert math.copysign(1.0, out.tau_r_Nm) == -side


def test_heading_error_wraps_across_pi():
    ref = line_ref(vx=-2.0)                                    # path due south, chi_d = pi
    c = make()
    c.step(Measurement(0.0, 0.0, -math.pi + 0.1, 2.0, 0.0, 0.0), ref)
    assert c.state.heading_error_rad == pytest.approx(-0.1)
    assert c.state.r_cmd_radps == pytest.approx(-0.125)
    c.reset()
    c.step(Measurement(0.0, 0.0, math.pi - 0.1, 2.0, 0.0, 0.0), ref)
    assert c.state.heading_error_rad == pytest.approx(0.1)
    assert c.state.r_cmd_radps == pytest.approx(0.125)


def test_sideslip_compensation_and_its_low_speed_floor():
    c = make()
    c.step(Measurement(0.0, 0.0, 0.0, 2.0, 0.5, 0.0), line_ref())
    beta = math.atan2(0.5, 2.0)
    assert c.state.sideslip_rad == pytest.approx(beta)
    assert c.state.heading_cmd_rad == pytest.approx(-beta)      # steer into the slip
    assert c.state.r_cmd_radps == pytest.approx(-1.25 * beta)
    c.reset()
    c.step(Measurement(0.0, 0.0, 0.0, 0.0, 0.5, 0.0), line_ref())
    assert c.state.sideslip_rad == pytest.approx(math.atan2(0.5, 1.0))   # u floored at 1 m/s
    c.reset()
    c.step(Measurement(0.0, 0.0, 0.0, -3.0, -0.5, 0.0), line_ref())
    assert c.state.sideslip_rad == pytest.approx(math.atan2(-0.5, 1.0))


def test_along_track_catch_up_and_speed_clamp():
    c = make()
    out = c.step(Measurement(-4.0, 0.0, 0.0, 2.0, 0.0, 0.0), line_ref())   # 4 m behind
    assert c.state.along_track_m == pytest.approx(-4.0)
    assert c.state.U_cmd_mps == pytest.approx(3.0)                         # 2 + 0.25 * 4
    assert out.u_e_mps == pytest.approx(-1.0)
    assert out.tau_u_N == pytest.approx(0.72 * 3.0 + 25.8 * 1.0)
    c.reset()
    c.step(Measurement(20.0, 0.0, 0.0, 2.0, 0.0, 0.0), line_ref())         # 20 m ahead
    assert c.state.U_cmd_mps == 0.0
    c.reset()
    c.step(Measurement(-100.0, 0.0, 0.0, 2.0, 0.0, 0.0), line_ref())       # far behind
    assert c.state.U_cmd_mps == 12.0


def test_reference_at_rest_points_at_it():
    c = make()
    c.step(Measurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), Reference(0.0, 10.0, 0.0, 0.0, 0.0, 0.0))
    assert c.state.course_cmd_rad == pytest.approx(math.pi / 2.0)
    assert c.state.along_track_m == pytest.approx(-10.0) and c.state.cross_track_m == pytest.approx(0.0)
    assert c.state.U_cmd_mps == pytest.approx(2.5)
    assert c.state.r_cmd_radps == 1.0                                      # clamped at r_max
    c.reset()
    out = c.step(Measurement(3.0, 4.0, 0.7, 0.0, 0.0, 0.0), Reference(3.0, 4.0, 0.0, 0.0, 0.0, 0.0))
    assert c.state.heading_error_rad == 0.0 and c.state.U_cmd_mps == 0.0
    assert out.tau_cu_N == 0.0 and out.tau_cr_Nm == 0.0


def test_rate_derivative_term_and_filter():
    ref = line_ref()
    kd = 0.5
    c = make(dataclasses.replace(LosPidParams(), rate_kd_Nms2_per_rad=kd))
    m0 = Measurement(0.0, 0.0, 0.0, 2.0, 0.0, 0.0)
    out0 = c.step(m0, ref)
    assert c.state.de_r_filt_radps2 == 0.0            # no derivative on the first step
    i_r = c.state.i_r_Nm
    out1 = c.step(Measurement(0.0, 0.0, 0.0, 2.0, 0.0, 0.1), ref)   # e_r drops by 0.1
    alpha = DT / (DT + 1.0 / (2.0 * math.pi * 10.0))
    de = alpha * (-0.1 / DT)
    assert c.state.de_r_filt_radps2 == pytest.approx(de)
    assert out1.tau_cr_Nm == pytest.approx(13.8 * -0.1 + i_r + kd * de)
    assert out0.tau_cr_Nm == 0.0


def test_reset_restores_every_state():
    ref = line_ref()
    meas = Measurement(-3.0, 1.0, 0.2, 1.5, 0.1, 0.02)
    c = make(dataclasses.replace(LosPidParams(), rate_kd_Nms2_per_rad=0.3))
    first = [c.step(meas, ref) for _ in range(50)]
    assert c.state.i_u_N != 0.0 and c.state.i_r_Nm != 0.0 and c.state.has_prev
    c.reset()
    assert c.state == LosPidState()
    again = [c.step(meas, ref) for _ in range(50)]
    assert [(o.tau_cu_N, o.tau_cr_Nm) for o in again] == [(o.tau_cu_N, o.tau_cr_Nm) for o in first]


# ---------------------------------------------------------------- saturation, anti-windup


def test_saturated_output_inside_box_for_extreme_inputs():
    rng = random.Random(7)
    box = ForceBox()
    c = make()
    def big(scale: float) -> float:
        return rng.choice((-1.0, 1.0)) * scale * rng.random() ** 4
    for k in range(5000):
        if k % 500 == 0:
            c.reset()
        meas = Measurement(big(1e6), big(1e6), big(1e3), big(1e3), big(1e3), big(1e3), big(1e3))
        ref = Reference(big(1e6), big(1e6), big(1e3) if k % 7 else 0.0, big(1e3) if k % 7 else 0.0,
                        big(1e3), big(1e3))
        out = c.step(meas, ref)
        assert box.tau_u_min_N <= out.tau_u_N <= box.tau_u_max_N
        assert box.tau_r_min_Nm <= out.tau_r_Nm <= box.tau_r_max_Nm
        for name in ("tau_cu_N", "tau_cr_Nm", "x_e_m", "y_e_m", "u_e_mps"):
            assert math.isfinite(getattr(out, name)), name
        st = c.state
        assert box.tau_u_min_N <= st.i_u_N <= box.tau_u_max_N
        assert box.tau_r_min_Nm <= st.i_r_Nm <= box.tau_r_max_Nm
        assert math.isfinite(st.de_r_filt_radps2)
        assert 0.0 <= st.U_cmd_mps <= 12.0 and abs(st.r_cmd_radps) <= 1.0


def test_saturated_from_the_start_freezes_the_integrator():
    ref = line_ref()
    # a boat that cannot move, 100 m behind: U_cmd = 12, P e_u = 310 N > 250 N from step one
    c = make()
    for _ in range(10_000):
        out = c.step(Measurement(-100.0, 0.0, 0.0, 0.0, 0.0, 0.0), ref)
        assert out.saturated
    assert c.state.i_u_N == 0.0


def test_anti_windup_bounds_and_unwinds_the_speed_integrator():
    ref = line_ref()
    # a persistent 1 m/s shortfall (the hull never speeds up): the integrator grows until the
    # output saturates, then stops; the naive integral over 200 s would be 6.45 * 200 = 1290 N
    c = make()
    behind = Measurement(0.0, 0.0, 0.0, 1.0, 0.0, 0.0)         # U_cmd = 2, e_u = +1
    ki_dt = 6.45 * DT
    for _ in range(10_000):
        c.step(behind, ref)
    ff_p = 0.72 * 2.0 + 25.8 * 1.0
    assert 250.0 - ff_p <= c.state.i_u_N <= 250.0 - ff_p + ki_dt
    # the error reverses: out of saturation on the first step, the integrator unwinds
    out = c.step(Measurement(0.0, 0.0, 0.0, 3.0, 0.0, 0.0), ref)
    assert not out.saturated
    assert 250.0 - 2.0 * 25.8 - 1e-9 <= out.tau_u_N <= 250.0 - 2.0 * 25.8 + ki_dt + 1e-9
    before = c.state.i_u_N
    c.step(Measurement(0.0, 0.0, 0.0, 3.0, 0.0, 0.0), ref)
    assert c.state.i_u_N == pytest.approx(before - ki_dt)


def test_anti_windup_rate_integrator_freezes_and_is_clamped():

    # saturated at +450 N m by a large kp: frozen at zero
    c = make(dataclasses.replace(LosPidParams(), rate_kp_Nms_per_rad=1000.0))
    for _ in range(1000):
        out = c.step(Measurement(0.0, 0.0, 0.0, 2.0, 0.0, 0.0), line_ref(y=50.0))  # turn hard
        assert out.tau_r_Nm == 450.0
    assert c.state.i_r_Nm == 0.0
    # unsaturated while it grows past the box (backing at -77 m/s makes FF_r + P e_r ~ -600 N m):
    # clamped at the box, IMAX = full output
    c = make()
    c.state.i_r_Nm = 300.0
    for _ in range(3000):
        out = c.step(Measurement(0.0, 0.0, 0.0, -77.0, 0.0, 0.0), line_ref(y=50.0))
        assert out.tau_r_Nm == out.tau_cr_Nm           # the yaw axis is not saturated
    assert c.state.i_r_Nm == 450.0
    assert out.tau_cr_Nm == pytest.approx((1.9 + 8.0 * -77.0 + 13.8) * 1.0 + 450.0)


# ---------------------------------------------------------------- closed loop


def test_closed_loop_paper_circle_converges():
    from tools.inprocess import run_inprocess
    from core.scenario import load_scenario
    log = run_inprocess(load_scenario("paper_ideal"), "los_pid")
    assert log.diverged_at_s is None and log.controller == "los_pid"
    s = log.summary(200.0)
    # measured at 600 s: miac_x 4.69 m, miac_y 9.39 m, steady max 2.87 m, saturated 0.0
    assert math.isfinite(s["miac_x_m"]) and math.isfinite(s["miac_y_m"])
    assert s["miac_x_m"] < 7.0 and s["miac_y_m"] < 14.0
    assert s["steady_max_error_m"] < 4.0
    assert s["saturated_fraction"] < 0.05
    assert all(math.isnan(v) for v in log.signals["s1"])


def test_closed_loop_straight_line_converges_onto_the_line():
    from tools.inprocess import run_inprocess
    from core.scenario import load_scenario
    sc = load_scenario("paper_ideal")   # the law itself: full-state feedback, the ideal actuator
    line = dataclasses.replace(sc, trajectory_table={"type": "line", "vx_mps": 2.0, "vy_mps": 0.0,
                                                     "x0_m": 0.0, "y0_m": 20.0}, t_final_s=200.0)
    log = run_inprocess(line, "los_pid")
    assert log.diverged_at_s is None
    sel = log.t_s >= 30.0
    y_e = log.signals["y_e_m"][sel]
    x_e = log.signals["x_e_m"][sel]
    # from 20 m off the line: cross-track within 0.5 m after 30 s (measured 0.32 m under the
    # paper disturbance); along-track within 3.5 m (measured 2.69 m: the sway disturbance makes
    # the hull crab up to 50 deg, and the speed loop holds surge, not ground speed)
    assert float(abs(y_e).max()) < 0.5
    assert float(abs(x_e).max()) < 3.5
    # without disturbance it converges onto the point itself
    calm = run_inprocess(dataclasses.replace(line, environment_table={"disturbance": "none"}), "los_pid")
    tail = calm.t_s >= 100.0
    assert float(abs(calm.signals["y_e_m"][tail]).max()) < 1e-3
    assert float(abs(calm.signals["x_e_m"][tail]).max()) < 1e-3
