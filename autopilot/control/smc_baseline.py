"""Sliding-mode baseline of Table 3, a *reconstruction* (errata row 12).

The paper compares against "(Zhu et al., 2012)", ref. [28], whose law is not reproduced
in the paper nor publicly available in English. This baseline keeps the structure of the
proposed scheme and removes what the paper adds to it:

- same virtual laws (9), shunting derivatives (13), (25), surfaces (12), (22) and the same
  nominal-model terms as (21), (33), with the same coefficient guard on ``alpha_u``;
- switching with a boundary-layer saturation ``sat(s/eps)`` instead of ``tanh`` and a fixed
  switching gain instead of the adaptive bound (17), (29);
- no RBF/MLP term, no adaptation, no auxiliary anti-saturation system.

Gain rule (``SmcParams.from_asmc`` and ``switching_gains``): ``lambda, M, gamma1, gamma2,
rho1, rho2`` and the boundary-layer widths ``eps1, eps2`` are Table 2's; each switching gain
is ``margin = 1.2`` times the bound of the uncertainty *as it enters its sliding surface*:

- surge, from (15): ``k_u = margin (sup|d_u| + sup_{|u| <= U} |Delta f_u(u)|)``;
- yaw, from (27): the yaw moment and its disturbance enter ``s2_dot`` multiplied by
  ``alpha_u``, so ``k_r = margin U (sup|d_r| + sup_{|r| <= R} |Delta f_r(r)|)``;

with ``U = |v_ref| + lambda`` the bound on ``|alpha_u|`` that eq (9) guarantees and ``R`` a
yaw-rate bound. A robust sliding-mode design assumes these bounds known; the adaptive
scheme does not, which is its point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .asmc import AsmcParams
from core.interface import ControlOutput, ForceBox, Measurement, NominalModel, Reference
from .shunting import shunting_rate, shunting_step
from .virtual_law import tracking_errors
from .surge_law import surge_h1, surge_surface
from .yaw_law import guard_coefficient, sway_surface, yaw_coefficient, yaw_h2


def switching_gains(
    dist_bound_u_N: float,
    dist_bound_r_Nm: float,
    unmodeled_u: tuple[float, float, float],
    unmodeled_r: tuple[float, float, float],
    speed_bound_mps: float,
    yaw_rate_bound_radps: float = 0.5,
    margin: float = 1.2,
) -> tuple[float, float]:
    """The documented gain rule above. ``unmodeled_*`` are ``(d_ii, quadratic, cubic)`` of eq
    (51): ``|Delta f_i(x)| <= d_ii (q x^2 + c |x|^3)``. Returns ``(k_u_N, k_r_Nm)``."""
    def bound(coeffs: tuple[float, float, float], x: float) -> float:
        d, q, c = coeffs
        return abs(d) * (abs(q) * x * x + abs(c) * x * x * x)

    k_u = margin * (dist_bound_u_N + bound(unmodeled_u, speed_bound_mps))
    k_r = margin * speed_bound_mps * (dist_bound_r_Nm + bound(unmodeled_r, yaw_rate_bound_radps))
    return k_u, k_r


def sat(x: float) -> float:
    """The boundary-layer saturation ``sat(x) = clamp(x, -1, 1)``."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


@dataclass(frozen=True, slots=True)
class SmcParams:
    lam: float = 4.5
    big_m: float = 2.0
    gamma1: float = 0.1
    gamma2: float = 0.1
    eps1: float = 1.0
    eps2: float = 0.05
    rho1: float = 0.1
    rho2: float = 0.1
    k_u_N: float = 247.0   # switching_gains() for the paper scenario
    k_r_Nm: float = 42.4
    A_u: float = 1.0
    B_u: float = 10.0
    D_u: float = 10.0
    A_r: float = 1.0
    B_r: float = 10.0
    D_r: float = 10.0
    g_min_mps: float = 0.5

    def __post_init__(self) -> None:
        for name in ("lam", "big_m", "gamma1", "gamma2", "eps1", "eps2", "g_min_mps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"smc_baseline: {name} must be > 0")
        for name in ("rho1", "rho2", "k_u_N", "k_r_Nm", "A_u", "B_u", "D_u", "A_r", "B_r", "D_r"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"smc_baseline: {name} must be >= 0")

    @classmethod
    def from_asmc(cls, p: AsmcParams, k_u_N: float, k_r_Nm: float) -> "SmcParams":
        """Table 2's shared gains with the given switching gains (``switching_gains``)."""
        return cls(p.lam, p.big_m, p.gamma1, p.gamma2, p.eps1, p.eps2, p.rho1, p.rho2,
                   k_u_N, k_r_Nm, p.A_u, p.B_u, p.D_u, p.A_r, p.B_r, p.D_r, p.g_min_mps)


class SmcBaseline:
    name = "smc_baseline"

    def __init__(self, params: SmcParams, model: NominalModel, box: ForceBox, dt_s: float) -> None:
        if not dt_s > 0.0:
            raise ValueError("smc_baseline: dt_s must be > 0")
        self.params, self.model, self.box, self.dt_s = params, model, box, float(dt_s)
        self.reset()

    def reset(self) -> None:
        self.int_u_e_m = 0.0
        self.beta_u = 0.0
        self.beta_r = 0.0

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        p, m, h = self.params, self.model, self.dt_s
        u, v, r = meas.u_mps, meas.v_mps, meas.r_radps
        vl, u_e, v_e, alpha_v_dot = tracking_errors(meas, ref, p.lam, p.big_m)
        alpha_u = vl.alpha_u_mps
        beta_u_dot = shunting_rate(self.beta_u, alpha_u, p.A_u, p.B_u, p.D_u)
        beta_r_dot = shunting_rate(self.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r)

        s1 = surge_surface(u_e, self.int_u_e_m, p.gamma1)
        tau_cu = surge_h1(beta_u_dot, u_e, m.f_u(u, v, r), m.m11, p.gamma1) - p.k_u_N * sat(s1 / p.eps1) - p.rho1 * s1
        v_dot = meas.v_dot_mps2
        s2 = sway_surface(v_dot, alpha_v_dot, v_e, p.gamma2)
        g = guard_coefficient(yaw_coefficient("paper", alpha_u, u, m.m11, m.m22), p.g_min_mps)
        h2 = yaw_h2(v_dot, alpha_v_dot, r, beta_u_dot, beta_r_dot, m.m33, p.gamma2)
        tau_cr = (h2 - p.k_r_Nm * sat(s2 / p.eps2) - p.rho2 * s2) / g - m.m33 * m.f_r(u, v, r)
        tau_cu, tau_cr, tau_u, tau_r = self.box.command(tau_cu, tau_cr)
        out = ControlOutput(tau_cu, tau_cr, tau_u, tau_r, vl.x_e_m, vl.y_e_m, u_e, v_e, s1, s2,
                            alpha_u, vl.alpha_v_mps, beta_u=self.beta_u, beta_r=self.beta_r)
        self.int_u_e_m += h * u_e
        self.beta_u = shunting_step(self.beta_u, alpha_u, p.A_u, p.B_u, p.D_u, h)
        self.beta_r = shunting_step(self.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r, h)
        if not math.isfinite(self.int_u_e_m):
            self.int_u_e_m = 0.0
        return out
