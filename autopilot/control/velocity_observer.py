"""Velocity and disturbance observer for the extended controller (option e).

An extended-state observer on the pivot-point model (``extended_model.PivotModel``):

    xh_dot = f(xh) + B tau + w_hat + 2 w_o (y - xh)      xh = (u, v_p, r)
    w_dot  = w_o^2 (y - xh)                               w  = lumped unknown accelerations

``y`` is the measured ``(u, v + x_p r, r)`` (held between navigation samples), ``tau`` the
force pair that was realised. The sway acceleration the second-order surface (22) needs is
then ``v_p_dot = Y(xh)/m22 + w_v``: no second derivative of a measurement, and no direct
path from the yaw moment (the pivot-point sway equation has none). Critically damped per
axis, both poles at ``-w_o``; explicit Euler at the control period (``w_o dt <= 0.2``).
"""

from __future__ import annotations

import math

from .extended_model import PivotModel


class VelocityObserver:
    def __init__(self, model: PivotModel, omega_radps: float, dt_s: float) -> None:
        self.model = model
        self.w_o = float(omega_radps)
        self.dt_s = float(dt_s)
        self.xh: list[float] | None = None
        self.wh = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self.xh = None
        self.wh = [0.0, 0.0, 0.0]

    def accelerations(self, xh: list[float], tau_u: float, tau_r: float) -> tuple[float, float, float]:
        """Model accelerations ``(u_dot, v_p_dot, r_dot)`` plus the disturbance estimates."""
        m = self.model
        u, vp, r = xh
        return ((m.surge_rhs(u, vp, r) + tau_u) / m.m11 + self.wh[0],
                m.sway_rhs(u, vp, r) / m.m22 + self.wh[1],
                (m.yaw_rhs(u, vp, r) + tau_r) / m.m33p + self.wh[2])

    def estimate(self, y: tuple[float, float, float]) -> list[float]:
        """The current estimate (initialised at the first measurement)."""
        if self.xh is None:
            self.xh = list(y)
        return self.xh

    def update(self, y: tuple[float, float, float], tau_u: float, tau_r: float) -> None:
        """Advance one control period with the realised forces held."""
        xh = self.estimate(y)
        acc = self.accelerations(xh, tau_u, tau_r)
        h, w = self.dt_s, self.w_o
        nxt = []
        for i in range(3):
            e = y[i] - xh[i]
            nxt.append(xh[i] + h * (acc[i] + 2.0 * w * e))
            self.wh[i] += h * w * w * e
        if all(math.isfinite(v) for v in nxt + self.wh):
            self.xh = nxt
        else:
            self.reset()
