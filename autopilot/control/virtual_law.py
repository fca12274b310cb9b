"""Virtual control laws (eq 9) and the analytic part of their derivatives (eq 24).

``alpha_u, alpha_v`` are the body-frame velocities that make the position errors (6)
decay as ``e_dot = -lambda e / sqrt(|e|^2 + M)`` (eq 10, 11): the reference velocity plus a
pull towards the reference whose speed never exceeds ``lambda`` (Remark 1).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from core.interface import Measurement, Reference


class VirtualLaw(NamedTuple):
    x_e_m: float
    y_e_m: float
    alpha_u_mps: float
    alpha_v_mps: float
    chi_mps2: float
    """eq (24) with errata row 1: ``alpha_v_dot = chi - r alpha_u``."""


def virtual_law(
    x_m: float,
    y_m: float,
    psi_rad: float,
    u_mps: float,
    v_mps: float,
    xd_m: float,
    yd_m: float,
    vxd_mps: float,
    vyd_mps: float,
    axd_mps2: float,
    ayd_mps2: float,
    lam_mps: float,
    big_m_m2: float,
) -> VirtualLaw:
    """Eqs (6), (7), (9), (24).

    With ``a = xd_dot - lambda xe/mu`` and ``b = yd_dot - lambda ye/mu`` (``mu`` of eq 24),
    ``alpha_u = a cos psi + b sin psi`` and ``alpha_v = -a sin psi + b cos psi``: the desired
    earth-frame velocity ``(a, b)`` rotated into the body frame, i.e. ``R(psi)^T (a, b)``.
    ``chi = -a_dot sin psi + b_dot cos psi`` uses the reference *acceleration* (errata
    row 1) and the measured error rates of eq (7).
    """
    c = math.cos(psi_rad)
    s = math.sin(psi_rad)
    xe = x_m - xd_m
    ye = y_m - yd_m
    mu = math.sqrt(xe * xe + ye * ye + big_m_m2)
    a = vxd_mps - lam_mps * xe / mu
    b = vyd_mps - lam_mps * ye / mu
    alpha_u = a * c + b * s
    alpha_v = -a * s + b * c
    # eq (7): measured position-error rates
    xe_dot = u_mps * c - v_mps * s - vxd_mps
    ye_dot = u_mps * s + v_mps * c - vyd_mps
    # d/dt(xe/mu) = (1/mu - xe^2/mu^3) xe_dot - (xe ye/mu^3) ye_dot   (errata row 10)
    inv_mu = 1.0 / mu
    inv_mu3 = inv_mu * inv_mu * inv_mu
    a_dot = axd_mps2 - lam_mps * ((inv_mu - xe * xe * inv_mu3) * xe_dot - xe * ye * inv_mu3 * ye_dot)
    b_dot = ayd_mps2 - lam_mps * ((inv_mu - ye * ye * inv_mu3) * ye_dot - xe * ye * inv_mu3 * xe_dot)
    chi = -a_dot * s + b_dot * c
    return VirtualLaw(xe, ye, alpha_u, alpha_v, chi)


class TrackingErrors(NamedTuple):
    law: VirtualLaw
    u_e_mps: float
    v_e_mps: float
    alpha_v_dot_mps2: float


def tracking_errors(meas: Measurement, ref: Reference, lam_mps: float, big_m_m2: float) -> TrackingErrors:
    """Eq (8) velocity errors and ``alpha_v_dot = chi - r alpha_u`` for a measurement and a
    reference (``interface.Measurement``, ``interface.Reference``)."""
    vl = virtual_law(meas.x_m, meas.y_m, meas.psi_rad, meas.u_mps, meas.v_mps, ref.x_m, ref.y_m,
                     ref.vx_mps, ref.vy_mps, ref.ax_mps2, ref.ay_mps2, lam_mps, big_m_m2)
    return TrackingErrors(vl, meas.u_mps - vl.alpha_u_mps, meas.v_mps - vl.alpha_v_mps,
                          vl.chi_mps2 - meas.r_radps * vl.alpha_u_mps)
