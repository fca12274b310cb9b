"""RTL: return to launch, a straight path to the nearest rally point (MAV_MISSION_TYPE_RALLY,
as ArduPilot Rover), or, without one or when home is as near and ``RALLY_INCL_HOME``, to
``rtl_xy`` (home, the NED origin, by default).

The goal is chosen once, from where the boat is when RTL is entered (``rtl_target``), and
kept while in RTL. Needs navigation; a GCS-loss failsafe in RTL leaves the boat in RTL.
"""

from __future__ import annotations

import math

from .base import ModeInputs
from .goto import GoToMode


def rtl_target(position, rally_xy, home_xy, include_home: bool = False) -> tuple[float, float]:
    """The rally point nearest ``position``; ``home_xy`` without rally points or position, and
    with ``include_home`` (``RALLY_INCL_HOME``) when home is not farther than that rally point
    (ArduPilot's ``AP_Rally::calc_best_rally_or_home_location``: the rally point only when
    strictly nearer)."""
    if not rally_xy or position is None:
        return tuple(home_xy)

    def dist(p) -> float:
        return math.hypot(p[0] - position[0], p[1] - position[1])

    best = min(rally_xy, key=dist)
    if include_home and not dist(best) < dist(home_xy):
        return tuple(home_xy)
    return best


class RtlMode(GoToMode):
    name = "RTL"
    stays_on_gcs_loss = True

    def enter(self, vehicle, ctx) -> None:
        vehicle.rtl_goal = rtl_target(ctx.position, getattr(ctx, "rally_xy", ()), vehicle.rtl_xy,
                                      getattr(ctx, "rally_include_home", False))

    def goal(self, inputs: ModeInputs):
        return inputs.rtl_xy
