"""Fourth-order Runge-Kutta with the input held over the step (zero-order hold)."""

from __future__ import annotations

from typing import Callable, Sequence

Derivative = Callable[[float, Sequence[float]], Sequence[float]]


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float) -> list[float]:
    """One classical RK4 step of ``x_dot = f(t, x)`` from ``t`` to ``t + h``."""
    k1 = f(t, x)
    x2 = [xi + 0.5 * h * ki for xi, ki in zip(x, k1)]
    k2 = f(t + 0.5 * h, x2)
    x3 = [xi + 0.5 * h * ki for xi, ki in zip(x, k2)]
    k3 = f(t + 0.5 * h, x3)
    x4 = [xi + h * ki for xi, ki in zip(x, k3)]
    k4 = f(t + h, x4)
    h6 = h / 6.0
    return [xi + h6 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]


def rk4_hold(f: Derivative, t: float, x: Sequence[float], period: float, substeps: int = 1) -> list[float]:
    """Advance over one control ``period`` in ``substeps`` RK4 steps, the input held."""
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    h = period / substeps
    y = list(x)
    for i in range(substeps):
        y = rk4_step(f, t + i * h, y, h)
    return y
