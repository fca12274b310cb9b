"""The auxiliary anti-saturation systems of eqs (20), (32) (Chen, Ge, Ren 2011, ref. [43]).

With errata rows 2 and 3 resolved:

    zeta_dot = -K zeta - (|s dtau| + dtau^2/2) zeta / zeta^2 + dtau     for |zeta| >= sigma
    zeta_dot = -K zeta + dtau                                              for |zeta| <  sigma

where ``dtau = tau - tau_c`` (saturated minus commanded). The second line is the
*start rule* (``dead_zone_rule="leak"``): as printed (``"paper"``, ``zeta_dot = 0``), a
state starting at 0 never leaves the dead zone and the system never acts.

In continuous time, while ``dtau != 0`` the outer dynamics always point into the dead zone
(``zeta zeta_dot = -K zeta^2 - |s dtau| - dtau^2/2 + dtau zeta < 0`` for ``K > 1/2``), and
the start rule points out of it: the state slides on ``|zeta| = sigma`` with the sign of
``dtau``. The discrete step below reproduces that: each branch is integrated exactly with
its coefficient frozen over the period (the ``1/zeta^2`` term is far too stiff for explicit
Euler), and a step that would cross the boundary while saturated stops on it. Without
saturation (``dtau = 0``) the state decays as ``exp(-K t)``.
"""

from __future__ import annotations

import math

_FLUSH = 1e-30  # a decayed state below this is exactly zero (no subnormal tails)


def auxiliary_step(
    zeta: float, s: float, dtau: float, k: float, sigma: float, dt_s: float, dead_zone_rule: str = "leak"
) -> float:
    """Advance ``zeta`` by one control period ``dt_s``."""
    if abs(zeta) >= sigma:
        c = abs(s * dtau) + 0.5 * dtau * dtau
        rate = k + c / (zeta * zeta)
        ss = dtau / rate
        nxt = ss + (zeta - ss) * math.exp(-rate * dt_s)
        if dtau != 0.0 and (abs(nxt) < sigma or nxt * zeta < 0.0):
            return math.copysign(sigma, dtau)
        return nxt if abs(nxt) > _FLUSH else 0.0
    if dead_zone_rule == "paper":
        return zeta
    if k > 0.0:
        ss = dtau / k
        nxt = ss + (zeta - ss) * math.exp(-k * dt_s)
    else:
        nxt = zeta + dtau * dt_s
    if abs(nxt) > sigma and dtau != 0.0:
        return math.copysign(sigma, nxt)
    return nxt if abs(nxt) > _FLUSH else 0.0
