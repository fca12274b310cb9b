"""3-DOF surface-vessel dynamics: kinematics (3) and kinetics (4) with eq (51).

State ``[x_m, y_m, psi_rad, u_mps, v_mps, r_radps]`` (NED position, heading, body
velocities over ground). Kinetics in the velocity relative to the water
``nu_r = nu - nu_c`` (Fossen 2021, ch. 10; irrotational current, so
``nu_dot = nu_r_dot + [r v_c, -r u_c, 0]``):

    M nu_r_dot = tau + d(t) + Delta f(nu_r) - c(nu_r) - D nu_r - D_q |nu_r| nu_r

with ``c(nu) = [-(m22 v + m23 r) r, m11 u r, (m22 - m11) k(nu) + m23 u r]``, where the yaw
coupling product ``k`` is ``u r`` (eq 4 as printed), ``u v`` (Munk moment) or 0; this
reproduces ``f_u, f_v, f_r`` of eq (4) for the paper's diagonal model; with ``u v`` it is
Fossen's ``C_RB(nu_r) + C_A(nu_r)`` of a diagonal added mass (the Munk moment kept).
``Delta f_i = -q_i d_ii nu_i^2 - k_i d_ii nu_i^3`` is eq (51). The sway-yaw inertia block
(``m23, m32``) is solved exactly. Two optional terms, absent from the paper's plant (the
branch is skipped, its numbers unchanged): the cross quadratic damping of Skjetne et al.
(2004), ``d22_r |r| v + d23_v |v| r + d23_r |r| r`` in sway and ``d32_v |v| v + d32_r |r| v
+ d33_v |v| r`` in yaw, and the strip-theory cross-flow drag (:meth:`Hull.crossflow`).
The model, term by term: docs/hull_model.md.
"""

from __future__ import annotations

from math import cos, sin
from typing import Callable, Optional, Sequence

from .environment import Calm, Environment
from .integrator import rk4_hold
from core.vessel import VesselModel

#: what :meth:`Hull.loads` returns: ``c, s, uc, vc, a_u, du, rhs_v, a_r, dr``
Loads = tuple[float, float, float, float, float, float, float, float, float]


class Hull:
    """The plant core: derivative and zero-order-hold RK4 step of one vessel.

    The right-hand side is split in two: ``loads(t, x)`` (everything but the input, the
    environment's forces read once) and ``rates(x, loads, tau_u, tau_r)``; a caller that
    needs ``x_dot`` at ``(t, x)`` under the held input and then steps from ``(t, x)`` under a
    new one shares the loads (``step(..., loads=)``). The sums keep the order of eq (4) so
    the split changes no bit.
    """

    def __init__(self, vessel: VesselModel, environment: Environment | None = None) -> None:
        self.vessel = vessel
        self.environment = environment if environment is not None else Calm()
        vs = vessel
        self._det = vs.m22 * vs.m33 - vs.m23 * vs.m32
        self._coupling = vs.yaw_coupling
        # typed for the compiled build (docs/performance.md): every value below is a float
        self._current: Optional[Callable[[float], tuple[float, float]]] = getattr(
            self.environment, "current_ned", None)
        self._forces: Callable[[float, Sequence[float]], tuple[float, float, float]] = self.environment.forces_body
        q, k = vs.quadratic, vs.cubic
        # eq (51) coefficients -q_i d_ii and k_i d_ii, products formed as the expressions do
        self._unm = (-q[0] * vs.d11, k[0] * vs.d11, -q[1] * vs.d22, k[1] * vs.d22, -q[2] * vs.d33, k[2] * vs.d33)
        self._c = (vs.m11, vs.m22, vs.m23, vs.m32, vs.m33, vs.m11 - vs.m22, -vs.m11, vs.d11, vs.d22, vs.d33,
                   vs.d23, vs.d32, vs.d11_quad, vs.d22_quad, vs.d33_quad, self._det)
        self._m = (vs.m11, vs.m22, vs.m23, vs.m32, vs.m33, self._det)
        self._xq = (vs.d22_r, vs.d23_v, vs.d23_r, vs.d32_v, vs.d32_r, vs.d33_v)
        self._has_xq = any(self._xq)
        cl = vs.crossflow_length_m
        kc = vs.crossflow_gain
        self._has_cf = cl > 0.0
        # cross-flow constants: L/2, k, k L, k L^3 / 12, k L^3 / 6
        self._cf = (0.5 * cl, kc, kc * cl, kc * cl ** 3 / 12.0, kc * cl ** 3 / 6.0)
        self._extra = self._has_cf or self._has_xq

    def crossflow(self, v: float, r: float) -> tuple[float, float]:
        """Strip-theory cross-flow drag ``(Y [N], N [N m])`` at the relative sway velocity
        ``v`` and yaw rate ``r`` (Fossen 2021, sec. 6.7): each strip ``dx`` at ``x`` meets the
        cross flow ``w = v + x r`` and feels ``-k |w| w dx``, ``k = rho T C_d / 2``, over
        ``x`` in ``[-L/2, L/2]``. Closed form: where ``w`` keeps its sign along the hull the
        integrand is a polynomial, ``Y = -k sgn(v) (L v^2 + L^3 r^2 / 12)``,
        ``N = -k sgn(v) L^3 v r / 6``; where it changes sign, ``|w|^3 / (3 r)`` is an
        antiderivative of ``|w| w`` and ``x |w|^3 / (3 r) - |w|^3 w / (12 r^2)`` one of
        ``x |w| w``."""
        hl, k, kl, kl3_12, kl3_6 = self._cf
        a = v - hl * r
        b = v + hl * r
        if a * b >= 0.0:
            if v < 0.0:
                return kl * v * v + kl3_12 * r * r, kl3_6 * v * r
            return -(kl * v * v + kl3_12 * r * r), -kl3_6 * v * r
        aa = a * a * abs(a)
        bb = b * b * abs(b)
        return -k * (bb - aa) / (3.0 * r), -k * (hl * (bb + aa) / (3.0 * r) - (bb * b - aa * a) / (12.0 * r * r))

    def unmodeled(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """Eq (51) with the vessel's coefficients."""
        qu, ku, qv, kv, qr, kr = self._unm
        return (qu * u * u - ku * u * u * u, qv * v * v - kv * v * v * v, qr * r * r - kr * r * r * r)

    def loads(self, t_s: float, x: Sequence[float],
              forces: Optional[tuple[float, float, float]] = None) -> Loads:
        """The input-free part of the right-hand side at ``(t_s, x)`` (for :meth:`rates`)."""
        _, _, psi, u, v, r = x
        c = cos(psi)
        s = sin(psi)
        du, dv, dr = self._forces(t_s, x) if forces is None else forces
        if self._current is not None:
            vc_n, vc_e = self._current(t_s)
            uc = vc_n * c + vc_e * s
            vc = -vc_n * s + vc_e * c
        else:
            uc = vc = 0.0
        ur = u - uc
        vr = v - vc
        qu, ku, qv, kv, qr, kr = self._unm
        m11, m22, m23, m32, m33, m11_m22, neg_m11, d11, d22, d33, d23, d32, d11q, d22q, d33q, det = self._c
        cpl = self._coupling
        yaw_c = ur * r if cpl == "ur" else (ur * vr if cpl == "uv" else 0.0)
        a_u = ((m22 * vr + m23 * r) * r - d11 * ur - d11q * abs(ur) * ur + (qu * ur * ur - ku * ur * ur * ur))
        rhs_v = (neg_m11 * ur * r - d22 * vr - d23 * r - d22q * abs(vr) * vr + (qv * vr * vr - kv * vr * vr * vr)
                 + dv)
        a_r = (m11_m22 * yaw_c - m23 * ur * r - d33 * r - d32 * vr - d33q * abs(r) * r
               + (qr * r * r - kr * r * r * r))
        if self._extra:
            if self._has_xq:
                d22r, d23v, d23r, d32v, d32r, d33v = self._xq
                av = abs(vr)
                ar = abs(r)
                rhs_v -= d22r * ar * vr + d23v * av * r + d23r * ar * r
                a_r -= d32v * av * vr + d32r * ar * vr + d33v * av * r
            if self._has_cf:
                y_cf, n_cf = self.crossflow(vr, r)
                rhs_v += y_cf
                a_r += n_cf
        return c, s, uc, vc, a_u, du, rhs_v, a_r, dr

    def rates(self, x: Sequence[float], loads: Loads, tau_u_N: float, tau_r_Nm: float) -> list[float]:
        """``x_dot`` from :meth:`loads` at the same ``x`` and the input ``(tau_u, tau_r)``."""
        c, s, uc, vc, a_u, du, rhs_v, a_r, dr = loads
        _, _, _, u, v, r = x
        m11, m22, m23, m32, m33, det = self._m
        rhs_u = a_u + tau_u_N + du
        rhs_r = a_r + tau_r_Nm + dr
        return [u * c - v * s, u * s + v * c, r, rhs_u / m11 + r * vc, (m33 * rhs_v - m23 * rhs_r) / det - r * uc,
                (m22 * rhs_r - m32 * rhs_v) / det]

    def derivative(self, t_s: float, x: Sequence[float], tau_u_N: float, tau_r_Nm: float,
                   forces: Optional[tuple[float, float, float]] = None) -> list[float]:
        """``x_dot``; ``forces`` = ``environment.forces_body(t_s, x)`` when the caller has it."""
        return self.rates(x, self.loads(t_s, x, forces), tau_u_N, tau_r_Nm)

    def step(self, t_s: float, x: Sequence[float], tau_u_N: float, tau_r_Nm: float,
             period_s: float, substeps: int = 1, loads: Optional[Loads] = None) -> list[float]:
        """Advance one control period with ``(tau_u, tau_r)`` held (RK4, ``substeps``);
        ``loads`` = ``self.loads(t_s, x)`` when the caller has it (saves one evaluation)."""
        def f(t: float, y: list[float]) -> list[float]:  # self's methods: C calls when compiled
            return self.rates(y, self.loads(t, y), tau_u_N, tau_r_Nm)

        k1 = None if loads is None else self.rates(x, loads, tau_u_N, tau_r_Nm)
        nxt = rk4_hold(f, t_s, x, period_s, substeps, k1)
        self.environment.advance(t_s, period_s)
        return nxt
