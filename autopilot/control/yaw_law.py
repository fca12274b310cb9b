"""The yaw motion control law: second-order sway surface (22) and control (33).

``s2 = v_e_dot + gamma2 v_e`` (22) with ``v_e_dot = v_dot - alpha_v_dot`` and
``alpha_v_dot = chi - r alpha_u`` (eq 23, 24). The commanded yaw moment (33) is

    tau_cr = (h2 - s2 theta2_hat Theta^T Theta / 2 - d_r_hat tanh(s2/eps2) - rho2 s2 + ks2 zeta_r) / g
             - m33 f_r
    h2     = m33 (beta_r_dot - r beta_u_dot - gamma2 (v_dot - alpha_v_dot))

``g`` is the coefficient of ``tau_r / m33`` in ``s2_dot`` (errata row 9):

- ``variant="paper"``: ``g = alpha_u`` as eq (27)-(33) print it;
- ``variant="corrected"``: ``g = alpha_u - (m11/m22) u``, the true coefficient once the
  ``r_dot`` hidden in ``v_ddot`` is taken out of ``Delta f_m``.

Either way ``g`` vanishes somewhere (Remark 3): ``guard_coefficient`` keeps its magnitude
at least ``g_min`` with its sign (a zero coefficient counts as positive).
"""

from __future__ import annotations

import math


def sway_surface(v_dot_mps2: float, alpha_v_dot_mps2: float, v_e_mps: float, gamma2: float) -> float:
    """Eq (22)."""
    return (v_dot_mps2 - alpha_v_dot_mps2) + gamma2 * v_e_mps


def yaw_coefficient(variant: str, alpha_u_mps: float, u_mps: float, m11: float, m22: float) -> float:
    """The coefficient of ``tau_r/m33`` in ``s2_dot`` for the chosen variant (errata row 9)."""
    if variant == "paper":
        return alpha_u_mps
    return alpha_u_mps - (m11 / m22) * u_mps


def guard_coefficient(g: float, g_min: float) -> float:
    """``sign(g) max(|g|, g_min)``, with ``sign(0) = +1``: the documented guard of Remark 3."""
    if g >= 0.0:
        return g if g > g_min else g_min
    return g if g < -g_min else -g_min


def yaw_h2(v_dot_mps2: float, alpha_v_dot_mps2: float, r_radps: float, beta_u_dot: float, beta_r_dot: float,
           m33: float, gamma2: float) -> float:
    """The model part of (33): ``h2 = m33 (beta_r_dot - r beta_u_dot - gamma2 (v_dot - alpha_v_dot))``."""
    return m33 * (beta_r_dot - r_radps * beta_u_dot - gamma2 * (v_dot_mps2 - alpha_v_dot_mps2))


def yaw_command(
    s2: float,
    v_dot_mps2: float,
    alpha_v_dot_mps2: float,
    r_radps: float,
    beta_u_dot: float,
    beta_r_dot: float,
    f_r: float,
    phi_sq: float,
    theta2_hat: float,
    dr_hat_Nm: float,
    zeta_r: float,
    g: float,
    m33: float,
    gamma2: float,
    eps2: float,
    rho2: float,
    ks2: float,
) -> tuple[float, float]:
    """Eq (33) with the guarded coefficient ``g``. Returns ``(tau_cr_Nm, nn_term)``."""
    nn = 0.5 * s2 * theta2_hat * phi_sq
    h2 = yaw_h2(v_dot_mps2, alpha_v_dot_mps2, r_radps, beta_u_dot, beta_r_dot, m33, gamma2)
    inner = h2 - nn - dr_hat_Nm * math.tanh(s2 / eps2) - rho2 * s2 + ks2 * zeta_r
    return inner / g - m33 * f_r, nn
