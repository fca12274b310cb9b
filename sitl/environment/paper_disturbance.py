"""The time-varying ocean disturbances of the paper, eq (52), as body-frame forces."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from core.native import python_class


@python_class
@dataclass(frozen=True, slots=True)
class PaperDisturbance:
    """``d_u = 1 + 1.5 sin(0.2t) + 0.5 cos(0.5t)``, ``d_v = 1 + 1.2 sin(0.1t) + 0.1 cos(0.4t)``,
    ``d_r = 1 + 1.3 sin(0.5t) + 0.2 cos(0.3t)`` (N, N, N m), scaled by ``gain``."""

    gain: float = 1.0
    #: the last ``[t_s, forces]``: the forces are a function of time only, and RK4's two
    #: midpoint stages (and often a step's end and the next step's start) share their time
    _last: list = field(default_factory=lambda: [None, None], init=False, repr=False, compare=False)

    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        last = self._last
        if last[0] == t_s:
            return last[1]
        g = self.gain
        sin, cos = math.sin, math.cos
        forces = (
            g * (1.0 + 1.5 * sin(0.2 * t_s) + 0.5 * cos(0.5 * t_s)),
            g * (1.0 + 1.2 * sin(0.1 * t_s) + 0.1 * cos(0.4 * t_s)),
            g * (1.0 + 1.3 * sin(0.5 * t_s) + 0.2 * cos(0.3 * t_s)),
        )
        last[0] = t_s
        last[1] = forces
        return forces

    def advance(self, t_s: float, dt_s: float) -> None:
        pass

    def bound(self) -> tuple[float, float, float]:
        """``sup |d_i|`` over time: the triangle bound ``1 + |a| + |b|``, times ``gain``."""
        g = abs(self.gain)
        return (3.0 * g, 2.3 * g, 2.5 * g)
