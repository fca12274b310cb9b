"""Thrust allocation: generalised forces ``(tau_u, tau_r)`` -> ESC RawCommand values.

The inverse of ``sitl.thrusters`` (same ``ThrusterSpec``): a pure core, no I/O, no clock.

Geometry (fixed propellers pointing along body +x, y positive starboard)::

    tau_u = sum T_i          [N]
    tau_r = -sum y_i T_i     [N m], positive turning to starboard

written ``tau = B T`` with ``B = [[1, ..., 1], [-y_1, ..., -y_n]]``. The allocator uses
``T = P tau`` with ``P = B^T (B B^T)^-1`` (for two thrusters ``P = B^-1``: the exact
inverse; for ``n > 2`` the minimum-norm family, which is a conservative subset of what the
thrusters could do). Each ``T_i`` must lie in ``[T_min_i, T_max_i]`` with
``T_max = k_pos n_max^2`` and ``T_min = -k_neg n_min^2`` (weaker reverse is a smaller
``|T_min|``). For two thrusters at ``y = -l, +l`` this is
``T_port = (tau_u + tau_r / l) / 2``, ``T_stbd = (tau_u - tau_r / l) / 2``, and the
feasible set in the ``(tau_u, tau_r)`` plane is a parallelogram.

Priority rule when a demand cannot be realised (steering priority, as ArduPilot Rover's
throttle/steering mixing): the yaw moment is kept and the surge force is moved to the
nearest surge the thrusters can realise together with that yaw moment (normally a
reduction; where a large yaw moment forces a differential with one propeller at its limit,
"nearest" can mean a nonzero surge even for a zero demand, e.g. the Otter at full yaw
moment has ``tau_u = T_max - |T_min| = +52.8 N``). If the yaw moment alone is outside the
range the thrusters can produce at any surge, it is clipped (scaled, keeping its sign) to
the largest feasible one and then surge is handled as above.

Thrust -> command (steady-state inverse of the thrust curve and of the ESC mapping)::

    n = +sqrt(T / k_pos)  (T > 0),   n = -sqrt(-T / k_neg)  (T < 0)
    c = round(8191 n / n_max) (n >= 0),  c = round(8191 n / |n_min|) (n < 0), |c| <= 8191

Deadband compensation: a demanded thrust with ``|T| > zero_thrust_N`` whose command would
fall inside the ESC deadband (``|c| <= deadband_raw``) is sent as
``sign(T) (deadband_raw + 1)``: the smallest command that spins the propeller, so a small
demand gives a small thrust, not none (it overshoots by at most the deadband-edge thrust
``k (deadband_raw + 1)^2 / 8191^2 n_lim^2``: 0.048 N on the Otter with a 2 % deadband).
``|T| <= zero_thrust_N`` is sent as 0.

Non-finite demands (NaN, inf) give an all-zero command (``limited`` True): a non-finite
value never leaves the allocator. The achieved forces in the result are those of the
quantised commands at steady state (what the boat will get once the propellers settle).
"""

from __future__ import annotations

from core.native import python_class

import math
from dataclasses import dataclass
from typing import Any, Sequence

from core.interface import ForceBox
from core.thrusters import RAW_MAX, ThrusterSpec, esc_speed_cmd, generalised_forces, thrust_curve

_TOL = 1e-9


@python_class
@dataclass(frozen=True, slots=True)
class AllocationResult:
    """One allocation. ``raw`` ints in [-8191, 8191]; ``thrust_N`` the steady-state thrusts
    of those commands; ``achieved_*`` their generalised forces; ``limited`` True when the
    demand had to be changed to be feasible (or was non-finite); deadband compensation and
    int14 quantisation alone do not set it."""

    raw: tuple[int, ...]
    thrust_N: tuple[float, ...]
    achieved_tau_u_N: float
    achieved_tau_r_Nm: float
    limited: bool


def thrust_to_raw(spec: ThrusterSpec, thrust_N: float, zero_thrust_N: float = 1e-6) -> int:
    """Steady-state inverse of the thrust curve and ESC mapping, deadband compensated.

    See the module docstring for the formulas. Non-finite thrust -> 0. The thrust is first
    clipped to ``[T_min, T_max]``.
    """
    return _thrust_to_raw(float(thrust_N), zero_thrust_N, spec.thrust_min_N, spec.thrust_max_N, spec.k_pos,
                          spec.k_neg, spec.n_max_radps, -spec.n_min_radps, spec.deadband_raw)


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


class TwinThrusterAllocator:
    """Allocate ``(tau_u_N, tau_r_Nm)`` to fixed forward-pointing thrusters.

    Exact for two thrusters at different lateral positions (the twin-propeller USV);
    ``n > 2`` thrusters are accepted and allocated in the minimum-norm family ``T = P tau``
    (see module docstring). The thrusters must not all be at the same ``y`` (no yaw
    moment could be made).
    """

    def __init__(self, specs: Sequence[ThrusterSpec], zero_thrust_N: float = 1e-6) -> None:
        self.specs = tuple(specs)
        n = len(self.specs)
        if n < 2:
            raise ValueError(f"allocation needs at least 2 thrusters, got {n}")
        ys = [s.y_m for s in self.specs]
        sy = sum(ys)
        syy = sum(y * y for y in ys)
        det = n * syy - sy * sy  # det(B B^T), B B^T = [[n, -sy], [-sy, syy]]
        if det <= 1e-12 * max(1.0, syy) * n:
            raise ValueError("thrusters all at the same lateral position y_m: no yaw moment possible")
        # (B B^T)^-1 = [[syy, sy], [sy, n]] / det ; P = B^T (B B^T)^-1, row i = (1, -y_i) (B B^T)^-1
        self._a = tuple((syy - y * sy) / det for y in ys)     # dT_i / dtau_u  [1]
        self._b = tuple((sy - y * n) / det for y in ys)       # dT_i / dtau_r  [1/m]
        self._lo = tuple(s.thrust_min_N for s in self.specs)
        self._hi = tuple(s.thrust_max_N for s in self.specs)
        self.zero_thrust_N = float(zero_thrust_N)
        self._r_range = self._yaw_range()
        # The twin-propeller fast path of allocate(): the same arithmetic as the generic
        # code (surge_range_N, thrust_to_raw, steady_thrust_from_raw, generalised_forces),
        # unrolled for two thrusters with the per-thruster constants read once here.
        # Not taken when a thruster's surge coefficient vanishes (a thruster at y = 0).
        self._twin: tuple | None = None
        if n == 2 and all(abs(a) >= 1e-12 for a in self._a):
            self._twin = tuple(
                (a, b, lo, hi, s.k_pos, s.k_neg, s.n_max_radps, -s.n_min_radps, s.deadband_raw, s.y_m)
                for a, b, lo, hi, s in zip(self._a, self._b, self._lo, self._hi, self.specs)
            )

    # -- feasible set -------------------------------------------------------------------
    def thrusts_for(self, tau_u_N: float, tau_r_Nm: float) -> tuple[float, ...]:
        """Unclipped ``T = P tau`` [N]."""
        return tuple(a * tau_u_N + b * tau_r_Nm for a, b in zip(self._a, self._b))

    def is_feasible(self, tau_u_N: float, tau_r_Nm: float, tol_N: float = 1e-6) -> bool:
        """Whether ``(tau_u, tau_r)`` needs no thruster beyond its limits (within ``tol_N``)."""
        if not (math.isfinite(tau_u_N) and math.isfinite(tau_r_Nm)):
            return False
        return all(lo - tol_N <= t <= hi + tol_N
                   for t, lo, hi in zip(self.thrusts_for(tau_u_N, tau_r_Nm), self._lo, self._hi))

    def surge_range_N(self, tau_r_Nm: float) -> tuple[float, float] | None:
        """Interval of surge forces realisable together with ``tau_r_Nm``; None if empty."""
        lo, hi = -math.inf, math.inf
        for a, b, tlo, thi in zip(self._a, self._b, self._lo, self._hi):
            rem_lo = tlo - b * tau_r_Nm
            rem_hi = thi - b * tau_r_Nm
            if abs(a) < 1e-12:
                if rem_lo > _TOL * (1 + abs(rem_lo)) or rem_hi < -_TOL * (1 + abs(rem_hi)):
                    return None
                continue
            u1, u2 = rem_lo / a, rem_hi / a
            if u1 > u2:
                u1, u2 = u2, u1
            lo, hi = max(lo, u1), min(hi, u2)
        if lo > hi + _TOL * (1.0 + abs(lo) + abs(hi)):
            return None
        if lo > hi:  # rounding at a vertex
            lo = hi = 0.5 * (lo + hi)
        return lo, hi

    def _yaw_range(self) -> tuple[float, float]:
        """Min and max ``tau_r`` over the feasible polygon (vertex enumeration)."""
        lines = []  # a u + b r = c
        for a, b, tlo, thi in zip(self._a, self._b, self._lo, self._hi):
            lines.append((a, b, tlo))
            lines.append((a, b, thi))
        rs = []
        for i in range(len(lines)):
            a1, b1, c1 = lines[i]
            for j in range(i + 1, len(lines)):
                a2, b2, c2 = lines[j]
                d = a1 * b2 - a2 * b1
                if abs(d) < 1e-12:
                    continue
                u = (c1 * b2 - c2 * b1) / d
                r = (a1 * c2 - a2 * c1) / d
                if self.is_feasible(u, r, tol_N=1e-7 * (1.0 + max(self._hi) - min(self._lo))):
                    rs.append(r)
        return min(rs), max(rs)

    def yaw_range_Nm(self) -> tuple[float, float]:
        """Smallest and largest yaw moment realisable at any surge [N m]."""
        return self._r_range

    def max_forces(self) -> ForceBox:
        """The per-axis achievable extremes: ``tau_u`` range at zero yaw moment, ``tau_r``
        range at any surge. Not every point of this box is feasible (its corners are not,
        the feasible set is a parallelogram); see ``is_feasible`` and ``inscribed_box``."""
        u = self.surge_range_N(0.0)
        assert u is not None  # zero is feasible: T_min < 0 < T_max
        return ForceBox(u[0], u[1], self._r_range[0], self._r_range[1])

    def inscribed_box(self, tau_r_abs_Nm: float) -> ForceBox:
        """The widest surge range ``[u_lo, u_hi]`` such that every point of
        ``[u_lo, u_hi] x [-tau_r_abs, tau_r_abs]`` is feasible (a box for eq (2) that the
        thrusters can always realise). Raises ValueError if ``tau_r_abs`` is too large."""
        r = abs(float(tau_r_abs_Nm))
        if not (r > 0.0 and r <= min(-self._r_range[0], self._r_range[1])):
            raise ValueError(f"tau_r_abs_Nm must be in (0, {min(-self._r_range[0], self._r_range[1]):.6g}]")
        # the feasible set is convex: the box is feasible iff both yaw edges are
        a = self.surge_range_N(r)
        b = self.surge_range_N(-r)
        if a is None or b is None or max(a[0], b[0]) >= min(a[1], b[1]):
            raise ValueError(f"no box with a surge range at |tau_r| = {r:.6g} N m")
        return ForceBox(max(a[0], b[0]), min(a[1], b[1]), -r, r)

    # -- allocation ---------------------------------------------------------------------
    def _result(self, raw: Sequence[int], limited: bool) -> AllocationResult:
        thrust = tuple(s.steady_thrust_from_raw(c) for s, c in zip(self.specs, raw))
        tu, tr = generalised_forces(thrust, self.specs)
        return AllocationResult(tuple(int(c) for c in raw), thrust, tu, tr, limited)

    def allocate(self, tau_u_N: Any, tau_r_Nm: Any) -> AllocationResult:
        """Commands realising ``(tau_u_N, tau_r_Nm)``, or the prioritised feasible
        substitute (yaw kept, surge moved; see module docstring). Anything but two finite
        numbers gives zero thrust, ``limited`` (typed ``Any``: the compiled build too)."""
        try:
            u = float(tau_u_N)
            r = float(tau_r_Nm)
        except (TypeError, ValueError):
            return self._result([0] * len(self.specs), True)
        if not (math.isfinite(u) and math.isfinite(r)):
            return self._result([0] * len(self.specs), True)
        if self._twin is not None:
            return AllocationResult(*self._allocate_twin(u, r))
        r_lo, r_hi = self._r_range
        r_kept = _clip(r, r_lo, r_hi)
        rng = self.surge_range_N(r_kept)
        if rng is None:  # only by rounding at the extreme yaw moment
            r_kept = r_hi if r_kept > 0 else r_lo
            rng = self.surge_range_N(r_kept) or (0.0, 0.0)
        u_kept = _clip(u, rng[0], rng[1])
        scale = 1.0 + abs(u) + abs(r)
        limited = abs(u_kept - u) > _TOL * scale or abs(r_kept - r) > _TOL * scale
        thrusts = [_clip(t, lo, hi) for t, lo, hi in zip(self.thrusts_for(u_kept, r_kept), self._lo, self._hi)]
        raw = [thrust_to_raw(s, t, self.zero_thrust_N) for s, t in zip(self.specs, thrusts)]
        return self._result(raw, limited)

    def raw_and_surge(self, tau_u_N: Any, tau_r_Nm: Any) -> tuple[tuple[int, ...], float]:
        """``allocate``'s ``raw`` and ``achieved_tau_u_N`` (the control step's command and the
        surge it realises), without building the result for two thrusters."""
        if (self._twin is not None and type(tau_u_N) is float and type(tau_r_Nm) is float
                and math.isfinite(tau_u_N) and math.isfinite(tau_r_Nm)):
            res = self._allocate_twin(tau_u_N, tau_r_Nm)
            return res[0], res[2]
        full = self.allocate(tau_u_N, tau_r_Nm)
        return full.raw, full.achieved_tau_u_N

    def _allocate_twin(self, u: float, r: float) -> tuple[tuple[int, ...], tuple[float, ...], float, float, bool]:
        """``allocate`` for two thrusters with finite ``u, r``: the generic code unrolled,
        operation for operation (so bit for bit the same result; the tests compare): the
        fields of its ``AllocationResult``."""
        twin = self._twin
        assert twin is not None   # allocate() takes this path only for two thrusters
        (a0, b0, lo0, hi0, kp0, kn0, nx0, nn0, db0, y0), (a1, b1, lo1, hi1, kp1, kn1, nx1, nn1, db1, y1) = twin
        r_lo, r_hi = self._r_range
        r_kept = r_lo if r < r_lo else (r_hi if r > r_hi else r)
        # surge_range_N(r_kept)
        rem_lo, rem_hi = lo0 - b0 * r_kept, hi0 - b0 * r_kept
        u1, u2 = rem_lo / a0, rem_hi / a0
        if u1 > u2:
            u1, u2 = u2, u1
        s_lo, s_hi = u1, u2
        rem_lo, rem_hi = lo1 - b1 * r_kept, hi1 - b1 * r_kept
        u1, u2 = rem_lo / a1, rem_hi / a1
        if u1 > u2:
            u1, u2 = u2, u1
        s_lo, s_hi = max(s_lo, u1), min(s_hi, u2)
        if s_lo > s_hi + _TOL * (1.0 + abs(s_lo) + abs(s_hi)):
            # only by rounding at the extreme yaw moment: the generic code's fallback
            r_kept = r_hi if r_kept > 0 else r_lo
            s_lo, s_hi = self.surge_range_N(r_kept) or (0.0, 0.0)
        elif s_lo > s_hi:  # rounding at a vertex
            s_lo = s_hi = 0.5 * (s_lo + s_hi)
        u_kept = s_lo if u < s_lo else (s_hi if u > s_hi else u)
        scale = 1.0 + abs(u) + abs(r)
        limited = abs(u_kept - u) > _TOL * scale or abs(r_kept - r) > _TOL * scale
        # thrusts_for + clip, thrust_to_raw
        zero = self.zero_thrust_N
        t = a0 * u_kept + b0 * r_kept
        t = lo0 if t < lo0 else (hi0 if t > hi0 else t)
        c0 = _thrust_to_raw(t, zero, lo0, hi0, kp0, kn0, nx0, nn0, db0)
        t = a1 * u_kept + b1 * r_kept
        t = lo1 if t < lo1 else (hi1 if t > hi1 else t)
        c1 = _thrust_to_raw(t, zero, lo1, hi1, kp1, kn1, nx1, nn1, db1)
        # _result: steady-state thrusts and their generalised forces
        t0 = thrust_curve(esc_speed_cmd(c0, nx0, nn0, db0), kp0, kn0)
        t1 = thrust_curve(esc_speed_cmd(c1, nx1, nn1, db1), kp1, kn1)
        tau_u = 0.0 + t0 + t1
        tau_r = 0.0 - y0 * t0 - y1 * t1
        return (c0, c1), (t0, t1), tau_u, tau_r, limited


def _thrust_to_raw(t: float, zero_thrust_N: float, t_min: float, t_max: float, k_pos: float,
                   k_neg: float, n_max: float, n_min_abs: float, deadband_raw: int) -> int:
    """:func:`thrust_to_raw` with the spec's figures passed in (the twin fast path holds them)."""
    if not math.isfinite(t) or abs(t) <= zero_thrust_N:
        return 0
    t = min(t_max, max(t_min, t))
    if t > 0.0:
        c = round(RAW_MAX * math.sqrt(t / k_pos) / n_max)
    else:
        c = -round(RAW_MAX * math.sqrt(-t / k_neg) / n_min_abs)
    c = max(-RAW_MAX, min(RAW_MAX, int(c)))
    edge = deadband_raw + 1
    if abs(c) < edge:
        c = edge if t > 0.0 else -edge
    return c


