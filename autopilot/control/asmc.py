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
from dataclasses import dataclass, field, fields

from .adaptive import disturbance_bound_rate, mlp_weight_rate, project
from .auxiliary import auxiliary_step
from core.interface import ControlOutput, ForceBox, Measurement, NominalModel, Reference
from .rbf import GaussianGrid
from .shunting import shunting_rate, shunting_step
from .surge_law import surge_command, surge_surface
from .virtual_law import tracking_errors
from .yaw_law import guard_coefficient, sway_surface, yaw_coefficient, yaw_command

VARIANTS = ("paper", "corrected")
V_DOT_SOURCES = ("measured", "model")
DEAD_ZONE_RULES = ("leak", "paper")


@dataclass(frozen=True, slots=True)
class AsmcParams:
    """Controller parameters. Table 2 of the paper unless the comment names an errata row."""

    # virtual laws (9)
    lam: float = 4.5
    big_m: float = 2.0
    # surfaces (12), (22)
    gamma1: float = 0.1
    gamma2: float = 0.1
    # reaching laws (16), (28)
    eps1: float = 1.0
    eps2: float = 0.05
    rho1: float = 0.1
    rho2: float = 0.1
    # disturbance-bound laws (17), (29)
    Gamma1: float = 2.8
    kappa1: float = 0.06
    du0: float = 0.1
    Gamma2: float = 2.0
    kappa2: float = 0.005
    dr0: float = 0.1
    # MLP laws (19), (31); errata row 4: Table 2's zeta_1, zeta_2 are these gains
    varsigma1: float = 10.0
    phi1: float = 0.8
    varsigma2: float = 5.0
    phi2: float = 0.5
    # auxiliary systems (20), (32)
    K_zeta_u: float = 4.0
    sigma_u: float = 0.1
    ks1: float = 1.0
    K_zeta_r: float = 4.0
    sigma_r: float = 0.1
    ks2: float = 1.0
    # shunting models (13), (25); errata row 6: B and D are not given, B = D as the proof needs
    A_u: float = 1.0
    B_u: float = 10.0
    D_u: float = 10.0
    A_r: float = 1.0
    B_r: float = 10.0
    D_r: float = 10.0
    # errata row 7: RBF centres and widths
    rbf: GaussianGrid = field(default_factory=GaussianGrid)
    # errata row 9: which coefficient of tau_r in s2_dot, and the guard on it
    variant: str = "paper"
    g_min_mps: float = 0.5
    # errata row 3: what the auxiliary state does inside its dead zone
    dead_zone_rule: str = "leak"
    # errata row 8: where v_dot comes from
    v_dot_source: str = "measured"
    # upper bound of the adaptive estimates' projection (never reached in shipped scenarios)
    estimate_max: float = 1.0e6

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"asmc: variant must be one of {VARIANTS}, got {self.variant!r}")
        if self.v_dot_source not in V_DOT_SOURCES:
            raise ValueError(f"asmc: v_dot_source must be one of {V_DOT_SOURCES}, got {self.v_dot_source!r}")
        if self.dead_zone_rule not in DEAD_ZONE_RULES:
            raise ValueError(f"asmc: dead_zone_rule must be one of {DEAD_ZONE_RULES}, got {self.dead_zone_rule!r}")
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, float) and not math.isfinite(val):
                raise ValueError(f"asmc: {f.name} must be finite")
        for name in ("lam", "big_m", "gamma1", "gamma2", "eps1", "eps2", "g_min_mps", "estimate_max"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"asmc: {name} must be > 0, got {getattr(self, name)}")
        for name in ("rho1", "rho2", "Gamma1", "Gamma2", "kappa1", "kappa2", "varsigma1", "varsigma2",
                     "phi1", "phi2", "K_zeta_u", "K_zeta_r", "sigma_u", "sigma_r", "ks1", "ks2",
                     "A_u", "B_u", "D_u", "A_r", "B_r", "D_r", "du0", "dr0"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"asmc: {name} must be >= 0, got {getattr(self, name)}")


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
        self.reset()

    def reset(self) -> None:
        self.state = AsmcState(du_hat_N=self.params.du0, dr_hat_Nm=self.params.dr0)

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        p = self.params
        m = self.model
        st = self.state
        h = self.dt_s
        u, v, r = meas.u_mps, meas.v_mps, meas.r_radps

        vl, u_e, v_e, alpha_v_dot = tracking_errors(meas, ref, p.lam, p.big_m)
        alpha_u = vl.alpha_u_mps

        beta_u_dot = shunting_rate(st.beta_u, alpha_u, p.A_u, p.B_u, p.D_u)
        beta_r_dot = shunting_rate(st.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r)
        phi_sq = p.rbf.sq_norm(u, v, r)

        s1 = surge_surface(u_e, st.int_u_e_m, p.gamma1)
        tau_cu, nn_u = surge_command(s1, u_e, beta_u_dot, m.f_u(u, v, r), phi_sq, st.theta1_hat,
                                     st.du_hat_N, st.zeta_u, m.m11, p.gamma1, p.eps1, p.rho1, p.ks1)

        v_dot = meas.v_dot_mps2 if p.v_dot_source == "measured" else m.f_v(u, v, r)
        s2 = sway_surface(v_dot, alpha_v_dot, v_e, p.gamma2)
        g = guard_coefficient(yaw_coefficient(p.variant, alpha_u, u, m.m11, m.m22), p.g_min_mps)
        tau_cr, nn_r = yaw_command(s2, v_dot, alpha_v_dot, r, beta_u_dot, beta_r_dot, m.f_r(u, v, r),
                                   phi_sq, st.theta2_hat, st.dr_hat_Nm, st.zeta_r, g,
                                   m.m33, p.gamma2, p.eps2, p.rho2, p.ks2)

        tau_cu, tau_cr, tau_u, tau_r = self.box.command(tau_cu, tau_cr)
        out = ControlOutput(
            tau_cu, tau_cr, tau_u, tau_r,
            vl.x_e_m, vl.y_e_m, u_e, v_e, s1, s2, alpha_u, vl.alpha_v_mps,
            st.du_hat_N, st.dr_hat_Nm, st.theta1_hat, st.theta2_hat, nn_u, nn_r,
            st.zeta_u, st.zeta_r, st.beta_u, st.beta_r,
        )

        # integrate the internal states over the period
        dtu = tau_u - tau_cu
        dtr = tau_r - tau_cr
        cap = p.estimate_max
        st.int_u_e_m += h * u_e
        st.beta_u = shunting_step(st.beta_u, alpha_u, p.A_u, p.B_u, p.D_u, h)
        st.beta_r = shunting_step(st.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r, h)
        st.du_hat_N = project(st.du_hat_N + h * disturbance_bound_rate(st.du_hat_N, s1, p.eps1, p.Gamma1, p.kappa1, p.du0), cap)
        st.dr_hat_Nm = project(st.dr_hat_Nm + h * disturbance_bound_rate(st.dr_hat_Nm, s2, p.eps2, p.Gamma2, p.kappa2, p.dr0), cap)
        st.theta1_hat = project(st.theta1_hat + h * mlp_weight_rate(st.theta1_hat, s1, phi_sq, p.varsigma1, p.phi1), cap)
        st.theta2_hat = project(st.theta2_hat + h * mlp_weight_rate(st.theta2_hat, s2, phi_sq, p.varsigma2, p.phi2), cap)
        st.zeta_u = auxiliary_step(st.zeta_u, s1, dtu, p.K_zeta_u, p.sigma_u, h, p.dead_zone_rule)
        st.zeta_r = auxiliary_step(st.zeta_r, s2, dtr, p.K_zeta_r, p.sigma_r, h, p.dead_zone_rule)
        if not math.isfinite(st.int_u_e_m):
            st.int_u_e_m = 0.0  # only absurd measurements get here; restart rather than poison
        return out
