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
from dataclasses import dataclass, fields
from typing import ClassVar

from core.fields import Param, spec

from .sliding_params import SlidingParams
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
class SmcParams(SlidingParams):
    """The baseline's gains: ``SlidingParams`` (Table 2's) and the two switching gains."""

    OWNER: ClassVar[str] = "smc_baseline"

    k_u_N: float = spec(247.0, "N", "Switching gain k_u of sat(s1/eps1): 1.2 x the surge uncertainty bound "
                        "(switching_gains); >= 0", ge=0.0, param=Param("K_U", 0.0, 1.0e6))
    k_r_Nm: float = spec(42.4, "kg m^3/s^3", "Switching gain k_r of sat(s2/eps2), before division by g "
                         "(N m x m/s); >= 0", ge=0.0, param=Param("K_R", 0.0, 1.0e6))

    @classmethod
    def from_asmc(cls, p: SlidingParams, k_u_N: float, k_r_Nm: float) -> "SmcParams":
        """Table 2's shared gains with the given switching gains (``switching_gains``)."""
        shared = {f.name: getattr(p, f.name) for f in fields(SlidingParams)}
        return cls(**shared, k_u_N=k_u_N, k_r_Nm=k_r_Nm)


@dataclass(slots=True)
class SmcState:
    """Every internal state of the baseline, explicit (the integral of ``u_e`` and the
    shunting states)."""

    int_u_e_m: float = 0.0
    beta_u: float = 0.0
    beta_r: float = 0.0


class SmcBaseline:
    name = "smc_baseline"

    def __init__(self, params: SmcParams, model: NominalModel, box: ForceBox, dt_s: float) -> None:
        if not dt_s > 0.0:
            raise ValueError("smc_baseline: dt_s must be > 0")
        self.params, self.model, self.box, self.dt_s = params, model, box, float(dt_s)
        self.reset()

    def reset(self) -> None:
        self.state = SmcState()

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        p, m, h, st = self.params, self.model, self.dt_s, self.state
        u, v, r = meas.u_mps, meas.v_mps, meas.r_radps
        vl, u_e, v_e, alpha_v_dot = tracking_errors(meas, ref, p.lam, p.big_m)
        alpha_u = vl.alpha_u_mps
        beta_u_dot = shunting_rate(st.beta_u, alpha_u, p.A_u, p.B_u, p.D_u)
        beta_r_dot = shunting_rate(st.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r)

        s1 = surge_surface(u_e, st.int_u_e_m, p.gamma1)
        tau_cu = surge_h1(beta_u_dot, u_e, m.f_u(u, v, r), m.m11, p.gamma1) - p.k_u_N * sat(s1 / p.eps1) - p.rho1 * s1
        v_dot = meas.v_dot_mps2
        s2 = sway_surface(v_dot, alpha_v_dot, v_e, p.gamma2)
        g = guard_coefficient(yaw_coefficient("paper", alpha_u, u, m.m11, m.m22), p.g_min_mps)
        h2 = yaw_h2(v_dot, alpha_v_dot, r, beta_u_dot, beta_r_dot, m.m33, p.gamma2)
        tau_cr = (h2 - p.k_r_Nm * sat(s2 / p.eps2) - p.rho2 * s2) / g - m.m33 * m.f_r(u, v, r)
        tau_cu, tau_cr, tau_u, tau_r = self.box.command(tau_cu, tau_cr)
        out = ControlOutput(tau_cu, tau_cr, tau_u, tau_r, vl.x_e_m, vl.y_e_m, u_e, v_e, s1, s2,
                            alpha_u, vl.alpha_v_mps, beta_u=st.beta_u, beta_r=st.beta_r)
        st.int_u_e_m += h * u_e
        st.beta_u = shunting_step(st.beta_u, alpha_u, p.A_u, p.B_u, p.D_u, h)
        st.beta_r = shunting_step(st.beta_r, vl.chi_mps2, p.A_r, p.B_r, p.D_r, h)
        if not math.isfinite(st.int_u_e_m):
            st.int_u_e_m = 0.0
        return out
