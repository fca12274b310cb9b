"""Waves: the JONSWAP spectrum and a 3-DOF wave-force stand-in (Fossen 2021, sec. 10.2).

JONSWAP (significant height ``H_s`` [m], peak frequency ``w_0`` [rad/s], ``gamma``)::

    S(w) = (1 - 0.287 ln gamma) alpha g^2 w^-5 exp(-1.25 (w_0/w)^4)
           * gamma^exp(-(w - w_0)^2 / (2 sigma^2 w_0^2))          [m^2 s / rad]
    sigma = 0.07 (w <= w_0), 0.09 (w > w_0),    alpha = c H_s^2 w_0^4 / g^2

``S`` peaks exactly at ``w_0``. With ``c = 5/16`` (Pierson-Moskowitz / DNV) the zeroth
moment is ``m_0 = int S dw = 1.0024 H_s^2 / 16`` for ``gamma = 3.3`` (``(1 - 0.287 ln gamma)``
is itself an approximate normalisation: ``m_0 16 / H_s^2`` is 1.000 at ``gamma = 1``, 0.998
at 2, 1.000 at 5, 0.982 at 7). environment.md writes ``alpha = 0.2 H_s^2 w_0^4 / g^2``:
that is the MSS toolbox's ``155 H_s^2 / T_1^4 = 0.2052 H_s^2 w_0^4`` coefficient, which
belongs to the form WITHOUT the ``(1 - 0.287 ln gamma)`` factor; combined with that factor
it gives ``m_0 = 0.6415 H_s^2 / 16`` (the wave height would be 20 % low). The default here
is therefore ``c = 5/16``; ``alpha_factor=0.2`` reproduces the literal environment.md value.

Wave forces without RAOs (a linear shaping filter per body axis ``i = u, v, r``)::

    y_i = K_w s / (s^2 + 2 lambda w_0 s + w_0^2) n_i,    K_w = 2 lambda w_0 sigma_w
    tau_i = gain_i y_i + d_i

``n_i`` is unit-intensity white noise (``E[n(t) n(t')] = delta(t - t')``), independent per
axis, so ``y_i`` has the stationary variance ``K_w^2 / (4 lambda w_0) = lambda w_0 sigma_w^2``.
``y_i`` [m] stands for the wave elevation seen by the hull: with ``sigma_match="peak"``
(Fossen's rule) ``sigma_w = sqrt(max_w S(w)) = sqrt(S(w_0))`` [m sqrt(s)], so ``|H(j w_0)|^2
= S(w_0)``; for ``lambda = 0.1``, ``gamma = 3.3`` this filter only carries
``var y = 0.311 H_s^2 / 16`` (it is narrower than JONSWAP). ``sigma_match="variance"`` picks
``sigma_w = H_s / (4 sqrt(lambda w_0))`` so that ``std y = H_s / 4`` exactly.

Gains are per metre of ``y``: surge and sway in N/m, yaw in N m/m. Pick them from the force
standard deviation you want, ``gain_i = std(tau_i) / elevation_std_m``, or from a long-wave
Froude-Krylov estimate (waves long compared with the hull, wave number ``k = w_0^2 / g``,
displaced volume ``V``): ``gain_u, gain_v <~ rho g k V`` and ``gain_r <~ gain_v k L^2 / 12``.
For the Otter (``V ~ 80 kg / 1025 kg/m^3 = 0.078 m^3``) at ``w_0 = 2.1 rad/s`` (3 s waves)
that is about 350 N/m and 50 N m/m: an upper bound, as a small boat riding the waves feels
much less.

The drift ``d_i`` (the slowly varying second-order force, per axis, body frame) is a
first-order Gauss-Markov process around ``drift_mean[i]`` with stationary std
``drift_sigma[i]`` and inverse correlation time ``drift_mu`` [1/s], starting at the mean.

Simplifications: the forces are body-frame and heading-independent (no wave direction, no
RAO), and the filter uses ``w_0`` as given: the encounter frequency is NOT applied. For a
boat at a steady speed ``U`` and encounter angle ``beta``, pass
``w0_radps = encounter_frequency(w_0, U, beta)`` yourself.

Discretisation: the filter's state ``z = [z1, z2]`` (``z1' = z2``,
``z2' = -w_0^2 z1 - 2 lambda w_0 z2 + n``, ``y = K_w z2``) is stepped exactly,
``z_{k+1} = Phi z_k + L xi_k`` with ``Phi = exp(A h)``, ``L L^T = Q = P - Phi P Phi^T`` and the
stationary covariance ``P = diag(1 / (4 lambda w_0^3), 1 / (4 lambda w_0))``, so the
statistics do not depend on the step. The state starts drawn from ``P`` (a sea already
present at ``t = 0``).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .current import GaussMarkov, _check_dt

G_MPS2 = 9.81


def jonswap_spectrum(w, Hs_m: float, w0_radps: float, gamma: float = 3.3, alpha_factor: float = 5.0 / 16.0):
    """JONSWAP ``S(w)`` [m^2 s / rad] at ``w`` [rad/s] (vectorised; ``S = 0`` for ``w <= 0``).

    ``alpha = alpha_factor H_s^2 w_0^4 / g^2`` (see the module docstring for why the default
    is 5/16 and not environment.md's 0.2). Returns a float for a scalar ``w``.
    """
    if not (Hs_m >= 0.0 and w0_radps > 0.0 and gamma >= 1.0):
        raise ValueError(f"need Hs_m >= 0, w0_radps > 0, gamma >= 1; got {Hs_m}, {w0_radps}, {gamma}")
    w = np.asarray(w, dtype=float)
    alpha = alpha_factor * Hs_m * Hs_m * w0_radps ** 4 / (G_MPS2 * G_MPS2)
    pos = w > 0.0
    ws = np.where(pos, w, 1.0)
    sigma = np.where(ws <= w0_radps, 0.07, 0.09)
    r = np.exp(-((ws - w0_radps) ** 2) / (2.0 * sigma * sigma * w0_radps * w0_radps))
    s = ((1.0 - 0.287 * math.log(gamma)) * alpha * G_MPS2 * G_MPS2 * ws ** -5.0
         * np.exp(-1.25 * (w0_radps / ws) ** 4) * gamma ** r)
    s = np.where(pos, s, 0.0)
    return float(s) if s.ndim == 0 else s


def encounter_frequency(w_radps, U_mps: float, beta_rad: float):
    """``w_e = |w - w^2 U cos(beta) / g|`` (deep water); ``beta`` is the angle between the
    boat's heading and the direction the waves travel: 0 following seas, pi head seas."""
    w = np.asarray(w_radps, dtype=float)
    we = np.abs(w - w * w * U_mps * math.cos(beta_rad) / G_MPS2)
    return float(we) if we.ndim == 0 else we


def hs_fully_developed_m(wind_speed_mps: float) -> float:
    """Significant height of a fully developed sea, ``H_s ~ 0.21 V_w^2 / g`` [m]."""
    return 0.21 * wind_speed_mps * wind_speed_mps / G_MPS2


def shaping_filter_discrete(w0_radps: float, lambda_: float, h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, L)`` of the exact step ``z_{k+1} = Phi z_k + L xi`` of the unit-noise filter
    ``z1' = z2, z2' = -w0^2 z1 - 2 lambda w0 z2 + n`` (``0 < lambda < 1``)."""
    w0, zeta, h = w0_radps, lambda_, h_s
    wd = w0 * math.sqrt(1.0 - zeta * zeta)
    e = math.exp(-zeta * w0 * h)
    c, s = math.cos(wd * h), math.sin(wd * h)
    k = zeta * w0 / wd
    phi = e * np.array([[c + k * s, s / wd], [-w0 * w0 * s / wd, c - k * s]])
    p = np.diag([1.0 / (4.0 * zeta * w0 ** 3), 1.0 / (4.0 * zeta * w0)])
    q = p - phi @ p @ phi.T
    q = 0.5 * (q + q.T)
    l11 = math.sqrt(max(q[0, 0], 0.0))
    l21 = q[1, 0] / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(q[1, 1] - l21 * l21, 0.0))
    return phi, np.array([[l11, 0.0], [l21, l22]])


def _triple(name: str, val) -> tuple[float, float, float]:
    t = tuple(float(x) for x in val)
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        raise ValueError(f"{name} must be three finite numbers (u, v, r), got {val!r}")
    return t  # type: ignore[return-value]


class WaveForces:
    """First-order (shaping filter) plus second-order (drift) wave forces, seeded.

    Parameters: ``Hs_m`` [m], ``w0_radps`` [rad/s], ``lambda_`` filter damping ratio
    (``0 < lambda_ < 1``, about 0.1), ``gains_per_m`` ``(N/m, N/m, N m/m)``, ``drift_mean``
    ``(N, N, N m)``, ``drift_sigma`` (stationary std, ``(N, N, N m)``), ``drift_mu`` [1/s],
    ``seed``, ``gamma`` (JONSWAP), ``sigma_match`` ``"peak"`` or ``"variance"``.
    Each :meth:`advance` draws nine standard normals (2 per filter axis, then 1 per drift axis).
    """

    def __init__(self, Hs_m: float, w0_radps: float, lambda_: float = 0.1,
                 gains_per_m: Sequence[float] = (0.0, 0.0, 0.0),
                 drift_mean: Sequence[float] = (0.0, 0.0, 0.0),
                 drift_sigma: Sequence[float] = (0.0, 0.0, 0.0),
                 drift_mu: float = 0.01, seed: int = 0, gamma: float = 3.3,
                 sigma_match: str = "peak") -> None:
        if not (math.isfinite(Hs_m) and Hs_m >= 0.0):
            raise ValueError(f"Hs_m must be a finite number >= 0, got {Hs_m}")
        if not (math.isfinite(w0_radps) and w0_radps > 0.0):
            raise ValueError(f"w0_radps must be a finite number > 0, got {w0_radps}")
        if not (0.0 < lambda_ < 1.0):
            raise ValueError(f"lambda_ must be in (0, 1), got {lambda_}")
        if not (math.isfinite(gamma) and gamma >= 1.0):
            raise ValueError(f"gamma must be >= 1, got {gamma}")
        if sigma_match not in ("peak", "variance"):
            raise ValueError(f"sigma_match must be 'peak' or 'variance', got {sigma_match!r}")
        self.gains_per_m = _triple("gains_per_m", gains_per_m)
        self.drift_mean = _triple("drift_mean", drift_mean)
        self.drift_sigma = _triple("drift_sigma", drift_sigma)
        if any(s < 0.0 for s in self.drift_sigma):
            raise ValueError(f"drift_sigma must be >= 0, got {drift_sigma!r}")
        if not (math.isfinite(drift_mu) and drift_mu >= 0.0):
            raise ValueError(f"drift_mu must be a finite number >= 0, got {drift_mu}")
        if drift_mu == 0.0 and any(s > 0.0 for s in self.drift_sigma):
            raise ValueError("drift_mu must be > 0 when a drift_sigma is > 0")
        self.Hs_m = float(Hs_m)
        self.w0_radps = float(w0_radps)
        self.lambda_ = float(lambda_)
        self.gamma = float(gamma)
        self.sigma_match = sigma_match
        if sigma_match == "peak":
            self.sigma_w = math.sqrt(jonswap_spectrum(self.w0_radps, self.Hs_m, self.w0_radps, self.gamma))
        else:
            self.sigma_w = self.Hs_m / (4.0 * math.sqrt(self.lambda_ * self.w0_radps))
        self.K_w = 2.0 * self.lambda_ * self.w0_radps * self.sigma_w
        self.drift_mu = float(drift_mu)
        self._drift = [GaussMarkov(self.drift_mu, s * math.sqrt(2.0 * self.drift_mu)) for s in self.drift_sigma]
        self._rng = np.random.default_rng(seed)
        # stationary start: z1 ~ N(0, 1/(4 l w0^3)), z2 ~ N(0, 1/(4 l w0)), independent
        s1 = 1.0 / math.sqrt(4.0 * self.lambda_ * self.w0_radps ** 3)
        s2 = 1.0 / math.sqrt(4.0 * self.lambda_ * self.w0_radps)
        xi = self._rng.standard_normal(6).tolist()
        self._z = [[s1 * xi[2 * i], s2 * xi[2 * i + 1]] for i in range(3)]
        self._h = -1.0
        self._phi = (1.0, 0.0, 0.0, 1.0)
        self._L = (0.0, 0.0, 0.0)

    # -- analytic statistics ---------------------------------------------------------------
    @property
    def elevation_std_m(self) -> float:
        """Stationary std of the filter output ``y``: ``sigma_w sqrt(lambda w0)`` [m]."""
        return self.sigma_w * math.sqrt(self.lambda_ * self.w0_radps)

    def force_std(self) -> tuple[float, float, float]:
        """Stationary std of the first-order force per axis, ``|gain_i| std(y)`` (N, N, N m)."""
        s = self.elevation_std_m
        return tuple(abs(g) * s for g in self.gains_per_m)  # type: ignore[return-value]

    def elevation_m(self) -> tuple[float, float, float]:
        """Present filter outputs ``y_i`` [m] (one independent process per axis)."""
        k = self.K_w
        return tuple(k * z[1] for z in self._z)  # type: ignore[return-value]

    def drift(self) -> tuple[float, float, float]:
        """Present drift forces ``d_i`` (N, N, N m)."""
        return tuple(m + d.x for m, d in zip(self.drift_mean, self._drift))  # type: ignore[return-value]

    # -- Environment protocol -------------------------------------------------------------
    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        """``tau_i = gain_i y_i + d_i`` (N, N, N m), held between advances."""
        k = self.K_w
        z, g, m, d = self._z, self.gains_per_m, self.drift_mean, self._drift
        return (g[0] * k * z[0][1] + m[0] + d[0].x,
                g[1] * k * z[1][1] + m[1] + d[1].x,
                g[2] * k * z[2][1] + m[2] + d[2].x)

    def advance(self, t_s: float, dt_s: float) -> None:
        """Exact steps of the three filters and the three drift processes over ``dt_s``."""
        _check_dt(dt_s)
        xi = self._rng.standard_normal(9).tolist()
        if dt_s == 0.0:
            return
        if dt_s != self._h:
            phi, L = shaping_filter_discrete(self.w0_radps, self.lambda_, dt_s)
            self._phi = (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]))
            self._L = (float(L[0, 0]), float(L[1, 0]), float(L[1, 1]))
            self._h = dt_s
        a, b, c, e = self._phi
        l11, l21, l22 = self._L
        for i, z in enumerate(self._z):
            x1, x2 = z
            n1, n2 = xi[2 * i], xi[2 * i + 1]
            z[0] = a * x1 + b * x2 + l11 * n1
            z[1] = c * x1 + e * x2 + l21 * n1 + l22 * n2
        for i, d in enumerate(self._drift):
            d.step(dt_s, xi[6 + i])

    def bound(self) -> tuple[float, float, float]:
        """Per-axis 3-sigma level ``3 |gain_i| std(y) + |drift_mean_i| + 3 drift_sigma_i``
        (N, N, N m): the Gaussian processes are unbounded, so this is a ~99.7 % level."""
        f = self.force_std()
        return tuple(3.0 * f[i] + abs(self.drift_mean[i]) + 3.0 * self.drift_sigma[i]  # type: ignore[return-value]
                     for i in range(3))
