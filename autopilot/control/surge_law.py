"""The surge motion control law: surface (12) and control (21) with the NN term of (18).

``s1 = u_e + gamma1 int(u_e)`` (12); the commanded surge force (21) is

    tau_cu = -s1 theta1_hat Theta^T Theta / 2 + h1 - d_u_hat tanh(s1/eps1) - rho1 s1 + ks1 zeta_u
    h1     = m11 beta_u_dot - gamma1 m11 u_e - m11 f_u

``beta_u_dot`` (shunting model, eq 13) stands in for ``alpha_u_dot``.
"""

from __future__ import annotations

import math


def surge_surface(u_e_mps: float, int_u_e_m: float, gamma1: float) -> float:
    """Eq (12)."""
    return u_e_mps + gamma1 * int_u_e_m


def surge_h1(beta_u_dot: float, u_e_mps: float, f_u: float, m11: float, gamma1: float) -> float:
    """The model part of (21): ``h1 = m11 beta_u_dot - gamma1 m11 u_e - m11 f_u`` [N]."""
    return m11 * beta_u_dot - gamma1 * m11 * u_e_mps - m11 * f_u


def surge_command(
    s1: float,
    u_e_mps: float,
    beta_u_dot: float,
    f_u: float,
    phi_sq: float,
    theta1_hat: float,
    du_hat_N: float,
    zeta_u: float,
    m11: float,
    gamma1: float,
    eps1: float,
    rho1: float,
    ks1: float,
) -> tuple[float, float]:
    """Eq (21). Returns ``(tau_cu_N, nn_term_N)``, the NN term being ``s1 theta1 Theta^T Theta / 2``."""
    nn = 0.5 * s1 * theta1_hat * phi_sq
    h1 = surge_h1(beta_u_dot, u_e_mps, f_u, m11, gamma1)
    tau = -nn + h1 - du_hat_N * math.tanh(s1 / eps1) - rho1 * s1 + ks1 * zeta_u
    return tau, nn
