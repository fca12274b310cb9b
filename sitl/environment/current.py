"""Ocean current: first-order Gauss-Markov speed and direction (Fossen 2021, sec. 10.3).

Continuous model, for the speed deviation ``x = V_c - V_mean`` (and likewise for the
direction)::

    x_dot + mu x = w,        E[w(t) w(t')] = sigma^2 delta(t - t')

with the exact discretisation over a step ``h`` (environment.md)::

    x_{k+1} = exp(-mu h) x_k + sigma sqrt((1 - exp(-2 mu h)) / (2 mu)) xi_k,   xi_k ~ N(0, 1)

so ``sigma`` is the *driving-noise intensity* (units of the state per sqrt(s)), the
stationary standard deviation is ``sigma / sqrt(2 mu)`` and the correlation time is
``1 / mu``; neither depends on ``h``. For ``mu = 0`` the limit is a random walk,
``x_{k+1} = x_k + sigma sqrt(h) xi_k``. The speed ``V_c = V_mean + x`` is clamped to
``[V_min, V_max]`` after every step (the state itself is clamped, as the saturating
integrator of Fossen's model).

Direction convention: ``beta_c`` is the direction the current flows TOWARDS, measured from
north, clockwise positive (oceanographic convention), in radians. A current with
``beta_c = pi/2`` sets the boat east. In NED and body frame::

    v_c^n = V_c [cos beta_c, sin beta_c]
    u_c = V_c cos(beta_c - psi),   v_c = V_c sin(beta_c - psi)

A current is not a force: the hull must use the relative velocity ``nu_r = nu - nu_c``
in its hydrodynamic (damping, Coriolis) terms, and for an irrotational current
``nu_c_dot = [r v_c, -r u_c, 0]``. So :meth:`GaussMarkovCurrent.forces_body` returns
zeros and :meth:`GaussMarkovCurrent.current_ned` gives the velocity to the dynamics.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def gauss_markov_coefficients(mu: float, sigma: float, h_s: float) -> tuple[float, float]:
    """``(phi, q)`` of the exact step ``x_{k+1} = phi x_k + q xi_k`` of ``x_dot + mu x = w``.

    ``phi = exp(-mu h)``, ``q = sigma sqrt((1 - exp(-2 mu h)) / (2 mu))``; for ``mu = 0``
    ``q = sigma sqrt(h)`` (the limit). ``-expm1(-2 mu h)`` keeps ``q`` accurate for small
    ``mu h``.
    """
    if mu < 0.0:
        raise ValueError(f"mu must be >= 0, got {mu}")
    if h_s < 0.0:
        raise ValueError(f"step must be >= 0, got {h_s}")
    if mu == 0.0:
        return 1.0, sigma * math.sqrt(h_s)
    return math.exp(-mu * h_s), sigma * math.sqrt(-math.expm1(-2.0 * mu * h_s) / (2.0 * mu))


class GaussMarkov:
    """One first-order Gauss-Markov state ``x`` (see the module docstring), with optional
    clamping ``lo <= x <= hi``. The random numbers come from the generator passed to
    :meth:`step`, so several processes can share one seeded stream in a fixed order."""

    __slots__ = ("mu", "sigma", "x", "lo", "hi", "_h", "_phi", "_q")

    def __init__(self, mu: float, sigma: float, x0: float = 0.0,
                 lo: float = -math.inf, hi: float = math.inf) -> None:
        if not (mu >= 0.0 and math.isfinite(mu)):
            raise ValueError(f"mu must be a finite number >= 0, got {mu}")
        if not (sigma >= 0.0 and math.isfinite(sigma)):
            raise ValueError(f"sigma must be a finite number >= 0, got {sigma}")
        if lo > hi:
            raise ValueError(f"lower clamp {lo} above upper clamp {hi}")
        self.mu = float(mu)
        self.sigma = float(sigma)
        self.lo = float(lo)
        self.hi = float(hi)
        self.x = min(max(float(x0), self.lo), self.hi)
        self._h = -1.0
        self._phi = 1.0
        self._q = 0.0

    @property
    def stationary_std(self) -> float:
        """``sigma / sqrt(2 mu)`` (unclamped); ``inf`` for a random walk with noise."""
        if self.mu == 0.0:
            return math.inf if self.sigma > 0.0 else 0.0
        return self.sigma / math.sqrt(2.0 * self.mu)

    def step(self, h_s: float, xi: float) -> float:
        """Advance by ``h_s`` with the standard normal draw ``xi``; returns the new state."""
        if h_s != self._h:
            self._phi, self._q = gauss_markov_coefficients(self.mu, self.sigma, h_s)
            self._h = h_s
        x = self._phi * self.x + self._q * xi
        self.x = min(max(x, self.lo), self.hi)
        return self.x


def _check_dt(dt_s: float) -> None:
    if not (dt_s >= 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"advance step dt_s must be a finite number >= 0, got {dt_s}")


class GaussMarkovCurrent:
    """Gauss-Markov ocean current (speed clamped, direction free), seeded.

    Parameters (SI; angles in rad, from north, clockwise):
      mean_speed_mps      mean speed ``V_mean`` [m/s]; the process starts there.
      sigma_speed         noise intensity of the speed process [m/s / sqrt(s)]; the
                          stationary std is ``sigma_speed / sqrt(2 mu_speed)``.
      mu_speed            inverse correlation time of the speed [1/s] (``0``: random walk,
                          needs a finite ``speed_max_mps`` when ``sigma_speed > 0``).
      speed_min_mps, speed_max_mps   clamp on ``V_c``; ``0 <= min <= mean <= max``.
      mean_direction_rad  mean direction the current flows TOWARDS; the process starts there.
      sigma_direction     noise intensity of the direction [rad / sqrt(s)].
      mu_direction        inverse correlation time of the direction [1/s].
      seed                seed of the component's own ``numpy.random.Generator``.

    Every :meth:`advance` draws exactly two standard normals (speed, then direction), so
    the stream layout does not depend on the parameters.
    """

    def __init__(self, mean_speed_mps: float = 0.0, sigma_speed: float = 0.0, mu_speed: float = 0.0,
                 speed_min_mps: float = 0.0, speed_max_mps: float = math.inf,
                 mean_direction_rad: float = 0.0, sigma_direction: float = 0.0,
                 mu_direction: float = 0.0, seed: int = 0) -> None:
        if not (speed_min_mps >= 0.0):
            raise ValueError(f"speed_min_mps must be >= 0, got {speed_min_mps}")
        if not (speed_min_mps <= mean_speed_mps <= speed_max_mps):
            raise ValueError(
                f"need speed_min_mps <= mean_speed_mps <= speed_max_mps, got "
                f"{speed_min_mps} <= {mean_speed_mps} <= {speed_max_mps}")
        if mu_speed == 0.0 and sigma_speed > 0.0 and not math.isfinite(speed_max_mps):
            raise ValueError("a random-walk speed (mu_speed = 0, sigma_speed > 0) needs a finite speed_max_mps")
        if not math.isfinite(mean_direction_rad):
            raise ValueError(f"mean_direction_rad must be finite, got {mean_direction_rad}")
        self.mean_speed_mps = float(mean_speed_mps)
        self.mean_direction_rad = float(mean_direction_rad)
        self.speed_min_mps = float(speed_min_mps)
        self.speed_max_mps = float(speed_max_mps)
        # States are deviations from the mean; the clamp is moved accordingly.
        self._speed = GaussMarkov(mu_speed, sigma_speed, 0.0,
                                  speed_min_mps - mean_speed_mps, speed_max_mps - mean_speed_mps)
        self._direction = GaussMarkov(mu_direction, sigma_direction, 0.0)
        self._rng = np.random.default_rng(seed)

    # -- state -------------------------------------------------------------------------
    @property
    def speed_mps(self) -> float:
        """Current speed ``V_c`` [m/s], within ``[speed_min_mps, speed_max_mps]``."""
        return self.mean_speed_mps + self._speed.x

    @property
    def direction_rad(self) -> float:
        """Direction the current flows towards, wrapped to ``(-pi, pi]`` [rad]."""
        a = math.remainder(self.mean_direction_rad + self._direction.x, 2.0 * math.pi)
        return math.pi if a == -math.pi else a

    @property
    def speed_stationary_std(self) -> float:
        """Unclamped stationary std of the speed, ``sigma_speed / sqrt(2 mu_speed)`` [m/s]."""
        return self._speed.stationary_std

    def velocity_ned(self) -> tuple[float, float]:
        """``(v_c_north, v_c_east)`` [m/s] = ``V_c (cos beta_c, sin beta_c)``."""
        v = self.speed_mps
        b = self.mean_direction_rad + self._direction.x
        return (v * math.cos(b), v * math.sin(b))

    def velocity_body(self, psi_rad: float) -> tuple[float, float]:
        """``(u_c, v_c)`` [m/s] = ``V_c (cos(beta_c - psi), sin(beta_c - psi))``."""
        v = self.speed_mps
        a = self.mean_direction_rad + self._direction.x - psi_rad
        return (v * math.cos(a), v * math.sin(a))

    # -- Environment protocol -------------------------------------------------------------
    def current_ned(self, t_s: float) -> tuple[float, float]:
        """The current velocity in NED ``(north, east)`` [m/s], held between advances."""
        return self.velocity_ned()

    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        """Zero: a current acts through the relative velocity, not as a force."""
        return (0.0, 0.0, 0.0)

    def advance(self, t_s: float, dt_s: float) -> None:
        """Exact Gauss-Markov step of speed and direction from ``t_s`` to ``t_s + dt_s``."""
        _check_dt(dt_s)
        xi_v = self._rng.standard_normal()
        xi_b = self._rng.standard_normal()
        if dt_s == 0.0:
            return
        self._speed.step(dt_s, xi_v)
        self._direction.step(dt_s, xi_b)

    def bound(self) -> tuple[float, float, float]:
        """Zero: no force (the current's effect goes through the hull's damping)."""
        return (0.0, 0.0, 0.0)
