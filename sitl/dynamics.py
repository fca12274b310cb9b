"""3-DOF surface-vessel dynamics: kinematics (3) and kinetics (4) with eq (51).

State ``[x_m, y_m, psi_rad, u_mps, v_mps, r_radps]`` (NED position, heading, body
velocities over ground). Kinetics in the velocity relative to the water
``nu_r = nu - nu_c`` (Fossen 2021, ch. 10; irrotational current, so
``nu_dot = nu_r_dot + [r v_c, -r u_c, 0]``):

    M nu_r_dot = tau + d(t) + Delta f(nu_r) - c(nu_r) - D nu_r - D_q |nu_r| nu_r

with ``c(nu) = [-(m22 v + m23 r) r, m11 u r, (m22 - m11) k(nu) + m23 u r]``, where the yaw
coupling product ``k`` is ``u r`` (eq 4 as printed), ``u v`` (Munk moment) or 0; this
reproduces ``f_u, f_v, f_r`` of eq (4) for the paper's diagonal model. ``Delta f_i =
-q_i d_ii nu_i^2 - k_i d_ii nu_i^3`` is eq (51). The sway-yaw inertia block (``m23, m32``)
is solved exactly.
"""

from __future__ import annotations

import math
from typing import Sequence

from .environment import Calm, Environment
from .integrator import rk4_hold
from core.vessel import VesselModel


class Hull:
    """The plant core: derivative and zero-order-hold RK4 step of one vessel."""

    def __init__(self, vessel: VesselModel, environment: Environment | None = None) -> None:
        self.vessel = vessel
        self.environment = environment if environment is not None else Calm()
        vs = vessel
        self._det = vs.m22 * vs.m33 - vs.m23 * vs.m32
        self._coupling = vs.yaw_coupling
        self._current = getattr(self.environment, "current_ned", None)

    def unmodeled(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """Eq (51) with the vessel's coefficients."""
        vs = self.vessel
        q, k = vs.quadratic, vs.cubic
        return (
            -q[0] * vs.d11 * u * u - k[0] * vs.d11 * u * u * u,
            -q[1] * vs.d22 * v * v - k[1] * vs.d22 * v * v * v,
            -q[2] * vs.d33 * r * r - k[2] * vs.d33 * r * r * r,
        )

    def derivative(self, t_s: float, x: Sequence[float], tau_u_N: float, tau_r_Nm: float,
                   forces=None) -> list[float]:
        """``x_dot``; ``forces`` = ``environment.forces_body(t_s, x)`` when the caller has it."""
        vs = self.vessel
        _, _, psi, u, v, r = x
        c = math.cos(psi)
        s = math.sin(psi)
        du, dv, dr = self.environment.forces_body(t_s, x) if forces is None else forces
        if self._current is not None:
            vc_n, vc_e = self._current(t_s)
            uc = vc_n * c + vc_e * s
            vc = -vc_n * s + vc_e * c
        else:
            uc = vc = 0.0
        ur = u - uc
        vr = v - vc
        fu, fv, fr = self.unmodeled(ur, vr, r)
        cpl = self._coupling
        yaw_c = ur * r if cpl == "ur" else (ur * vr if cpl == "uv" else 0.0)
        rhs_u = ((vs.m22 * vr + vs.m23 * r) * r - vs.d11 * ur - vs.d11_quad * abs(ur) * ur
                 + fu + tau_u_N + du)
        rhs_v = (-vs.m11 * ur * r - vs.d22 * vr - vs.d23 * r - vs.d22_quad * abs(vr) * vr
                 + fv + dv)
        rhs_r = ((vs.m11 - vs.m22) * yaw_c - vs.m23 * ur * r - vs.d33 * r - vs.d32 * vr
                 - vs.d33_quad * abs(r) * r + fr + tau_r_Nm + dr)
        u_dot = rhs_u / vs.m11 + r * vc
        v_dot = (vs.m33 * rhs_v - vs.m23 * rhs_r) / self._det - r * uc
        r_dot = (vs.m22 * rhs_r - vs.m32 * rhs_v) / self._det
        return [u * c - v * s, u * s + v * c, r, u_dot, v_dot, r_dot]

    def step(self, t_s: float, x: Sequence[float], tau_u_N: float, tau_r_Nm: float,
             period_s: float, substeps: int = 1) -> list[float]:
        """Advance one control period with ``(tau_u, tau_r)`` held (RK4, ``substeps``)."""
        nxt = rk4_hold(lambda t, y: self.derivative(t, y, tau_u_N, tau_r_Nm), t_s, x, period_s, substeps)
        self.environment.advance(t_s, period_s)
        return nxt
