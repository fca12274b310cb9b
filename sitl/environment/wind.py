"""Wind forces with Blendermann (1994) coefficients and Gauss-Markov gusts (Fossen 2021, sec. 10.1).

Direction convention (meteorological): ``beta_w`` is the direction the wind comes FROM,
from north, clockwise positive [rad]. A wind from the north (``beta_w = 0``) blows towards
the south. Its velocity, in NED and in the body frame (heading ``psi``)::

    v_w^n = -V_w [cos beta_w, sin beta_w]
    u_w = -V_w cos(beta_w - psi),   v_w = -V_w sin(beta_w - psi)

Relative wind (the boat's ground velocity ``u, v`` relative to the air)::

    u_rw = u - u_w,   v_rw = v - v_w,   V_rw = sqrt(u_rw^2 + v_rw^2)
    gamma_rw = -atan2(v_rw, u_rw)                        in [-pi, pi]

Sign conventions that follow (checked in the tests): ``gamma_rw = 0`` is a head wind
(on the bow), ``|gamma_rw| = pi`` a wind from astern, ``gamma_rw = -pi/2`` a wind from
starboard, ``+pi/2`` a wind from port. Forces::

    tau_wind = 0.5 rho_a V_rw^2 [C_X A_Fw, C_Y A_Lw, C_N A_Lw L]
    den = 1 - (delta/2) (1 - CD_l / CD_t) sin^2(2 gamma),    CD_l = CD_lAF A_Fw / A_Lw
    C_X = -CD_lAF cos(gamma) / den
    C_Y =  CD_t sin(gamma) / den
    C_N = (s_L/L - 0.18 (|gamma| - pi/2)) C_Y

``CD_lAF`` is ``CD_lAF_bow`` (= CD_lAF(0)) for ``|gamma| <= pi/2`` and ``CD_lAF_stern``
(= CD_lAF(pi)) beyond, so ``C_X(0) = -CD_lAF_bow`` (a head wind pushes the boat astern)
and ``C_X(pi) = +CD_lAF_stern`` (a stern wind pushes it ahead); ``C_Y(-pi/2) = -CD_t``
(a wind from starboard pushes it to port). Blendermann's moment formula is written for one
side, ``gamma in [0, pi]``; we apply it with ``|gamma|`` so that ``C_N(-gamma) = -C_N(gamma)``
for a port/starboard symmetric hull (the literal ``gamma - pi/2`` would make a wind from
starboard act with a lever ``0.18 pi L`` longer than the same wind from port). The roll
coefficient (``kappa``) is not used in 3 DOF.

Gusts: the wind speed is ``V_w = max(0, V_mean + g)`` with ``g`` a first-order
Gauss-Markov process of stationary standard deviation ``gust_sigma_mps`` and inverse
correlation time ``gust_mu`` [1/s], stepped exactly:
``g_{k+1} = exp(-mu h) g_k + gust_sigma_mps sqrt(1 - exp(-2 mu h)) xi_k`` (the
environment.md form with noise intensity ``gust_sigma_mps sqrt(2 mu)``). It starts at 0.

Defaults are for the Otter USV (Fossen 2021; L = 2.0 m, B = 1.08 m): our estimates of the
projected windage above the waterline, frontal ``A_Fw = 0.3 m^2`` (beam 1.08 m times an
effective height of about 0.28 m: the two pontoons' freeboard plus the central deck box
and mast) and lateral ``A_Lw = 0.8 m^2`` (length 2 m times an effective height of about
0.4 m), with the centroid of the lateral area at mid-ships (``s_L = 0``). No Blendermann
row exists for a small catamaran: the coefficients reuse the OFFSHORE SUPPLY VESSEL row of
environment.md (CD_t 0.90, CD_lAF(0) 0.55, CD_lAF(pi) 0.80, delta 0.55) as a stand-in.
"""

from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np

from .current import GaussMarkov, _check_dt

RHO_AIR_KG_M3 = 1.224


class Blendermann:
    """Blendermann's ``(C_X, C_Y, C_N)`` of one vessel at a relative-wind angle ``gamma`` [rad]
    (module doc): the formulas with the vessel's constants formed once (each the value the
    expressions give: the same bits), evaluated with ``math`` at each call. The hull asks for
    the wind's force at every RK4 stage (the relative wind changes with the state), so this
    is on the simulator's hot path."""

    __slots__ = ("_cd", "_k", "_cd_t", "_lever0")

    def __init__(self, A_Fw_m2: float, A_Lw_m2: float, L_m: float, s_L_m: float, CD_t: float,
                 CD_lAF_bow: float, CD_lAF_stern: float, delta: float) -> None:
        # per side (bow |gamma| <= pi/2, stern beyond): CD_lAF and 0.5 delta (1 - CD_l / CD_t)
        self._cd = (CD_lAF_bow, CD_lAF_stern)
        self._k = tuple(0.5 * delta * (1.0 - cd * A_Fw_m2 / A_Lw_m2 / CD_t) for cd in self._cd)
        self._cd_t = CD_t
        self._lever0 = s_L_m / L_m

    def __call__(self, gamma_rad: float) -> tuple[float, float, float]:
        ag = abs(gamma_rad)
        side = 0 if ag <= 0.5 * math.pi else 1
        s2 = math.sin(2.0 * gamma_rad)
        den = 1.0 - self._k[side] * s2 * s2
        cx = -self._cd[side] * math.cos(gamma_rad) / den
        cy = self._cd_t * math.sin(gamma_rad) / den
        cn = (self._lever0 - 0.18 * (ag - 0.5 * math.pi)) * cy
        return cx, cy, cn


def blendermann_coefficients(gamma_rad, A_Fw_m2: float, A_Lw_m2: float, L_m: float, s_L_m: float,
                             CD_t: float, CD_lAF_bow: float, CD_lAF_stern: float, delta: float):
    """``(C_X, C_Y, C_N)`` at relative-wind angle(s) ``gamma_rad`` (scalar or array; see the
    module docstring for the formulas and signs). Returns floats for a scalar input."""
    b = Blendermann(A_Fw_m2, A_Lw_m2, L_m, s_L_m, CD_t, CD_lAF_bow, CD_lAF_stern, delta)
    g = np.asarray(gamma_rad, dtype=float)
    if g.ndim == 0:
        return b(float(g))
    cx, cy, cn = (np.array(c).reshape(g.shape) for c in zip(*(b(x) for x in g.ravel().tolist())))
    return cx, cy, cn


@functools.lru_cache(maxsize=32)
def _coefficient_bounds(args: tuple[float, ...]) -> tuple[float, float, float]:
    """``max |C_X|, |C_Y|, |C_N|`` over all relative-wind angles for the coefficients ``args``
    (``Wind.bound``): a 0.025 deg grid (0, +-pi/2, +-pi included), then a fine grid around
    each maximum. The same for every wind of one vessel: computed once per process."""
    gam = np.linspace(-math.pi, math.pi, 14401)
    step = gam[1] - gam[0]
    cmax = []
    for i, c in enumerate(blendermann_coefficients(gam, *args)):
        g0 = gam[int(np.argmax(np.abs(c)))]
        fine = np.clip(np.linspace(g0 - step, g0 + step, 2001), -math.pi, math.pi)
        cmax.append(max(float(np.max(np.abs(c))), float(np.max(np.abs(blendermann_coefficients(fine, *args)[i])))))
    return cmax[0], cmax[1], cmax[2]


class Wind:
    """Wind from a mean speed and (meteorological) direction, with seeded Gauss-Markov gusts.

    Parameters: ``speed_mps`` mean wind speed ``V_mean`` [m/s] (>= 0); ``direction_rad`` the
    direction the wind comes FROM, from north clockwise [rad]; ``gust_sigma_mps`` stationary
    std of the gust speed [m/s]; ``gust_mu`` inverse gust correlation time [1/s] (> 0 when
    there are gusts); ``seed``; the windage ``A_Fw_m2`` (frontal), ``A_Lw_m2`` (lateral),
    ``L_m`` (length overall), ``s_L_m`` (x of the lateral-area centroid, forward positive);
    Blendermann's ``CD_t``, ``CD_lAF_bow``, ``CD_lAF_stern``, ``delta``; air density
    ``rho_air`` [kg/m^3]. Each :meth:`advance` draws one standard normal.
    """

    def __init__(self, speed_mps: float, direction_rad: float = 0.0, gust_sigma_mps: float = 0.0,
                 gust_mu: float = 0.1, seed: int = 0,
                 A_Fw_m2: float = 0.3, A_Lw_m2: float = 0.8, L_m: float = 2.0, s_L_m: float = 0.0,
                 CD_t: float = 0.90, CD_lAF_bow: float = 0.55, CD_lAF_stern: float = 0.80,
                 delta: float = 0.55, rho_air: float = RHO_AIR_KG_M3) -> None:
        for name, val in (("speed_mps", speed_mps), ("gust_sigma_mps", gust_sigma_mps),
                          ("gust_mu", gust_mu), ("CD_lAF_bow", CD_lAF_bow),
                          ("CD_lAF_stern", CD_lAF_stern), ("delta", delta)):
            if not (math.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {val}")
        for name, val in (("A_Fw_m2", A_Fw_m2), ("A_Lw_m2", A_Lw_m2), ("L_m", L_m),
                          ("CD_t", CD_t), ("rho_air", rho_air)):
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {val}")
        if not math.isfinite(direction_rad) or not math.isfinite(s_L_m):
            raise ValueError("direction_rad and s_L_m must be finite")
        if gust_sigma_mps > 0.0 and gust_mu == 0.0:
            raise ValueError("gust_mu must be > 0 when gust_sigma_mps > 0 (stationary gusts)")
        for name, cd in (("CD_lAF_bow", CD_lAF_bow), ("CD_lAF_stern", CD_lAF_stern)):
            k = 0.5 * delta * (1.0 - cd * A_Fw_m2 / A_Lw_m2 / CD_t)
            if k >= 1.0:
                raise ValueError(f"Blendermann denominator vanishes with {name} = {cd} and delta = {delta}")
        self.speed_mps = float(speed_mps)
        self.direction_rad = float(direction_rad)
        self.gust_sigma_mps = float(gust_sigma_mps)
        self.gust_mu = float(gust_mu)
        self.A_Fw_m2 = float(A_Fw_m2)
        self.A_Lw_m2 = float(A_Lw_m2)
        self.L_m = float(L_m)
        self.s_L_m = float(s_L_m)
        self.CD_t = float(CD_t)
        self.CD_lAF_bow = float(CD_lAF_bow)
        self.CD_lAF_stern = float(CD_lAF_stern)
        self.delta = float(delta)
        self.rho_air = float(rho_air)
        # noise intensity sigma = std sqrt(2 mu) gives the stationary std asked for
        self._gust = GaussMarkov(self.gust_mu, self.gust_sigma_mps * math.sqrt(2.0 * self.gust_mu))
        self._rng = np.random.default_rng(seed)
        self._cmax: tuple[float, float, float] | None = None
        self._blendermann = Blendermann(*self._coefficient_args())
        d = self.direction_rad
        self._dir = (d, math.cos(d), math.sin(d))
        self._q = 0.5 * self.rho_air

    def _coefficient_args(self) -> tuple[float, ...]:
        return (self.A_Fw_m2, self.A_Lw_m2, self.L_m, self.s_L_m, self.CD_t, self.CD_lAF_bow, self.CD_lAF_stern,
                self.delta)

    # -- state ---------------------------------------------------------------------------
    @property
    def gust_mps(self) -> float:
        """Present gust deviation ``g`` [m/s]."""
        return self._gust.x

    @property
    def wind_speed_mps(self) -> float:
        """Present wind speed ``max(0, V_mean + g)`` [m/s]."""
        return max(0.0, self.speed_mps + self._gust.x)

    def velocity_ned(self) -> tuple[float, float]:
        """Air velocity ``(north, east)`` [m/s]: towards ``beta_w + pi``."""
        v = self.wind_speed_mps
        return (-v * math.cos(self.direction_rad), -v * math.sin(self.direction_rad))

    def velocity_body(self, psi_rad: float) -> tuple[float, float]:
        """Air velocity in the body frame ``(u_w, v_w)`` [m/s]."""
        v = self.wind_speed_mps
        a = self.direction_rad - psi_rad
        return (-v * math.cos(a), -v * math.sin(a))

    def relative_wind(self, state: Sequence[float]) -> tuple[float, float]:
        """``(V_rw [m/s], gamma_rw [rad])`` for state ``[x, y, psi, u, v, r]``."""
        psi, u, v = state[2], state[3], state[4]
        uw, vw = self.velocity_body(psi)
        urw = u - uw
        vrw = v - vw
        return (math.hypot(urw, vrw), -math.atan2(vrw, urw))

    def coefficients(self, gamma_rad):
        """Blendermann ``(C_X, C_Y, C_N)`` of this vessel at ``gamma_rad`` (scalar or array)."""
        if isinstance(gamma_rad, float):
            return self._blendermann(gamma_rad)
        return blendermann_coefficients(gamma_rad, *self._coefficient_args())

    def _tau(self, V_rw_mps: float, cx: float, cy: float, cn: float) -> tuple[float, float, float]:
        q = 0.5 * self.rho_air * V_rw_mps * V_rw_mps
        return (q * cx * self.A_Fw_m2, q * cy * self.A_Lw_m2, q * cn * self.A_Lw_m2 * self.L_m)

    # -- Environment protocol -------------------------------------------------------------
    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        """``tau_wind = 0.5 rho V_rw^2 [C_X A_Fw, C_Y A_Lw, C_N A_Lw L]`` (N, N, N m), at every
        RK4 stage (the relative wind is the state's): ``relative_wind``, the coefficients and
        ``_tau`` as written above them, with what does not change within a step formed once."""
        psi, u, v = state[2], state[3], state[4]
        vw = self.speed_mps + self._gust.x
        vw = vw if vw > 0.0 else 0.0                       # wind_speed_mps
        a = self._dir[0] - psi                             # velocity_body(psi)
        urw = u - -vw * math.cos(a)
        vrw = v - -vw * math.sin(a)
        V = math.hypot(urw, vrw)
        if V == 0.0:
            return (0.0, 0.0, 0.0)
        cx, cy, cn = self._blendermann(-math.atan2(vrw, urw))
        q = self._q * V * V
        return (q * cx * self.A_Fw_m2, q * cy * self.A_Lw_m2, q * cn * self.A_Lw_m2 * self.L_m)

    def advance(self, t_s: float, dt_s: float) -> None:
        """Exact Gauss-Markov step of the gust from ``t_s`` to ``t_s + dt_s``."""
        _check_dt(dt_s)
        xi = self._rng.standard_normal()
        if dt_s > 0.0:
            self._gust.step(dt_s, xi)

    def bound(self) -> tuple[float, float, float]:
        """Per-axis ``sup |tau|`` over all relative-wind angles for a boat at rest in a wind
        of ``V_mean + 3 gust_sigma`` (a ~99.9 % level: the Gauss-Markov gust is unbounded).
        The boat's own speed adds to ``V_rw`` and is not included."""
        if self._cmax is None:
            self._cmax = _coefficient_bounds(self._coefficient_args())
        v = self.speed_mps + 3.0 * self.gust_sigma_mps
        return self._tau(v, *self._cmax)
