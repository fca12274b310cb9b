"""The extended controller's nominal model: full sway-yaw inertia, written at the pivot point.

With ``M = [[m11, 0, 0], [0, m22, m23], [0, m32, m33]]`` the sway row is
``m22 v_dot + m23 r_dot = Y(nu)``. For the point ``x_p = m23 / m22`` ahead of the origin the
sway velocity is ``v_p = v + x_p r`` and

    m22 v_p_dot = Y(nu)                        (no yaw moment in it)
    m33p r_dot  = N(nu) + tau_r - (m32/m22) Y(nu),   m33p = m33 - m23 m32 / m22
    m11 u_dot   = m22 v_p r - d11 u - d11q |u| u + tau_u

which is the structure of eq (4): the paper's design applies at the pivot point with
``m33p`` (docs/controller_extended.md, option a). ``pivot=False`` gives ``x_p = 0``,
``m33p = m33`` (the diagonal model of the paper). Quadratic damping of the vessel file is
part of the nominal model; eq (51)'s ``[unmodeled]`` terms are not.
"""

from __future__ import annotations

import math

from core.interface import NominalModel


class PivotModel:
    """``core.interface.NominalModel`` (the full nominal model of the vessel file) seen at
    the pivot point; the coefficients are copied once for the control step."""

    __slots__ = ("m11", "m22", "m33", "m23", "m32", "d11", "d22", "d33", "d23", "d32",
                 "d11_quad", "d22_quad", "d33_quad", "yaw_coupling", "pivot")

    def __init__(self, nominal: NominalModel, pivot: bool = True) -> None:
        for name in self.__slots__[:-1]:
            setattr(self, name, getattr(nominal, name))
        self.pivot = bool(pivot)

    @property
    def x_p_m(self) -> float:
        """Pivot point ahead of the origin [m] (0 without ``pivot``)."""
        return self.m23 / self.m22 if self.pivot else 0.0

    @property
    def m33p(self) -> float:
        """Effective yaw inertia at the pivot point [kg m^2]."""
        return self.m33 - self.m23 * self.m32 / self.m22 if self.pivot else self.m33

    def surge_rhs(self, u: float, v_p: float, r: float) -> float:
        """``m11 f_u``: everything on the right of the surge equation but ``tau_u`` [N]."""
        v = v_p - self.x_p_m * r
        m23 = self.m23 if self.pivot else 0.0
        return (self.m22 * v + m23 * r) * r - self.d11 * u - self.d11_quad * abs(u) * u

    def sway_rhs(self, u: float, v_p: float, r: float) -> float:
        """``Y(nu)`` [N]: ``m22 v_p_dot`` (pivot) or ``m22 v_dot`` (diagonal model)."""
        v = v_p - self.x_p_m * r
        return -self.m11 * u * r - self.d22 * v - self.d23 * r - self.d22_quad * abs(v) * v

    def yaw_rhs(self, u: float, v_p: float, r: float) -> float:
        """``m33p f_r``: the yaw equation's right side without ``tau_r`` [N m]."""
        v = v_p - self.x_p_m * r
        yc = self.yaw_coupling
        k = u * r if yc == "ur" else (u * v if yc == "uv" else 0.0)
        n = ((self.m11 - self.m22) * k - self.m23 * u * r - self.d33 * r - self.d32 * v
             - self.d33_quad * abs(r) * r)
        if self.pivot:
            n -= (self.m32 / self.m22) * self.sway_rhs(u, v_p, r)
        return n

    def sway_damping(self, v_p: float, r: float) -> float:
        """``-d Y / d v`` at the operating point (linear plus linearised quadratic) [N s/m]."""
        v = v_p - self.x_p_m * r
        return self.d22 + 2.0 * self.d22_quad * abs(v)

    def steady_sideslip_rad(self, u: float, r: float) -> float:
        """Sideslip ``atan2(v_p, u)`` of the steady turn ``(u, r)``: ``Y(u, v, r) = 0`` solved
        for ``v`` (linear plus quadratic sway damping) [rad]; 0 at ``u <= 0``."""
        if not u > 0.0:
            return 0.0
        c = -(self.m11 * u + self.d23) * r
        d, q = self.d22, self.d22_quad
        if q > 0.0:
            v = math.copysign((math.sqrt(d * d + 4.0 * q * abs(c)) - d) / (2.0 * q), c)
        else:
            v = c / d if d > 0.0 else 0.0
        return math.atan2(v + self.x_p_m * r, u)

    def yaw_coefficient(self, alpha_u: float, u: float, v_p: float, r: float) -> float:
        """``g``: the coefficient of ``r_dot`` in ``s2_dot`` [m/s] (errata row 9, at the pivot
        point): ``alpha_u - (m11 u + d23 - d_v x_p) / m22``."""
        return alpha_u - (self.m11 * u + self.d23 - self.sway_damping(v_p, r) * self.x_p_m) / self.m22
