"""Reference trajectories: smooth, time-parameterised, with the derivatives the laws need.

A trajectory is anything with ``sample(t_s) -> Reference`` (position, velocity,
acceleration and jerk, NED frame); missions become such references in ``mission.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from core.interface import Reference
from core.native import python_class


class Trajectory(Protocol):
    def sample(self, t_s: float) -> Reference:
        ...


@python_class
@dataclass(frozen=True, slots=True)
class Circle:
    """``p(t) = c + R (cos phi, sin phi)``, ``phi = phi0 + omega t`` (NED; ``omega > 0``
    turns clockwise seen from above, i.e. north towards east)."""

    radius_m: float
    omega_radps: float
    centre_x_m: float = 0.0
    centre_y_m: float = 0.0
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (self.radius_m > 0.0 and math.isfinite(self.radius_m)):
            raise ValueError("circle: radius_m must be a finite number > 0")
        if not math.isfinite(self.omega_radps) or self.omega_radps == 0.0:
            raise ValueError("circle: omega_radps must be finite and non-zero")

    @classmethod
    def from_speed(cls, radius_m: float, speed_mps: float, clockwise: bool = True,
                   centre_x_m: float = 0.0, centre_y_m: float = 0.0, phase_rad: float = 0.0) -> "Circle":
        """A circle run at ``speed_mps`` in the given direction."""
        w = speed_mps / radius_m
        return cls(radius_m, w if clockwise else -w, centre_x_m, centre_y_m, phase_rad)

    @property
    def speed_mps(self) -> float:
        return abs(self.omega_radps) * self.radius_m

    def sample(self, t_s: float) -> Reference:
        w = self.omega_radps
        phi = self.phase_rad + w * t_s
        c = math.cos(phi)
        s = math.sin(phi)
        rad = self.radius_m
        return Reference(
            self.centre_x_m + rad * c, self.centre_y_m + rad * s,
            -rad * w * s, rad * w * c,
            -rad * w * w * c, -rad * w * w * s,
            rad * w * w * w * s, -rad * w * w * w * c,
        )


def paper_circle() -> Circle:
    """Section 5: ``x_d = 300 sin(0.03 t)``, ``y_d = 300 cos(0.03 t)`` (9 m/s, anticlockwise)."""
    return Circle(radius_m=300.0, omega_radps=-0.03, phase_rad=math.pi / 2.0)


@python_class
@dataclass(frozen=True, slots=True)
class StraightLine:
    """Constant-velocity reference ``p(t) = p0 + v t``."""

    x0_m: float
    y0_m: float
    vx_mps: float
    vy_mps: float

    def sample(self, t_s: float) -> Reference:
        return Reference(self.x0_m + self.vx_mps * t_s, self.y0_m + self.vy_mps * t_s,
                         self.vx_mps, self.vy_mps, 0.0, 0.0)
