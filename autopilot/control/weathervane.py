"""The flow the boat must point into at rest, as the controller's own observer sees it.

The velocity observer (``velocity_observer``) runs the nominal model on the velocity over
ground; in a current the hull's damping acts on the velocity relative to the water, and the
wind adds its force, so the observer's lumped accelerations ``w_hat`` carry the environment's
force in the body frame: ``F_u = m11 w_u``, ``F_v = m22 w_v`` (the pivot-point sway row has
no yaw moment in it). Each axis is read as the *equivalent current*: the water velocity
``c`` whose drag change ``D(u) - D(u - c)`` (the nominal linear plus quadratic damping of
that axis) is ``F``. Turned to NED with the heading, a current alone gives its own velocity
whatever the heading (the anisotropy of the hull's drag is divided out), and a wind adds
the current that would push as it does. The estimate is low-passed in NED (``tau_s``); the
bow points into it (``upstream``). Below ``calm_mps`` the heading is free: the estimate is
blended with the heading at rest's first step (no turn for nothing).

Why the loop converges: the boat's heading follows ``upstream`` (the yaw law's heading
channel, fast), and ``upstream`` follows the estimate (slow). For a current alone the
estimate does not depend on the heading, so the slow loop is a stable first-order lag onto
it. Wherever the estimate does depend on the heading (wind, model error), write
``upstream = psi - a (psi - chi)`` near the zero-sway heading ``chi`` (where the
environment's force is along the bow, ``F_v = 0``, the estimate points along the bow):
the slow loop is ``chi_f_dot = -a (chi_f - chi) / tau_s``, stable for any ``a > 0``, i.e.
whenever the sway force turns the estimate the right way, which it does for every hull and
windage with sway drag of the right sign. The equilibrium is the zero-sway heading itself,
where thrust along the bow alone holds the boat: the weathervane direction.
While the boat turns, the current also enters the observer through the rotation of the
body frame (``r v_c``, ``r u_c``) and the Coriolis terms, which the reading above does not
divide out: the controller weights each reading by ``1/(1 + (r/r_w)^2)``.
Pure numbers: no clock, no I/O (docs/station_keeping.md, "asmc_extended at rest").
"""

from __future__ import annotations

import math


def drag(d: float, q: float, x: float) -> float:
    """One axis' nominal damping force ``d x + q |x| x`` [N]."""
    return d * x + q * abs(x) * x


def drag_inverse(d: float, q: float, f: float) -> float:
    """The velocity whose ``drag`` is ``f`` (``d, q >= 0``, not both 0) [m/s]."""
    if q > 0.0:
        return math.copysign((math.sqrt(d * d + 4.0 * q * abs(f)) - d) / (2.0 * q), f)
    return f / d if d > 0.0 else 0.0


def equivalent_current(d: float, q: float, speed: float, force: float) -> float:
    """The water velocity ``c`` along one body axis with ``D(speed) - D(speed - c) = force``."""
    return speed - drag_inverse(d, q, drag(d, q, speed) - force)


class Weathervane:
    """The equivalent flow in NED [m/s], low-passed; ``upstream`` the bow's direction into it."""

    def __init__(self, tau_s: float, calm_mps: float) -> None:
        self.tau_s = float(tau_s)
        self.calm_mps = float(calm_mps)
        self.flow_ned = (0.0, 0.0)
        self.started = False

    def reset(self) -> None:
        self.flow_ned = (0.0, 0.0)
        self.started = False

    def update(self, dt_s: float, psi_rad: float, c_u: float, c_v: float, weight: float = 1.0) -> None:
        """One step with the body-frame equivalent current ``(c_u, c_v)`` at heading ``psi``,
        its filter gain scaled by ``weight`` in [0, 1] (how far the reading is to be trusted)."""
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        n, e = c_u * c - c_v * s, c_u * s + c_v * c
        if not (math.isfinite(n) and math.isfinite(e)):
            return
        if not self.started:
            self.flow_ned, self.started = (n, e), True
            return
        k = weight * min(1.0, dt_s / self.tau_s)
        fn, fe = self.flow_ned
        self.flow_ned = (fn + k * (n - fn), fe + k * (e - fe))

    def upstream(self, psi_rest_rad: float) -> tuple[float, float]:
        """The unit vector (NED) the bow points along at rest: into the flow, blended with the
        heading ``psi_rest_rad`` the rest began with as the flow falls below ``calm_mps``."""
        fn, fe = self.flow_ned
        k = self.calm_mps
        n, e = -fn + k * math.cos(psi_rest_rad), -fe + k * math.sin(psi_rest_rad)
        norm = math.hypot(n, e)
        return (n / norm, e / norm) if norm > 0.0 else (math.cos(psi_rest_rad), math.sin(psi_rest_rad))
