"""The neural shunting model of eqs (13), (14), (25) (Yang and Meng, ref. [40]).

``beta_dot = -A beta + (B - beta) f(alpha) - (D + beta) g(alpha)`` with the threshold
functions ``f(a) = max(a, 0)``, ``g(a) = max(-a, 0)``. The controller uses ``beta_dot`` in
place of the derivative of its input (``alpha_u`` for the surge law, ``chi`` for the yaw
law), which avoids differentiating the virtual laws ("explosion of complexity").

Errata row 6: the paper gives only ``A``; the proof needs ``B = D``. Then
``beta_dot = -A beta + B alpha - |alpha| beta`` and the steady state is
``beta = B alpha / (A + |alpha|)``: bounded by ``B`` whatever the input.
"""

from __future__ import annotations

import math


def shunting_rate(beta: float, alpha: float, a: float, b: float, d: float) -> float:
    """Eq (14): the rate of the shunting model's output ``beta`` for input ``alpha``."""
    if alpha >= 0.0:
        return -a * beta + (b - beta) * alpha
    return -a * beta + (d + beta) * alpha  # -(D + beta) g(alpha), g = -alpha


def shunting_steady_state(alpha: float, a: float, b: float, d: float) -> float:
    """The equilibrium of eq (14) for a constant input: ``B a/(A + a)`` or ``D a/(A - a)``."""
    if alpha >= 0.0:
        return b * alpha / (a + alpha)
    return d * alpha / (a - alpha)


def shunting_step(beta: float, alpha: float, a: float, b: float, d: float, dt_s: float) -> float:
    """Advance ``beta`` over ``dt_s`` with ``alpha`` held: eq (14) is linear in ``beta``,
    ``beta_dot = -(A + |alpha|) beta + (B f(alpha) - D g(alpha))``, so the step is exact
    (``beta_ss + (beta - beta_ss) exp(-(A + |alpha|) dt)``) and stable for any input."""
    rate = a + abs(alpha)
    if rate <= 0.0:
        return beta
    ss = (b * alpha if alpha >= 0.0 else d * alpha) / rate
    return ss + (beta - ss) * math.exp(-rate * dt_s)
