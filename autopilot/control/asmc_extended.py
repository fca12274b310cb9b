"""``asmc_extended``: the paper's law (virtual laws (9), surfaces (12), (22), adaptive bounds
(17), (29), MLP network (19), (31), auxiliary systems (20), (32), shunting models (13), (25))
with five options for real boats, each switchable for an ablation (issue 10):

a ``pivot``       full inertia: the law runs at the pivot point ``x_p = m23/m22``, where the
                  sway equation has no yaw moment (``extended_model``), with ``m33p``
b ``realisable``  saturation = the forces the allocator realises (``TwinThrusterAllocator``),
                  not the box of eq (2); no integration/adaptation wind-up while limited
c ``rule``        every gain from ``extended_gains.rule_gains`` (else Table 2), including
                  the slope cap of the switching term (``eps = d_hat/K``)
d ``low_speed``   ``1/g`` regularised to ``g/(g^2 + g0^2)`` and a heading term where
                  ``|g|`` is small (no singularity, no sign jump at ``alpha_u -> 0``);
                  one-sided where the reference has ``g <= g0`` (CyberShip II)
e ``observer``    velocities and ``v_p_dot`` from ``velocity_observer`` (no measured second
                  derivative, 10 Hz navigation bridged by the model); its surge and yaw
                  disturbance estimates cancelled in (21), (33)
f ``rest``        a heading channel while the reference is at rest: the bow into the flow
                  the observer sees (``weathervane``) or at the reference's fixed heading,
                  blended in and out continuously (no jump in the command)
g ``rate_envelope`` the yaw moment kept where the yaw rate stays within 0.9 of the vessel's
                  admissible ``r_max`` (the set ``|r| <= r_lim`` made forward invariant)

Equations, stability reasoning and measurements: docs/controller_extended.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .asmc import AsmcState
from .adaptive import disturbance_bound_rate, mlp_weight_rate, project
from .auxiliary import auxiliary_step
from .extended_gains import ExtendedGains, rest_gains, rule_gains, table2_gains, top_speed_mps
from .extended_model import PivotModel
from .shunting import shunting_rate, shunting_step
from .velocity_observer import VelocityObserver
from .virtual_law import virtual_law
from .weathervane import Weathervane, equivalent_current
from core.fields import Param, check_fields, spec
from core.angles import wrap_pi
from core.interface import COMMAND_CAP, ControlOutput, ForceBox, Measurement, NominalModel, Reference

EXTENDED_OPTIONS = ("pivot", "realisable", "rule", "low_speed", "observer", "rest", "rate_envelope")
#: a reference slower than this, not accelerating, is at rest (twice HOLD's 0.01 m/s hint)
REST_SPEED_MPS = 0.02
#: a fixed heading at rest bends by at most this to hold the point (docs/station_keeping.md)
FIXED_TOL_RAD = math.radians(10.0)
REST_ACCEL_MPS2 = 1e-3
#: the loop delay the rule assumes for the navigation solution (a 10 Hz GNSS/INS)
NAV_PERIOD_S = 0.1


def _option(default: bool, pid: str, doc: str):
    return spec(default, "", doc + " (docs/controller_extended.md)", param=Param(pid, 0, 1))


_DESIGNED = "designed from the scenario (registry defaults: asmc_extended.extended_defaults)"


@dataclass(frozen=True, slots=True)
class ExtendedParams:
    """The options (all on by default) and the figures the rule is given (designed from the
    scenario by ``extended_defaults``; the gains are derived, not parameters)."""

    pivot: bool = _option(True, "PIVOT", "Option a: the law at the pivot point (full inertia)")
    realisable: bool = _option(True, "REALISE", "Option b: saturation = what the allocator realises")
    rule: bool = _option(True, "RULE", "Option c: every gain from the one rule (else Table 2)")
    low_speed: bool = _option(True, "LOW_SPD", "Option d: regularised 1/g and low-speed heading term")
    observer: bool = _option(True, "OBSERVER", "Option e: velocity/disturbance observer for v_dot")
    rest: bool = _option(True, "REST", "Option f: heading channel at rest (weathervane or fixed heading)")
    rate_envelope: bool = _option(False, "RATE_ENV", "Option g: yaw moment within the admissible yaw-rate envelope")
    yaw_rate_max_radps: float = spec(math.inf, "rad/s", "The vessel's admissible yaw rate r_max ([limits] r_max_radps)",
                                     gt=0.0, allow_inf=True, not_param=_DESIGNED)
    reference_speed_mps: float = spec(1.0, "m/s", "Reference speed bound U_ref the rule is given", ge=0.0,
                                      not_param=_DESIGNED)
    top_speed_mps: float = spec(math.inf, "m/s", "Top speed U_top (inf: from the surge drag and the thrusters)",
                                gt=0.0, allow_inf=True, not_param=_DESIGNED)
    surge_drag_extra: tuple[float, float] = spec((0.0, 0.0), "", "Eq (51) [unmodeled] surge quadratic and cubic "
                                                 "terms (times d11), standing in for a speed trial", length=2,
                                                 not_param=_DESIGNED)
    nav_period_s: float = spec(NAV_PERIOD_S, "s", "Period of the navigation solution the controller is fed",
                               gt=0.0, not_param=_DESIGNED + ": 1 / [sensors].nav_rate_hz")
    thrusters: object = spec((), "", "The vessel's [[thrusters]] (core.thrusters.ThrusterSpec) for the allocator",
                             not_param=_DESIGNED)
    estimate_max: float = spec(1.0e6, "", "Cap of the adaptive estimates (projection)", gt=0.0,
                               param=Param("EST_MAX", 1.0, 1.0e9))

    def __post_init__(self) -> None:
        check_fields(self, "asmc_extended")


@dataclass(slots=True)
class ExtendedState(AsmcState):
    """The paper's nine states (``asmc.AsmcState``) plus what the extensions hold."""

    tau_u_N: float = 0.0      # realised forces of the last step (observer input)
    tau_r_Nm: float = 0.0
    r_prev: float | None = None
    rest: float = 0.0         # option f: weight of the rest channel, 0 (tracking) .. 1 (at rest)
    psi_rest_rad: float = 0.0  # the heading when the rest began (the calm-water heading)
    rest_side: int = 0        # a turn of more than 90 deg at rest keeps this side (+1 starboard)
    rest_trim_rad: float = 0.0  # the lateral integral: the anchor turned off the weathervane
    hold_N: float = 0.0       # the realised surge force, low-passed: the thrust that holds the boat


class Saturation:
    """What the thrusters can realise: the allocator's prioritised set (option b) or the
    box of eq (2). ``apply`` returns the realised pair and whether the demand was limited."""

    def __init__(self, box: ForceBox, allocator=None) -> None:
        self.box = box
        self.allocator = allocator

    def apply(self, tau_cu: float, tau_cr: float) -> tuple[float, float, bool, bool]:
        u, r = self.box.saturate(tau_cu, tau_cr)
        if self.allocator is None:
            return u, r, u != tau_cu, r != tau_cr
        res = self.allocator.allocate(u, r)
        if not res.limited:
            return u, r, u != tau_cu, r != tau_cr
        lim_r = abs(res.achieved_tau_r_Nm - tau_cr) > 1e-3 * (1.0 + abs(tau_cr)) + 0.05
        lim_u = abs(res.achieved_tau_u_N - tau_cu) > 1e-3 * (1.0 + abs(tau_cu)) + 0.5
        return res.achieved_tau_u_N, res.achieved_tau_r_Nm, lim_u, lim_r

    def realised(self, tau_u: float, tau_r: float) -> tuple[float, float]:
        """The forces the thrusters produce for the command ``(tau_u, tau_r)`` in steady
        state: the allocator's ``achieved_*`` (int14 commands), or the pair itself."""
        if self.allocator is None:
            return tau_u, tau_r
        res = self.allocator.allocate(tau_u, tau_r)
        return res.achieved_tau_u_N, res.achieved_tau_r_Nm

    def limits(self) -> tuple[float, float, float]:
        """``(F_u forward, F_u reverse magnitude, N_max)`` realisable one axis at a time
        (inside the box of eq (2) and, with an allocator, by the thrusters)."""
        b = self.box
        f_f, f_r, n = b.tau_u_max_N, -b.tau_u_min_N, min(b.tau_r_max_Nm, -b.tau_r_min_Nm)
        if self.allocator is None:
            return f_f, f_r, n
        lo, hi = self.allocator.surge_range_N(0.0)
        r_lo, r_hi = self.allocator.yaw_range_Nm()
        return min(hi, f_f), min(-lo, f_r), min(r_hi, -r_lo, n)


def ref_turn_rate(ref: Reference) -> float:
    """The reference's turn rate ``(vx ay - vy ax) / |v|^2`` [rad/s] (0 at rest)."""
    q = ref.vx_mps * ref.vx_mps + ref.vy_mps * ref.vy_mps
    return (ref.vx_mps * ref.ay_mps2 - ref.vy_mps * ref.ax_mps2) / q if q > 1e-6 else 0.0


def _finite(x: float) -> float:
    if x != x:
        return 0.0
    return COMMAND_CAP if x > COMMAND_CAP else (-COMMAND_CAP if x < -COMMAND_CAP else x)


class AsmcExtended:
    name = "asmc_extended"

    def __init__(self, params: ExtendedParams, model: PivotModel, saturation: Saturation, dt_s: float,
                 thruster_lag_s: float = 0.0) -> None:
        if not dt_s > 0.0:
            raise ValueError("asmc_extended: dt_s must be > 0")
        self.params = params
        self.model = model
        self.sat = saturation
        self.dt_s = float(dt_s)
        f_u, _, n_max = saturation.limits()
        delay = self.dt_s + thruster_lag_s + params.nav_period_s
        if params.rule:
            self.gains: ExtendedGains = rule_gains(model.m11, model.m22, model.m33p, params.top_speed_mps,
                                                   f_u, n_max, params.reference_speed_mps, self.dt_s, delay,
                                                   params.nav_period_s)
        else:
            self.gains = table2_gains(self.dt_s, params.nav_period_s)
        self.observer = VelocityObserver(model, self.gains.omega_o, self.dt_s)
        self.rest_g = rest_gains(self.gains, model.d33, model.d33_quad, n_max, f_u)
        #: the flow as the observer sees it (option f), calm below 5 mm/s
        self.vane = Weathervane(self.rest_g.vane_tau_s, 0.005)
        #: g at the reference speed on a straight line: <= g0 when the sway damping coupling
        #: d23 outweighs the speed term (CyberShip II below 0.9 m/s)
        self.g_ref = model.yaw_coefficient(params.reference_speed_mps, params.reference_speed_mps, 0.0, 0.0)
        self.one_sided = self.g_ref <= self.gains.g0
        #: the regularisation of 1/g: g0, or |g_ref| on such a hull (the scale of g there)
        self.g_reg = max(self.gains.g0, abs(self.g_ref)) if self.one_sided else self.gains.g0
        self.reset()

    def reset(self) -> None:
        self.state = ExtendedState(du_hat_N=self.gains.du0, dr_hat_Nm=self.gains.dr0)
        self.observer.reset()
        self.vane.reset()

    def _velocities(self, meas: Measurement) -> tuple[float, float, float, float]:
        """``(u, v_p, r, v_p_dot)`` from the observer (option e) or the raw measurement."""
        m = self.model
        xp = m.x_p_m
        y = (meas.u_mps, meas.v_mps + xp * meas.r_radps, meas.r_radps)
        if self.params.observer:
            u, vp, r = self.observer.estimate(y)
            return u, vp, r, m.sway_rhs(u, vp, r) / m.m22 + self.observer.wh[1]
        st = self.state
        r_dot = 0.0 if st.r_prev is None else (meas.r_radps - st.r_prev) / self.dt_s
        return y[0], y[1], y[2], meas.v_dot_mps2 + xp * r_dot

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        p, m, gn, st, h = self.params, self.model, self.gains, self.state, self.dt_s
        u, vp, r, vp_dot = self._velocities(meas)
        xp = m.x_p_m
        c, s = math.cos(meas.psi_rad), math.sin(meas.psi_rad)
        # the reference for the pivot point: x_p ahead of the origin along the reference course
        spd = math.hypot(ref.vx_mps, ref.vy_mps)
        shift = xp / (spd + 0.1)
        vl = virtual_law(meas.x_m + xp * c, meas.y_m + xp * s, meas.psi_rad, u, vp,
                         ref.x_m + shift * ref.vx_mps, ref.y_m + shift * ref.vy_mps,
                         ref.vx_mps, ref.vy_mps, ref.ax_mps2, ref.ay_mps2, gn.lam, gn.big_m)
        alpha_u = vl.alpha_u_mps
        u_e, v_e = u - alpha_u, vp - vl.alpha_v_mps
        alpha_v_dot = vl.chi_mps2 - r * alpha_u
        beta_u_dot = shunting_rate(st.beta_u, alpha_u, gn.A_u, gn.B_u, gn.B_u)
        beta_r_dot = shunting_rate(st.beta_r, vl.chi_mps2, gn.A_r, gn.B_r, gn.B_r)
        phi_sq = gn.rbf.sq_norm(u, vp, r)

        # surge: surface (12), law (21) with the pivot-point f_u
        s1 = u_e + gn.gamma1 * st.int_u_e_m
        nn_u = 0.5 * s1 * st.theta1_hat * phi_sq
        eps1 = max(gn.eps1, st.du_hat_N / gn.K1)
        h1 = m.m11 * beta_u_dot - gn.gamma1 * m.m11 * u_e - m.surge_rhs(u, vp, r)
        tau_cu = -nn_u + h1 - st.du_hat_N * math.tanh(s1 / eps1) - gn.rho1 * s1 + gn.ks1 * st.zeta_u

        # sway/yaw: surface (22) at the pivot point, law (33) with the true coefficient g
        s2 = (vp_dot - alpha_v_dot) + gn.gamma2 * v_e
        nn_r = 0.5 * s2 * st.theta2_hat * phi_sq
        eps2 = max(gn.eps2, st.dr_hat_Nm / gn.K2)
        u_dot = (m.surge_rhs(u, vp, r) + st.tau_u_N) / m.m11
        h2 = m.m33p * (beta_r_dot - r * beta_u_dot - gn.gamma2 * (vp_dot - alpha_v_dot)
                       + (m.m11 * u_dot * r + m.sway_damping(vp, r) * vp_dot) / m.m22)
        inner = h2 - nn_r - st.dr_hat_Nm * math.tanh(s2 / eps2) - gn.rho2 * s2
        g = m.yaw_coefficient(alpha_u, u, vp, r)
        if p.low_speed:
            # with g <= 0 the heading is an unstable zero dynamics of s2 = 0 (docs/
            # controller_extended.md, d): on a hull whose reference point has g <= g0 the
            # heading term alone steers; elsewhere g < 0 is a transient the law crosses
            gp = (g if g > 0.0 else 0.0) if self.one_sided else g
            g2, g02 = gp * gp, self.g_reg * self.g_reg
            inv_g = gp / (g2 + g02)
            # where |g| is small the sway surface cannot steer: turn the bow towards the
            # desired velocity (a PD on its bearing in the body frame), faded by its speed
            a2 = alpha_u * alpha_u + vl.alpha_v_mps * vl.alpha_v_mps
            fade = a2 / (a2 + gn.u0 * gn.u0)
            w_h = 0.5 * gn.omega_i
            e_psi = math.atan2(vl.alpha_v_mps, alpha_u) if a2 > 0.0 else 0.0
            # the bow leads the desired velocity by the steady sideslip of the reference turn
            # (feedforward from the reference: no feedback through the inverse-response sway)
            r_ref = ref_turn_rate(ref)
            e_psi -= m.steady_sideslip_rad(spd, r_ref)
            e_psi = math.atan2(math.sin(e_psi), math.cos(e_psi))
            hold = (g02 / (g2 + g02)) * m.m33p * (2.0 * w_h * (r - fade * r_ref) - w_h * w_h * fade * e_psi)
        else:
            gg = g if abs(g) >= gn.g0 else (gn.g0 if g >= 0.0 else -gn.g0)
            inv_g, hold = 1.0 / gg, 0.0
        tau_cr = inner * inv_g - m.yaw_rhs(u, vp, r) - hold + gn.ks2 * st.zeta_r
        sig = st.rest
        if sig > 0.0:
            # option f: at rest the yaw moment holds a heading instead of the sway surface
            tau_cr = (1.0 - sig) * tau_cr + sig * self._rest_moment(meas, ref, u, vp, r)
        if p.observer:
            # the matched (surge, yaw) disturbances the observer estimates, cancelled: left to
            # the capped switching term they offset s1, s2 by d / (2 w_i m) (composite law)
            wh = self.observer.wh
            tau_cu -= m.m11 * wh[0]
            tau_cr -= m.m33p * wh[2]

        if p.rate_envelope and math.isfinite(p.yaw_rate_max_radps):
            # option g: r_dot = -w_i (r -+ r_lim) at the edges of |r| <= r_lim, the law inside
            base = -m.yaw_rhs(u, vp, r) - (m.m33p * self.observer.wh[2] if p.observer else 0.0)
            r_lim = 0.9 * p.yaw_rate_max_radps
            hi = base + m.m33p * gn.omega_i * (r_lim - r)
            lo = base - m.m33p * gn.omega_i * (r_lim + r)
            tau_cr = hi if tau_cr > hi else (lo if tau_cr < lo else tau_cr)
        tau_cu, tau_cr = _finite(tau_cu), _finite(tau_cr)
        tau_u, tau_r, lim_u, lim_r = self.sat.apply(tau_cu, tau_cr)
        out = ControlOutput(tau_cu, tau_cr, tau_u if lim_u else tau_cu, tau_r if lim_r else tau_cr,
                            vl.x_e_m, vl.y_e_m, u_e, v_e, s1, s2, alpha_u, vl.alpha_v_mps,
                            st.du_hat_N, st.dr_hat_Nm, st.theta1_hat, st.theta2_hat, nn_u, nn_r,
                            st.zeta_u, st.zeta_r, st.beta_u, st.beta_r)

        # integrate the internal states over the period
        dtu, dtr = tau_u - tau_cu, tau_r - tau_cr
        windup_u = p.realisable and lim_u
        windup_r = p.realisable and lim_r
        cap = p.estimate_max
        if not (windup_u and dtu * u_e > 0.0):
            st.int_u_e_m += h * u_e
        st.beta_u = shunting_step(st.beta_u, alpha_u, gn.A_u, gn.B_u, gn.B_u, h)
        st.beta_r = shunting_step(st.beta_r, vl.chi_mps2, gn.A_r, gn.B_r, gn.B_r, h)
        gu = 0.0 if windup_u else 1.0
        gr = (0.0 if windup_r else 1.0) * (1.0 - st.rest)   # the sway surface is not flown at rest
        st.du_hat_N = project(st.du_hat_N + h * disturbance_bound_rate(
            st.du_hat_N, gu * s1, eps1, gn.Gamma1, gn.kappa1, gn.du0), cap)
        st.dr_hat_Nm = project(st.dr_hat_Nm + h * disturbance_bound_rate(
            st.dr_hat_Nm, gr * s2, eps2, gn.Gamma2, gn.kappa2, gn.dr0), cap)
        st.theta1_hat = project(st.theta1_hat + h * mlp_weight_rate(
            st.theta1_hat, gu * s1, phi_sq, gn.varsigma1, gn.phi1), gn.theta1_max)
        st.theta2_hat = project(st.theta2_hat + h * mlp_weight_rate(
            st.theta2_hat, gr * s2, phi_sq, gn.varsigma2, gn.phi2), gn.theta2_max)
        st.zeta_u = auxiliary_step(st.zeta_u, s1, dtu, gn.K_zeta_u, gn.sigma_u, h)
        st.zeta_r = auxiliary_step(st.zeta_r, s2, dtr, gn.K_zeta_r, gn.sigma_r, h)
        st.tau_u_N, st.tau_r_Nm = tau_u, tau_r
        st.r_prev = meas.r_radps
        if p.observer:
            self.observer.update((meas.u_mps, meas.v_mps + xp * meas.r_radps, meas.r_radps), tau_u, tau_r)
            wh = self.observer.wh
            turning = r / self.rest_g.vane_turn_radps
            self.vane.update(h, meas.psi_rad, equivalent_current(m.d11, m.d11_quad, u, m.m11 * wh[0]),
                             equivalent_current(m.d22, m.d22_quad, vp - xp * r, m.m22 * wh[1]),
                             1.0 / (1.0 + turning * turning))
        if p.rest:
            st.hold_N += min(1.0, h / self.rest_g.vane_tau_s) * (abs(tau_u) - st.hold_N)
            self._rest_blend(meas, ref, spd)
        if not math.isfinite(st.int_u_e_m):
            st.int_u_e_m = 0.0
        return out


    # -- option f: the heading channel at rest -------------------------------------------------

    def _rest_blend(self, meas: Measurement, ref: Reference, spd: float) -> None:
        """Move the rest weight towards 1 while the reference is at rest, else towards 0, at
        ``1 / blend_s``: the command is a continuous blend of the two laws."""
        st = self.state
        at_rest = spd <= REST_SPEED_MPS and math.hypot(ref.ax_mps2, ref.ay_mps2) <= REST_ACCEL_MPS2
        if at_rest and st.rest == 0.0:
            st.psi_rest_rad, st.rest_side, st.rest_trim_rad = meas.psi_rad, 0, 0.0
        step = self.dt_s / self.rest_g.blend_s
        st.rest = min(1.0, st.rest + step) if at_rest else max(0.0, st.rest - step)

    def rest_heading(self, meas: Measurement, ref: Reference, u: float, vp: float) -> tuple[float, float]:
        """``(bearing [rad], lateral error [m])``: the bow points at an anchor one rope upstream
        of the point held (the weathervane direction turned by the lateral integral, or the
        reference's fixed heading), seen from the pivot point a lead ahead.

        The lateral error ``c`` obeys ``m22 c_ddot = -T (c + lead c_dot)/R - T trim`` for a
        holding thrust ``T`` (the rope a spring of ``T/R``): the lead ``2/w_lat``,
        ``w_lat = sqrt(T/(R m22))``, makes it critically damped at the thrust in force, the
        integral at ``w_lat/4`` is slower (both within the rule's ``1/w_p .. 8/w_p``)."""
        st, rg, xp = self.state, self.rest_g, self.model.x_p_m
        w_lat = math.sqrt(max(st.hold_N, rg.thrust_floor_N) / (rg.rope_m * self.model.m22))
        lead = min(max(2.0 / w_lat, rg.lead_s), 8.0 * rg.lead_s)
        k_lat = min(0.25 * w_lat, rg.lateral_rate)
        fixed = ref.psi_rad == ref.psi_rad
        if fixed:
            up = ref.psi_rad
        else:
            ux, uy = self.vane.upstream(st.psi_rest_rad)
            up = math.atan2(uy, ux) + st.rest_trim_rad
        ux, uy = math.cos(up), math.sin(up)
        c, s = math.cos(meas.psi_rad), math.sin(meas.psi_rad)
        qx = meas.x_m + xp * c + lead * (u * c - vp * s)
        qy = meas.y_m + xp * s + lead * (u * s + vp * c)
        lateral = -uy * (qx - ref.x_m) + ux * (qy - ref.y_m)      # > 0: right of the rope
        bearing = math.atan2(ref.y_m + rg.rope_m * uy - qy, ref.x_m + rg.rope_m * ux - qx)
        if fixed:
            # a fixed heading is kept within FIXED_TOL_RAD: the point is held where the flow
            # comes from within that of the heading, else the boat drifts across its bow
            off = wrap_pi(bearing - up)
            bearing = up + max(-FIXED_TOL_RAD, min(FIXED_TOL_RAD, off))
        if not fixed and abs(lateral) <= 0.25 * rg.rope_m and abs(wrap_pi(bearing - meas.psi_rad)) <= 0.35:
            # conditional integration: only near the rope line, the turn into the flow done
            st.rest_trim_rad -= self.dt_s * st.rest * k_lat * lateral / rg.rope_m
        return bearing, lateral

    def _rest_moment(self, meas: Measurement, ref: Reference, u: float, vp: float, r: float) -> float:
        """The yaw moment of the heading channel: ``r_d = (w_h/2) e_psi`` capped at ``r_lim``,
        ``r_dot = 2 w_h (r_d - r)`` through the nominal yaw model (before the observer's
        cancellation, which the caller applies to the blend)."""
        st, rg, m = self.state, self.rest_g, self.model
        bearing, _ = self.rest_heading(meas, ref, u, vp)
        err = wrap_pi(bearing - meas.psi_rad)
        if abs(err) <= 0.5 * math.pi:
            st.rest_side = 0
        else:                          # a large turn keeps its side through dead astern
            if st.rest_side == 0:
                st.rest_side = 1 if err >= 0.0 else -1
            err = st.rest_side * 0.5 * math.pi
        w = rg.omega_h
        r_d = max(-rg.r_lim, min(rg.r_lim, 0.5 * w * err))
        return m.m33p * 2.0 * w * (r_d - r) - m.yaw_rhs(u, vp, r)


def build_asmc_extended(params: ExtendedParams, model: NominalModel, box: ForceBox, dt_s: float) -> AsmcExtended:
    """The registry's factory: the law at the pivot point of ``model`` (the full nominal
    model), the allocator of ``params.thrusters`` (option b, two or more thrusters)."""
    specs = tuple(params.thrusters or ())
    allocator = None
    if params.realisable and len(specs) >= 2:
        from autopilot.allocation import TwinThrusterAllocator

        allocator = TwinThrusterAllocator(specs)
    lag = max((sp.time_constant_s for sp in specs), default=0.0)
    sat = Saturation(box, allocator)
    if not math.isfinite(params.top_speed_mps):
        q, k = params.surge_drag_extra
        u_top = top_speed_mps(sat.limits()[0], model.d11, model.d11_quad + q * model.d11, k * model.d11)
        params = dataclasses.replace(params, top_speed_mps=u_top) if math.isfinite(u_top) else params
    return AsmcExtended(params, PivotModel(model, pivot=params.pivot), sat, dt_s, thruster_lag_s=lag)


def extended_defaults(inputs) -> ExtendedParams:
    """The registry's design rule (``registry.DesignInputs``): the thrusters and the
    ``[unmodeled]`` surge terms of the autopilot's view, the largest reference speed."""
    view = inputs.vessel
    design = getattr(view, "design", None)
    unmod = design.unmodeled_u if design is not None else (0.0, 0.0, 0.0)
    u_ref = inputs.reference_speed_mps() if inputs.reference_speed_mps is not None else 1.0
    nav_hz = getattr(view, "nav_rate_hz", None)
    dt = inputs.dt_s if inputs.dt_s is not None else 0.0
    nav = max(1.0 / nav_hz, dt) if nav_hz else NAV_PERIOD_S
    return ExtendedParams(reference_speed_mps=float(u_ref), surge_drag_extra=(float(unmod[1]), float(unmod[2])),
                          nav_period_s=nav, thrusters=tuple(getattr(view, "thrusters", ()) or ()),
                          yaw_rate_max_radps=float(getattr(view, "r_max_radps", math.inf)))


def retune_extended(old: AsmcExtended, new: AsmcExtended) -> None:
    """A live change keeps the law's states and the observer's estimate."""
    new.state = old.state
    new.observer.xh, new.observer.wh = old.observer.xh, old.observer.wh


def make_asmc_extended(vessel, dt_s: float, reference_speed_mps: float | None = None,
                       options: dict[str, bool] | None = None, box: ForceBox | None = None,
                       nav_period_s: float = NAV_PERIOD_S) -> AsmcExtended:
    """``asmc_extended`` of a ``core.vessel.VesselModel`` (experiments, tests): ``options``
    any of ``EXTENDED_OPTIONS`` -> bool (default all on); ``nav_period_s`` the period of
    the navigation solution the controller is fed."""
    defaults = {f.name: f.default for f in dataclasses.fields(ExtendedParams)}
    opts = {f: defaults[f] for f in EXTENDED_OPTIONS}      # the defaults (g is off)
    for k, v in (options or {}).items():
        if k not in opts:
            raise ValueError(f"asmc_extended: unknown option {k!r} (known: {', '.join(EXTENDED_OPTIONS)})")
        opts[k] = bool(v)
    params = ExtendedParams(reference_speed_mps=float(reference_speed_mps if reference_speed_mps is not None else 1.0),
                            surge_drag_extra=(vessel.quadratic[0], vessel.cubic[0]),
                            nav_period_s=max(float(nav_period_s), float(dt_s)), thrusters=vessel.thrusters,
                            yaw_rate_max_radps=vessel.r_max_radps, **opts)
    return build_asmc_extended(params, vessel.nominal_model(), box if box is not None else vessel.force_box(), dt_s)
