"""The adaptive sliding-mode trajectory-tracking controller of Qiu et al. 2019 (Section 3).

Composition, per control period ``dt_s``:

1. virtual laws (9) and ``chi`` (24)                          -> ``virtual_law``
2. shunting models (13), (25) stand in for ``alpha_u_dot``, ``chi_dot`` -> ``shunting``
3. ``Theta^T Theta`` of the RBF network (5)                   -> ``rbf``
4. surge surface (12) and law (21)                             -> ``surge_law``
5. sway surface (22) and yaw law (33), paper or corrected      -> ``yaw_law``
6. saturation (2)                                              -> ``interface.ForceBox``
7. adaptive laws (17), (19), (29), (31)                        -> ``adaptive``
8. auxiliary systems (20), (32)                                -> ``auxiliary``

Internal states (``AsmcState``) are integrated once per period with the inputs of that
period held: explicit Euler for the integral of ``u_e`` and the adaptive estimates; the
exact step of the (linear-in-state) shunting models; the exact frozen-coefficient step of
``auxiliary`` for ``zeta_u, zeta_r``. All values of Table 2 are
the defaults of ``AsmcParams``; the parameters the paper does not give are named there
with the errata row they resolve (docs/controller.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .adaptive import disturbance_bound_rate, mlp_weight_rate, project
from .auxiliary import auxiliary_step
from core.interface import ControlOutput, ForceBox, Measurement, NominalModel, Reference
from .rbf import GaussianGrid
from .sliding_params import SlidingParams
from core.fields import Param, spec
from core.native import python_class
from .shunting import shunting_rate, shunting_step
from .surge_law import surge_command, surge_surface
from .virtual_law import tracking_errors
from .yaw_law import guard_coefficient, sway_surface, yaw_coefficient, yaw_command

#: wire order of the MAVLink enums (ASMC_DZ_RULE, ASMC_VDOT_SRC): append only
VARIANTS = ("paper", "corrected")
V_DOT_SOURCES = ("measured", "model")
DEAD_ZONE_RULES = ("leak", "paper")


@python_class
@dataclass(frozen=True, slots=True)
class AsmcParams(SlidingParams):
    """Controller parameters. Table 2 of the paper unless the doc names an errata row; the
    gains shared with the baseline are ``SlidingParams``'."""

    # disturbance-bound laws (17), (29)
    Gamma1: float = spec(2.8, "N/m", "Adaptation gain Gamma1 (capital) of the surge disturbance bound "
                         "du_hat (17); 0 freezes it", ge=0.0, param=Param("BGAMMA1", 0.0, 1.0e5))
    kappa1: float = spec(0.06, "m/(N s)", "Leak kappa1 of the du_hat law (17), towards ASMC_DU0; >= 0",
                         ge=0.0, param=Param("KAPPA1", 0.0, 100.0))
    du0: float = spec(0.1, "N", "Prior du0 of the surge disturbance bound: initial du_hat and leak "
                      "target (17); >= 0", ge=0.0, param=Param("DU0", 0.0, 1.0e5))
    Gamma2: float = spec(2.0, "kg m^2/s^2", "Adaptation gain Gamma2 (capital) of the yaw disturbance "
                         "bound dr_hat (29); 0 freezes it", ge=0.0, param=Param("BGAMMA2", 0.0, 1.0e5))
    kappa2: float = spec(0.005, "s/(kg m^2)", "Leak kappa2 of the dr_hat law (29), towards ASMC_DR0; >= 0",
                         ge=0.0, param=Param("KAPPA2", 0.0, 100.0))
    dr0: float = spec(0.1, "kg m^3/s^3", "Prior dr0 of the yaw disturbance bound: initial dr_hat and "
                      "leak target (29); >= 0", ge=0.0, param=Param("DR0", 0.0, 1.0e5))
    # MLP laws (19), (31); errata row 4: Table 2's zeta_1, zeta_2 are these gains
    varsigma1: float = spec(10.0, "kg/m^2", "MLP adaptation gain varsigma1 of theta1_hat (19); Table 2's "
                            "zeta_1 (errata row 4); >= 0", ge=0.0, param=Param("VARSIGMA1", 0.0, 1.0e6))
    phi1: float = spec(0.8, "m^2/(kg s)", "Leak phi1 of the theta1_hat law (19); >= 0",
                       ge=0.0, param=Param("PHI1", 0.0, 1.0e3))
    varsigma2: float = spec(5.0, "kg s^2", "MLP adaptation gain varsigma2 of theta2_hat (31); Table 2's "
                            "zeta_2 (errata row 4); >= 0", ge=0.0, param=Param("VARSIGMA2", 0.0, 1.0e6))
    phi2: float = spec(0.5, "1/(kg s^3)", "Leak phi2 of the theta2_hat law (31); >= 0",
                       ge=0.0, param=Param("PHI2", 0.0, 1.0e3))
    # auxiliary systems (20), (32)
    K_zeta_u: float = spec(4.0, "1/s", "Decay rate K of the surge auxiliary system zeta_u (20); >= 0",
                           ge=0.0, param=Param("KZETA_U", 0.0, 1.0e3))
    sigma_u: float = spec(0.1, "N", "Dead zone sigma of zeta_u (20); >= 0",
                          ge=0.0, param=Param("SIGMA_U", 0.0, 1.0e5))
    ks1: float = spec(1.0, "", "Gain k_s1 of zeta_u in the surge law (21); >= 0",
                      ge=0.0, param=Param("KS1", 0.0, 1.0e3))
    K_zeta_r: float = spec(4.0, "1/s", "Decay rate K of the yaw auxiliary system zeta_r (32); >= 0",
                           ge=0.0, param=Param("KZETA_R", 0.0, 1.0e3))
    sigma_r: float = spec(0.1, "kg m^3/s^3", "Dead zone sigma of zeta_r (32); >= 0",
                          ge=0.0, param=Param("SIGMA_R", 0.0, 1.0e5))
    ks2: float = spec(1.0, "", "Gain k_s2 of zeta_r in the yaw law (33); >= 0",
                      ge=0.0, param=Param("KS2", 0.0, 1.0e3))
    # errata row 7: RBF centres and widths
    rbf: GaussianGrid = spec(factory=GaussianGrid, doc="RBF network of eq (5) (errata row 7)")
    # errata row 9: which coefficient of tau_r in s2_dot
    variant: str = spec("paper", "", "Coefficient of tau_r in s2_dot: as printed or corrected (errata row 9)",
                        choices=VARIANTS,
                        not_param="selected by CTRL_TYPE (asmc: paper, asmc_corrected: corrected)")
    # errata row 3: what the auxiliary state does inside its dead zone
    dead_zone_rule: str = spec("leak", "", "Auxiliary state inside its dead zone (errata row 3)",
                               choices=DEAD_ZONE_RULES, param=Param("DZ_RULE", 0, 1))
    # errata row 8: where v_dot comes from
    v_dot_source: str = spec("measured", "", "Sway acceleration v_dot in s2 (errata row 8; IMU or nominal f_v)",
                             choices=V_DOT_SOURCES, param=Param("VDOT_SRC", 0, 1))
    # upper bound of the adaptive estimates' projection (never reached in shipped scenarios)
    estimate_max: float = spec(1.0e6, "", "Upper bound of the adaptive estimates' projection (never "
                               "reached in shipped scenarios)", gt=0.0, param=Param("EST_MAX", 1.0, 1.0e9))


# a class attribute, not a field, so set after the class: in a compiled module, mypyc records
# every class-body attribute in the class's annotations, and dataclass would make it a field
AsmcParams.OWNER = "asmc"


@python_class
@dataclass(slots=True)
class AsmcState:
    """Every internal state of the controller, explicit."""

    int_u_e_m: float = 0.0
    beta_u: float = 0.0
    beta_r: float = 0.0
    du_hat_N: float = 0.0
    dr_hat_Nm: float = 0.0
    theta1_hat: float = 0.0
    theta2_hat: float = 0.0
    zeta_u: float = 0.0
    zeta_r: float = 0.0


class AsmcController:
    """Adaptive sliding-mode controller, paper-faithful (``variant="paper"``) or corrected."""

    def __init__(self, params: AsmcParams, model: NominalModel, box: ForceBox, dt_s: float) -> None:
        if not dt_s > 0.0:
            raise ValueError("asmc: dt_s must be > 0")
        self.params = params
        self.model = model
        self.box = box
        self.dt_s = float(dt_s)
        self.name = "asmc" if params.variant == "paper" else "asmc_corrected"
        # Parameters are frozen (a live re-tune builds a new controller), so ``step`` reads
        # them from one tuple formed here rather than ~60 attribute reads a step.
        p, m = params, model
        self._gains = (p.lam, p.big_m, p.A_u, p.B_u, p.D_u, p.A_r, p.B_r, p.D_r, p.gamma1, p.eps1, p.rho1, p.ks1,
                       p.gamma2, p.eps2, p.rho2, p.ks2, p.g_min_mps, p.variant, p.v_dot_source == "measured")
        self._rates = (p.Gamma1, p.kappa1, p.du0, p.Gamma2, p.kappa2, p.dr0, p.varsigma1, p.phi1, p.varsigma2,
                       p.phi2, p.K_zeta_u, p.sigma_u, p.K_zeta_r, p.sigma_r, p.dead_zone_rule, p.estimate_max)
        self._model = (m.m11, m.m22, m.m33, m.f_u, m.f_v, m.f_r)
        self._sq_norm = p.rbf.sq_norm_function()
        self._command = box.command
        self.reset()

    def reset(self) -> None:
        self.state = AsmcState(du_hat_N=self.params.du0, dr_hat_Nm=self.params.dr0)

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        lam, big_m, a_u, b_u, d_u, a_r, b_r, d_r, gamma1, eps1, rho1, ks1, gamma2, eps2, rho2, ks2, g_min, \
            variant, v_dot_measured = self._gains
        m11, m22, m33, f_u, f_v, f_r = self._model
        st = self.state
        h = self.dt_s
        int_u_e, beta_u, beta_r = st.int_u_e_m, st.beta_u, st.beta_r
        du_hat, dr_hat, theta1, theta2, zeta_u, zeta_r = (st.du_hat_N, st.dr_hat_Nm, st.theta1_hat, st.theta2_hat,
                                                          st.zeta_u, st.zeta_r)
        u, v, r = meas.u_mps, meas.v_mps, meas.r_radps

        vl, u_e, v_e, alpha_v_dot = tracking_errors(meas, ref, lam, big_m)
        x_e, y_e, alpha_u, alpha_v, chi = vl

        beta_u_dot = shunting_rate(beta_u, alpha_u, a_u, b_u, d_u)
        beta_r_dot = shunting_rate(beta_r, chi, a_r, b_r, d_r)
        phi_sq = self._sq_norm(u, v, r)

        s1 = surge_surface(u_e, int_u_e, gamma1)
        tau_cu, nn_u = surge_command(s1, u_e, beta_u_dot, f_u(u, v, r), phi_sq, theta1,
                                     du_hat, zeta_u, m11, gamma1, eps1, rho1, ks1)

        v_dot = meas.v_dot_mps2 if v_dot_measured else f_v(u, v, r)
        s2 = sway_surface(v_dot, alpha_v_dot, v_e, gamma2)
        g = guard_coefficient(yaw_coefficient(variant, alpha_u, u, m11, m22), g_min)
        tau_cr, nn_r = yaw_command(s2, v_dot, alpha_v_dot, r, beta_u_dot, beta_r_dot, f_r(u, v, r),
                                   phi_sq, theta2, dr_hat, zeta_r, g, m33, gamma2, eps2, rho2, ks2)

        tau_cu, tau_cr, tau_u, tau_r = self._command(tau_cu, tau_cr)
        out = ControlOutput(
            tau_cu, tau_cr, tau_u, tau_r,
            x_e, y_e, u_e, v_e, s1, s2, alpha_u, alpha_v,
            du_hat, dr_hat, theta1, theta2, nn_u, nn_r,
            zeta_u, zeta_r, beta_u, beta_r,
        )

        # integrate the internal states over the period
        gain1, kappa1, du0, gain2, kappa2, dr0, varsigma1, phi1, varsigma2, phi2, k_zu, sigma_u, k_zr, sigma_r, \
            dz_rule, cap = self._rates
        dtu = tau_u - tau_cu
        dtr = tau_r - tau_cr
        int_u_e += h * u_e
        st.int_u_e_m = int_u_e if math.isfinite(int_u_e) else 0.0  # only absurd measurements restart it
        st.beta_u = shunting_step(beta_u, alpha_u, a_u, b_u, d_u, h)
        st.beta_r = shunting_step(beta_r, chi, a_r, b_r, d_r, h)
        st.du_hat_N = project(du_hat + h * disturbance_bound_rate(du_hat, s1, eps1, gain1, kappa1, du0), cap)
        st.dr_hat_Nm = project(dr_hat + h * disturbance_bound_rate(dr_hat, s2, eps2, gain2, kappa2, dr0), cap)
        st.theta1_hat = project(theta1 + h * mlp_weight_rate(theta1, s1, phi_sq, varsigma1, phi1), cap)
        st.theta2_hat = project(theta2 + h * mlp_weight_rate(theta2, s2, phi_sq, varsigma2, phi2), cap)
        st.zeta_u = auxiliary_step(zeta_u, s1, dtu, k_zu, sigma_u, h, dz_rule)
        st.zeta_r = auxiliary_step(zeta_r, s2, dtr, k_zr, sigma_r, h, dz_rule)
        return out
