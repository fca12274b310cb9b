"""Adaptive laws: disturbance bounds with kappa-correction (17), (29) and the MLP
weight-norm estimates (19), (31).

Each returns the *rate* of its estimate; the controller integrates it once per control
period. Estimates are projected into ``[0, upper]`` after integration (``project``): the
laws keep them non-negative in continuous time, and the cap only guards a long run of
absurd inputs from overflowing (it is never reached in the shipped scenarios).
"""

from __future__ import annotations

import math


def disturbance_bound_rate(
    d_hat: float, s: float, eps: float, gain: float, kappa: float, d0: float
) -> float:
    """Eqs (17), (29): ``Gamma (s tanh(s/eps) - kappa (d_hat - d0))``."""
    return gain * (s * math.tanh(s / eps) - kappa * (d_hat - d0))


def mlp_weight_rate(theta_hat: float, s: float, phi_sq: float, gain: float, leak: float) -> float:
    """Eqs (19), (31): ``varsigma (s^2 Theta^T Theta / 2 - phi theta_hat)``."""
    return gain * (0.5 * s * s * phi_sq - leak * theta_hat)


def project(value: float, upper: float) -> float:
    """Keep an estimate in ``[0, upper]``; a non-finite value goes to ``upper``."""
    if value != value or value > upper:
        return upper
    return 0.0 if value < 0.0 else value
