"""The RK4 step of ``sitl.integrator`` for 6 states (the hull's), generated from its
template by ``python -m sitl.integrator``: do not edit (a test checks it is current)."""

from __future__ import annotations

from typing import Callable, Optional

Derivative = Callable[[float, list[float]], list[float]]


def step(f: Derivative, t: float, x: list[float], h: float, k1: Optional[list[float]] = None) -> list[float]:
    if k1 is None:
        k1 = f(t, x)
    hh = 0.5 * h
    th = t + hh
    x0, x1, x2, x3, x4, x5 = x
    a0, a1, a2, a3, a4, a5 = k1
    b0, b1, b2, b3, b4, b5 = f(th, [x0 + hh * a0, x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4, x5 + hh * a5])
    c0, c1, c2, c3, c4, c5 = f(th, [x0 + hh * b0, x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4, x5 + hh * b5])
    d0, d1, d2, d3, d4, d5 = f(t + h, [x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4, x5 + h * c5])
    h6 = h / 6.0
    return [x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0), x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1), x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2), x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3), x4 + h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4), x5 + h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)]
