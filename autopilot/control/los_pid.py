"""Line-of-sight guidance with PID turn-rate and PI speed loops: the ArduPilot Rover baseline.

This is the cascade ArduPilot Rover users fly today (``AR_AttitudeControl`` steering-rate
PID with feed-forward, heading P loop, throttle-speed PI with a cruise feed-forward,
integrators limited to the output range and frozen while the motors are at their limit),
stepped against the same moving reference point as the sliding-mode controllers.

Per control period ``dt_s``:

1. **Guidance onto the moving reference point.** Path-tangential frame at the reference
   point, ``chi_d = atan2(vy, vx)`` of the reference velocity (when the reference is at
   rest, ``chi_d`` points from the boat at the reference point). With ``e = p - p_d``:
   along-track ``e_a = cos(chi_d) e_x + sin(chi_d) e_y`` (> 0 ahead of the point),
   cross-track ``e_c = -sin(chi_d) e_x + cos(chi_d) e_y`` (> 0 to starboard of the path).
   Desired course ``chi_los = chi_d + atan2(-e_c, Delta)``,
   ``Delta = max(lookahead_min_m, lookahead_time_s * U_ref)``.
   Desired speed ``U_cmd = clamp(U_ref - k_along e_a, 0, speed_max_mps)`` (faster when
   behind).
2. **Course-over-ground compensation.** The hull sideslips, so the heading command is
   ``psi_cmd = chi_los - beta``, ``beta = atan2(v, max(u, sideslip_min_speed_mps))`` (the
   GPS ground course of ArduPilot; the floor on ``u`` keeps ``beta`` defined and bounded
   at low and negative surge speed). Angles are wrapped to ``(-pi, pi]``.
3. **Heading loop.** ``r_cmd = clamp(K_psi wrap(psi_cmd - psi) + omega_ref, +-r_max)``,
   ``omega_ref = (vx ay - vy ax) / (vx^2 + vy^2)`` the turn rate of the reference path.
4. **Turn-rate loop.** ``tau_cr = FF_r + P_r e_r + I_r + D_r de_r/dt`` on ``e_r = r_cmd - r``,
   with the derivative of the error low-passed at ``rate_d_filter_hz`` and the nominal-model
   feed-forward ``FF_r = -m33 f_r(u, v, r_cmd)`` (eq 4: the moment that holds ``r_cmd`` in
   steady state, ``d33 r_cmd + (m22 - m11) u r_cmd`` for the printed ``u r`` coupling;
   ``m33 dr_cmd/dt`` is neglected). With ``rate_ff_coupling = false`` it is ``d33 r_cmd``.
5. **Speed loop.** ``tau_cu = d11 U_cmd + P_u e_u + I_u`` on ``e_u = U_cmd - u``.
6. **Saturation** (eq 2) by ``ForceBox.saturate``.
7. **Anti-windup** (ArduPilot ``AC_PID`` rule): while the commanded force lies outside the
   box the integrator may only move towards zero; it is always clamped to the box range
   (ArduPilot's ``IMAX`` = full output).

Gain rule (``LosPidParams.from_model``), bandwidths chosen as a field engineer would, then
left alone (they are *not* tuned against the paper's numbers or the other controllers):

- speed loop, bandwidth ``w_u = speed_bandwidth_radps = 1.0 rad/s``:
  ``P_u = m11 w_u``, ``I_u = m11 w_u^2 / 4``. On the inertia ``m11 u_dot = tau`` the loop
  is ``m11 s^2 + P_u s + I_u = m11 (s + w_u/2)^2``: critically damped; drag only adds
  damping.
- turn-rate loop, bandwidth ``w_r = rate_bandwidth_radps = 5.0 rad/s`` (an order of
  magnitude below the 50 Hz loop rate): ``P_r = m33 w_r``, ``I_r = m33 w_r^2 / 4`` by the
  same rule, ``D_r = 0`` (the rate plant is first order, a derivative only adds apparent
  inertia and noise; ArduPilot's default ``ATC_STR_RAT_D`` is 0 too).
- outer loops one ``loop_separation = 4`` below the loop they drive:
  heading ``K_psi = w_r / 4 = 1.25 1/s``; cross-track convergence rate
  ``U / Delta = K_psi / 4``, i.e. ``lookahead_time_s = 4 / K_psi = 3.2 s``; along-track
  ``k_along = w_u / 4 = 0.25 1/s``.
- limits a field engineer sets: ``r_max = 1.0 rad/s``; ``speed_max = 12 m/s`` (below the
  ~14 m/s the paper hull reaches at full surge force); ``lookahead_min = 5 m`` (four hull
  lengths of CyberShip II).

All arithmetic is scalar ``math``; ``step`` allocates nothing but its ``ControlOutput``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.fields import Param, check_fields, spec

from core.angles import wrap_pi
from core.interface import NAN, ControlOutput, ForceBox, Measurement, NominalModel, Reference

_TAU = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class LosPidParams:
    """Gains and limits of the LOS + PID cascade. Defaults are ``from_model(NominalModel())``."""

    # guidance (step 1)
    lookahead_time_s: float = spec(3.2, "s", "Lookahead time: Delta = max(LOS_LA_MIN, LOS_LA_TIME x U_ref); >= 0",
                                   ge=0.0, param=Param("LA_TIME", 0.0, 60.0))
    lookahead_min_m: float = spec(5.0, "m", "Shortest lookahead distance Delta; > 0",
                                  gt=0.0, param=Param("LA_MIN", 0.1, 1000.0))
    k_along_per_s: float = spec(0.25, "1/s", "Along-track catch-up: U_cmd = U_ref - k e_along; >= 0",
                                ge=0.0, param=Param("K_ALONG", 0.0, 10.0))
    speed_max_mps: float = spec(12.0, "m/s", "Clamp on the speed command U_cmd; > 0",
                                gt=0.0, param=Param("SPEED_MAX", 0.05, 30.0))
    ref_speed_min_mps: float = spec(1.0e-3, "m/s", "Reference speed below which it is at rest (the course "
                                    "then points at it); > 0", gt=0.0, param=Param("REF_SPD_MIN", 1.0e-6, 10.0))
    # course-over-ground compensation (step 2)
    sideslip_min_speed_mps: float = spec(1.0, "m/s", "Floor on u in the sideslip beta = atan2(v, u); > 0",
                                         gt=0.0, param=Param("BETA_SPD_MIN", 0.01, 10.0))
    # heading loop (step 3)
    k_psi_per_s: float = spec(1.25, "1/s", "Heading P gain: turn-rate command per rad of heading error; > 0",
                              gt=0.0, param=Param("K_PSI", 1.0e-3, 100.0))
    r_max_radps: float = spec(1.0, "rad/s", "Clamp on the turn-rate command; > 0",
                              gt=0.0, param=Param("RATE_MAX", 1.0e-3, 10.0))
    # turn-rate PID (step 4)
    rate_kp_Nms_per_rad: float = spec(13.8, "N m s/rad", "Turn-rate PID: P gain; >= 0",
                                      ge=0.0, param=Param("RATE_P", 0.0, 1.0e9))
    rate_ki_Nm_per_rad: float = spec(17.25, "N m/rad", "Turn-rate PID: I gain; >= 0",
                                     ge=0.0, param=Param("RATE_I", 0.0, 1.0e9))
    rate_kd_Nms2_per_rad: float = spec(0.0, "N m s^2/rad", "Turn-rate PID: D gain; >= 0",
                                       ge=0.0, param=Param("RATE_D", 0.0, 1.0e9))
    rate_d_filter_hz: float = spec(10.0, "Hz", "Low-pass cut-off on the rate error's derivative; > 0",
                                   gt=0.0, param=Param("RATE_FLTD", 0.01, 500.0))
    rate_ff_coupling: bool = spec(True, "", "Turn-rate feed-forward: 1 -m33 f_r(u, v, r_cmd) with the hull "
                                  "coupling, 0 d33 r_cmd only", param=Param("RATE_FF_CPL", 0, 1))
    # speed PI (step 5)
    speed_kp_Ns_per_m: float = spec(25.8, "N s/m", "Speed PI: P gain; >= 0",
                                    ge=0.0, param=Param("SPD_P", 0.0, 1.0e9))
    speed_ki_N_per_m: float = spec(6.45, "N/m", "Speed PI: I gain; >= 0",
                                   ge=0.0, param=Param("SPD_I", 0.0, 1.0e9))

    def __post_init__(self) -> None:
        check_fields(self, "los_pid")

    @classmethod
    def from_model(cls, model: NominalModel, *, speed_bandwidth_radps: float = 1.0,
                   rate_bandwidth_radps: float = 5.0, loop_separation: float = 4.0) -> "LosPidParams":
        """The gain rule of the module docstring on the nominal inertias ``m11, m33``."""
        for name, val in (("speed_bandwidth_radps", speed_bandwidth_radps),
                          ("rate_bandwidth_radps", rate_bandwidth_radps), ("loop_separation", loop_separation)):
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"los_pid: {name} must be a finite number > 0, got {val}")
        w_u, w_r, n = speed_bandwidth_radps, rate_bandwidth_radps, loop_separation
        k_psi = w_r / n
        return cls(
            lookahead_time_s=n / k_psi,
            k_along_per_s=w_u / n,
            k_psi_per_s=k_psi,
            rate_kp_Nms_per_rad=model.m33 * w_r,
            rate_ki_Nm_per_rad=model.m33 * w_r * w_r / 4.0,
            rate_kd_Nms2_per_rad=0.0,
            speed_kp_Ns_per_m=model.m11 * w_u,
            speed_ki_N_per_m=model.m11 * w_u * w_u / 4.0,
        )


@dataclass(slots=True)
class LosPidState:
    """Every internal state (the first five) and the last step's guidance signals."""

    i_u_N: float = 0.0                  # speed-loop integrator, as its force contribution
    i_r_Nm: float = 0.0                 # rate-loop integrator, as its moment contribution
    e_r_prev_radps: float = 0.0         # last rate error, for the derivative
    de_r_filt_radps2: float = 0.0       # low-passed derivative of the rate error
    has_prev: bool = False              # False until one rate error has been seen
    # diagnostics of the last step (outputs, not states)
    along_track_m: float = NAN
    cross_track_m: float = NAN
    course_cmd_rad: float = NAN
    sideslip_rad: float = NAN
    heading_cmd_rad: float = NAN
    heading_error_rad: float = NAN
    r_cmd_radps: float = NAN
    U_cmd_mps: float = NAN


class LosPid:
    """LOS guidance + heading P + turn-rate PID + speed PI (see the module docstring)."""

    name = "los_pid"

    def __init__(self, params: LosPidParams, model: NominalModel, box: ForceBox, dt_s: float) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError("los_pid: dt_s must be a finite number > 0")
        self.params, self.model, self.box, self.dt_s = params, model, box, float(dt_s)
        p = params
        # scalars cached for the hot loop
        self._T_la = p.lookahead_time_s
        self._la_min = p.lookahead_min_m
        self._k_along = p.k_along_per_s
        self._U_max = p.speed_max_mps
        self._U_ref_min = p.ref_speed_min_mps
        self._u_beta_min = p.sideslip_min_speed_mps
        self._k_psi = p.k_psi_per_s
        self._r_max = p.r_max_radps
        self._kp_r = p.rate_kp_Nms_per_rad
        self._ki_r_dt = p.rate_ki_Nm_per_rad * self.dt_s
        self._kd_r = p.rate_kd_Nms2_per_rad
        tc = 1.0 / (_TAU * p.rate_d_filter_hz)
        self._d_alpha = self.dt_s / (self.dt_s + tc)
        self._kp_u = p.speed_kp_Ns_per_m
        self._ki_u_dt = p.speed_ki_N_per_m * self.dt_s
        self._d11 = model.d11
        self._d33 = model.d33
        # FF_r = -m33 f_r(u, v, r_cmd) = d33 r_cmd + c_ff * (u r_cmd | u v)
        self._c_ff = (model.m22 - model.m11) if (p.rate_ff_coupling and model.yaw_coupling != "none") else 0.0
        self._ff_uv = model.yaw_coupling == "uv"
        self._u_lo, self._u_hi = box.tau_u_min_N, box.tau_u_max_N
        self._r_lo, self._r_hi = box.tau_r_min_Nm, box.tau_r_max_Nm
        self.reset()

    def reset(self) -> None:
        """Integrators, derivative memory and diagnostics back to their initial values."""
        self.state = LosPidState()

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        st = self.state
        x = meas.x_m
        y = meas.y_m
        psi = meas.psi_rad
        u = meas.u_mps
        v = meas.v_mps
        r = meas.r_radps
        vx = ref.vx_mps
        vy = ref.vy_mps
        ex = x - ref.x_m
        ey = y - ref.y_m

        # 1. guidance in the path-tangential frame of the moving reference point
        U2 = vx * vx + vy * vy
        U_ref = math.sqrt(U2)
        if U_ref > self._U_ref_min:
            c = vx / U_ref
            s = vy / U_ref
            chi_d = math.atan2(vy, vx)
            omega_ref = (vx * ref.ay_mps2 - vy * ref.ax_mps2) / U2
        else:  # reference at rest: path direction from the boat to the point
            dist = math.hypot(ex, ey)
            if dist > 0.0:
                c = -ex / dist
                s = -ey / dist
                chi_d = math.atan2(-ey, -ex)
            else:
                c = math.cos(psi)
                s = math.sin(psi)
                chi_d = psi
            omega_ref = 0.0
        along = c * ex + s * ey
        cross = c * ey - s * ex
        la = self._T_la * U_ref
        if la < self._la_min:
            la = self._la_min
        course = wrap_pi(chi_d + math.atan2(-cross, la))
        U_cmd = U_ref - self._k_along * along
        U_cmd = 0.0 if U_cmd < 0.0 else (self._U_max if U_cmd > self._U_max else U_cmd)

        # 2. course-over-ground compensation
        beta = math.atan2(v, u if u > self._u_beta_min else self._u_beta_min)
        psi_cmd = wrap_pi(course - beta)

        # 3. heading loop
        e_psi = wrap_pi(psi_cmd - psi)
        r_cmd = self._k_psi * e_psi + omega_ref
        r_max = self._r_max
        r_cmd = r_max if r_cmd > r_max else (-r_max if r_cmd < -r_max else r_cmd)

        # 4. turn-rate PID with nominal-model feed-forward
        e_r = r_cmd - r
        if st.has_prev:
            de = st.de_r_filt_radps2
            de += self._d_alpha * ((e_r - st.e_r_prev_radps) / self.dt_s - de)
            if not math.isfinite(de):
                de = 0.0
        else:
            de = 0.0
        ff_r = self._d33 * r_cmd + self._c_ff * u * (v if self._ff_uv else r_cmd)
        tau_cr = ff_r + self._kp_r * e_r + st.i_r_Nm + self._kd_r * de

        # 5. speed PI with linear-drag feed-forward
        e_u = U_cmd - u
        tau_cu = self._d11 * U_cmd + self._kp_u * e_u + st.i_u_N

        if tau_cu != tau_cu:
            tau_cu = 0.0
        if tau_cr != tau_cr:
            tau_cr = 0.0
        # 6. saturation, eq (2)
        tau_u, tau_r = self.box.saturate(tau_cu, tau_cr)
        out = ControlOutput(tau_cu, tau_cr, tau_u, tau_r, ex, ey, u - U_cmd)

        # 7. integrate the states, with the AC_PID anti-windup rule
        i_u = st.i_u_N
        d_iu = self._ki_u_dt * e_u
        if tau_u == tau_cu or (i_u > 0.0 and d_iu < 0.0) or (i_u < 0.0 and d_iu > 0.0):
            i_u += d_iu
            i_u = self._u_hi if i_u > self._u_hi else (self._u_lo if i_u < self._u_lo else i_u)
            st.i_u_N = i_u if i_u == i_u else 0.0
        i_r = st.i_r_Nm
        d_ir = self._ki_r_dt * e_r
        if tau_r == tau_cr or (i_r > 0.0 and d_ir < 0.0) or (i_r < 0.0 and d_ir > 0.0):
            i_r += d_ir
            i_r = self._r_hi if i_r > self._r_hi else (self._r_lo if i_r < self._r_lo else i_r)
            st.i_r_Nm = i_r if i_r == i_r else 0.0
        st.e_r_prev_radps = e_r if math.isfinite(e_r) else 0.0
        st.de_r_filt_radps2 = de
        st.has_prev = True

        st.along_track_m = along
        st.cross_track_m = cross
        st.course_cmd_rad = course
        st.sideslip_rad = beta
        st.heading_cmd_rad = psi_cmd
        st.heading_error_rad = e_psi
        st.r_cmd_radps = r_cmd
        st.U_cmd_mps = U_cmd
        return out
