"""The one gain rule of ``asmc_extended`` (option c): every gain from the nominal model,
the forces the thrusters can realise and the reference speed.

Inputs: ``m11``, ``m33p`` (pivot-point yaw inertia), ``d11``, ``d11q``, ``m11/m22``; the
realisable surge force ``F_u`` and yaw moment ``N_max``; the reference speed bound
``U_ref``; the loop delay ``T_d = dt + T_thruster + T_nav``. Then

    U_top  from F_u = drag(U)                   the vessel's top speed (see top_speed_mps)
    lambda = 0.8 (U_top - U_ref) (>= 0.1 U_top)  so |alpha| <= U_ref + lambda < U_top
    w_i    = 1 / (4 T_d)                         inner (velocity) bandwidth
    w_p    = w_i / 4,  sqrt(M) = lambda / w_p    outer (position) bandwidth near e = 0
    gamma1 = w_p, gamma2 = w_i / 2               surfaces (12), (22)
    rho1 = m11 w_i, rho2 = m33p w_i              reaching (16), (28)
    K1 = rho1, K2 = rho2                         slope cap of d_hat tanh(s/eps): eps = d_hat/K
    Gamma kappa = w_p / 2, kappa = 1/K           adaptive bounds (17), (29)
    MLP (19), (31): varsigma phi = w_p / 2, NN gain capped at K
    K_zeta = w_i, k_s = w_i                      auxiliary systems (20), (32)
    A = w_i, B = D = A + U_ref                   shunting (13), (25), errata row 6
    g0 = 0.25 U_ref max(|1 - m11/m22|, 0.1)      regularisation of 1/g (option d)
    u0 = 0.25 U_ref, w_h = w_i / 2              low-speed heading term (option d)
    w_o = min(1 / (2 T_nav), 0.2 / dt)           observer (option e)

At rest (option f, ``rest_gains``): rope ``R = sqrt(M)``, heading loop ``w_h = w_i/2`` with
its rate demand capped at ``0.6 r_ss`` (``r_ss`` the nominal steady turn at ``N_max``), blend
``1/w_p``, weathervane filter ``4/w_p`` (readings weighted down while turning faster than
``w_p/4``); the lateral lead and integral from the holding thrust
(``AsmcExtended.rest_heading``), within ``1/w_p .. 8/w_p`` and below ``w_p/8``.

Derivation and figures per vessel: docs/controller_extended.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .rbf import GaussianGrid


@dataclass(frozen=True, slots=True)
class ExtendedGains:
    lam: float
    big_m: float
    gamma1: float
    gamma2: float
    rho1: float
    rho2: float
    K1: float            # slope cap of the switching term [N/(m/s)]; inf = fixed eps1
    K2: float
    eps1: float          # boundary-layer floor (or the fixed layer when K = inf)
    eps2: float
    Gamma1: float
    kappa1: float
    du0: float
    Gamma2: float
    kappa2: float
    dr0: float
    varsigma1: float
    phi1: float
    varsigma2: float
    phi2: float
    theta1_max: float
    theta2_max: float
    K_zeta_u: float
    K_zeta_r: float
    ks1: float
    ks2: float
    sigma_u: float
    sigma_r: float
    A_u: float
    B_u: float
    A_r: float
    B_r: float
    g0: float
    u0: float            # speed below which the low-speed heading term fades out [m/s]
    omega_i: float
    omega_o: float
    U_top: float
    rbf: GaussianGrid


def top_speed_mps(force_N: float, d11: float, d11q: float = 0.0, d11c: float = 0.0) -> float:
    """Steady speed at ``force_N`` of the surge drag ``d11 U + d11q U^2 + d11c U^3``
    (bisection; the drag is increasing). ``inf`` without any drag."""
    if not (d11 > 0.0 or d11q > 0.0 or d11c > 0.0):
        return math.inf
    drag = lambda x: d11 * x + d11q * x * x + d11c * x * x * x  # noqa: E731
    lo, hi = 0.0, 1.0
    while drag(hi) < force_N and hi < 1e6:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if drag(mid) < force_N else (lo, mid)
    return 0.5 * (lo + hi)


def _grid(lo: float, hi: float, n: int) -> tuple[tuple[float, ...], float]:
    step = (hi - lo) / (n - 1)
    return tuple(lo + step * i for i in range(n)), step


def rule_gains(m11: float, m22: float, m33p: float, u_top_mps: float, force_u_N: float,
               moment_r_Nm: float, u_ref_mps: float, dt_s: float, delay_s: float,
               nav_period_s: float) -> ExtendedGains:
    """The rule of the module docstring (``u_top_mps`` from ``top_speed_mps``)."""
    u_top = u_top_mps
    if not math.isfinite(u_top):
        u_top = 10.0 * max(u_ref_mps, 1.0)
    u_ref = min(max(u_ref_mps, 0.0), u_top)
    lam = max(0.8 * (u_top - u_ref), 0.1 * u_top)
    w_i = 1.0 / (4.0 * delay_s)
    w_p = w_i / 4.0
    w_a = w_p / 2.0
    sqrt_m = lam / w_p
    rho1, rho2 = m11 * w_i, m33p * w_i
    u_max = u_ref + lam
    # RBF grid: the paper's node counts over the speeds the virtual law can ask for
    cu, wu = _grid(-0.25 * u_max, u_max, 8)
    cv, wv = _grid(-0.25 * u_max, 0.25 * u_max, 5)
    cr, wr = _grid(-w_i, w_i, 5)
    grid = GaussianGrid(cu, cv, cr, wu, wv, wr)
    peak = grid.sq_norm(cu[3], cv[2], cr[2])
    # s at which the MLP's NN gain reaches its cap: 5 % of the speed range (surge), the same
    # over the sway time scale (sway surface, m/s^2)
    s1_ref, s2_ref = 0.05 * u_max, 0.05 * u_max * w_i
    phi1 = s1_ref * s1_ref * peak * peak / (4.0 * rho1)
    phi2 = s2_ref * s2_ref * peak * peak / (4.0 * rho2)
    g_nom = max(abs(1.0 - m11 / m22), 0.1) * max(u_ref, 0.1)
    return ExtendedGains(
        lam=lam, big_m=sqrt_m * sqrt_m, gamma1=w_p, gamma2=w_i / 2.0, rho1=rho1, rho2=rho2,
        K1=rho1, K2=rho2, eps1=1e-3 * u_max, eps2=1e-3 * u_max * w_i,
        Gamma1=w_a * rho1, kappa1=1.0 / rho1, du0=0.0, Gamma2=w_a * rho2, kappa2=1.0 / rho2, dr0=0.0,
        varsigma1=w_a / phi1, phi1=phi1, varsigma2=w_a / phi2, phi2=phi2,
        theta1_max=2.0 * rho1 / peak, theta2_max=2.0 * rho2 / peak,
        K_zeta_u=w_i, K_zeta_r=w_i, ks1=w_i, ks2=w_i,
        sigma_u=0.01 * force_u_N / w_i, sigma_r=0.01 * moment_r_Nm / w_i,
        A_u=w_i, B_u=w_i + u_ref, A_r=w_i, B_r=w_i + u_ref,
        g0=0.25 * g_nom, u0=0.25 * max(u_ref, 0.1), omega_i=w_i, omega_o=min(1.0 / (2.0 * nav_period_s), 0.2 / dt_s),
        U_top=u_top, rbf=grid)


def table2_gains(dt_s: float, nav_period_s: float) -> ExtendedGains:
    """Option c off: the paper's Table 2 (and the project's defaults for what it omits)."""
    return ExtendedGains(
        lam=4.5, big_m=2.0, gamma1=0.1, gamma2=0.1, rho1=0.1, rho2=0.1, K1=math.inf, K2=math.inf,
        eps1=1.0, eps2=0.05, Gamma1=2.8, kappa1=0.06, du0=0.1, Gamma2=2.0, kappa2=0.005, dr0=0.1,
        varsigma1=10.0, phi1=0.8, varsigma2=5.0, phi2=0.5, theta1_max=1e6, theta2_max=1e6,
        K_zeta_u=4.0, K_zeta_r=4.0, ks1=1.0, ks2=1.0, sigma_u=0.1, sigma_r=0.1,
        A_u=1.0, B_u=10.0, A_r=1.0, B_r=10.0, g0=0.5, u0=0.5, omega_i=2.0,
        omega_o=min(1.0 / (2.0 * nav_period_s), 0.2 / dt_s), U_top=math.inf, rbf=GaussianGrid())


@dataclass(frozen=True, slots=True)
class RestGains:
    """The heading channel at rest (option f; docs/station_keeping.md, "asmc_extended at rest")."""

    rope_m: float        # the bow points at an anchor this far upstream of the point held
    lead_s: float        # ... seen from the position at least this far ahead (lateral damping)
    omega_h: float       # heading loop [1/s]: r_d = (w_h/2) e_psi, r_dot = 2 w_h (r_d - r)
    r_lim: float         # cap of the rate demand [rad/s]
    blend_s: float       # tracking <-> rest blend takes this long (no jump in the command)
    vane_tau_s: float    # time constant of the weathervane estimate
    lateral_rate: float  # the anchor turns at most at lateral_rate (lateral error) / R [1/s]
    thrust_floor_N: float  # the holding thrust the lateral loop assumes at least (calm water)
    vane_turn_radps: float  # the weathervane's readings count 1/(1 + (r / this)^2)


def steady_turn_radps(d33: float, d33q: float, moment_Nm: float) -> float:
    """The nominal steady yaw rate of ``moment_Nm``: ``d33 r + d33q r^2 = N`` [rad/s]."""
    if d33q > 0.0:
        return (math.sqrt(d33 * d33 + 4.0 * d33q * moment_Nm) - d33) / (2.0 * d33q)
    return moment_Nm / d33 if d33 > 0.0 else math.inf


def rest_gains(g: ExtendedGains, d33: float, d33q: float, moment_r_Nm: float, force_u_N: float) -> RestGains:
    """Option f's figures from the rule's ``g`` and the nominal yaw damping."""
    w_p = g.lam / math.sqrt(g.big_m)
    w_h = 0.5 * g.omega_i
    return RestGains(rope_m=math.sqrt(g.big_m), lead_s=1.0 / w_p, omega_h=w_h,
                     r_lim=min(0.6 * steady_turn_radps(d33, d33q, moment_r_Nm), w_h),
                     blend_s=1.0 / w_p, vane_tau_s=4.0 / w_p, lateral_rate=w_p / 8.0,
                     thrust_floor_N=0.02 * force_u_N, vane_turn_radps=0.25 * w_p)
