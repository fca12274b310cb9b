"""Station keeping an underactuated boat can do: a virtual mooring (HOLD).

The reference is the hold point ``H`` with the bow pointed at a virtual anchor ``A`` one
rope (``rope_m``) upstream of it (a small reference velocity towards ``A``), so the thrust,
the one force along the bow, meets the flow head on and the sway the boat cannot command
is left to the flow. The upstream direction is estimated, never given: the rope turns away
from the side the flow pushes the boat to (the drift while weathervaning), and a mean
surge force astern while holding (the steady thrust it needs) means the flow comes from
astern: the anchor goes behind the boat, which turns first. A large turn keeps one side.
Pure numbers: no clock, no I/O. The law and why it converges: docs/station_keeping.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.angles import wrap_pi
from core.fields import check_fields, spec
from core.interface import Reference


_QUARTER = 0.5 * math.pi


@dataclass(frozen=True, slots=True)
class MooringParams:
    """The virtual mooring's lengths, rates and thresholds (docs/station_keeping.md)."""

    rope_m: float = spec(3.0, "m", "Rope length R: the anchor is this far upstream of the hold point", gt=0.0)
    anchor_rate_per_s: float = spec(0.05, "1/s", "Anchor law: the rope turns at k (lateral error) / R", gt=0.0)
    hint_mps: float = spec(0.01, "m/s", "Reference speed towards the anchor (points the bow at it)", gt=0.0)
    flip_N: float = spec(5.0, "N", "A mean surge force this far astern: the flow is from astern, turn", gt=0.0)
    still_mps: float = spec(0.3, "m/s", "The mean surge force counts only while the boat is slower than this "
                            "over ground (holding, not braking)", gt=0.0)
    force_filter_s: float = spec(2.0, "s", "Time constant of the mean surge force", gt=0.0)
    flip_hold_s: float = spec(1.0, "s", "... held this long (the thrust keeps one sign at least this long)", ge=0.0)
    flip_lockout_s: float = spec(10.0, "s", "No second turn within this time of a turn", ge=0.0)

    def __post_init__(self) -> None:
        check_fields(self, "station keeping")


class VirtualMooring:
    """One hold at ``hold_xy`` entered with heading ``psi_rad``: ``step(dt_s, x_m, y_m,
    psi_rad, speed_mps, surge_N)`` (the measured position and heading, the speed over
    ground, the surge force the thrusters were last asked for) gives the reference of the
    next control step."""

    def __init__(self, hold_xy: tuple[float, float], psi_rad: float, params: MooringParams = MooringParams()) -> None:
        self.params = params
        self.hold_xy = (float(hold_xy[0]), float(hold_xy[1]))
        #: the upstream direction the rope points along (unit, NED); first guess: ahead
        self.upstream = (math.cos(psi_rad), math.sin(psi_rad))
        self.mean_surge_N = 0.0
        self.since_flip_s = math.inf
        self.astern_for_s = 0.0
        self.flips = 0
        #: the side a large turn goes (+1 starboard, -1 port), kept until the bow is within
        #: 90 degrees of the anchor (0: no large turn)
        self.turn_side = 0

    @property
    def anchor_xy(self) -> tuple[float, float]:
        R = self.params.rope_m
        return (self.hold_xy[0] + R * self.upstream[0], self.hold_xy[1] + R * self.upstream[1])

    def step(self, dt_s: float, x_m: float, y_m: float, psi_rad: float, speed_mps: float = 0.0,
             surge_N: float = 0.0, heading_rad: float = math.nan) -> Reference:
        """``heading_rad`` (finite): a fixed heading from the ground station: the rope points
        along it (no anchor law, no turn), and the reference carries it (``psi_rad``)."""
        if heading_rad == heading_rad:
            self.upstream = (math.cos(heading_rad), math.sin(heading_rad))
            return self._reference(x_m, y_m, psi_rad, heading_rad)
        p = self.params
        R = p.rope_m
        hx, hy = self.hold_xy
        ux, uy = self.upstream
        # 1. turn first: a mean surge force astern means the flow comes from astern
        if surge_N == surge_N and speed_mps < p.still_mps:
            self.mean_surge_N += min(1.0, dt_s / p.force_filter_s) * (surge_N - self.mean_surge_N)
        self.since_flip_s += dt_s
        self.astern_for_s = self.astern_for_s + dt_s if self.mean_surge_N < -p.flip_N else 0.0
        if self.astern_for_s >= p.flip_hold_s and self.since_flip_s >= p.flip_lockout_s:
            ux, uy = -ux, -uy
            self.flips += 1
            self.since_flip_s = self.astern_for_s = self.mean_surge_N = 0.0
        # 2. the anchor law: the rope turns away from the side the flow pushes the boat to
        ex, ey = x_m - hx, y_m - hy
        lateral = -uy * ex + ux * ey                # > 0: the boat is to the right of the rope
        turn = -dt_s * p.anchor_rate_per_s * lateral / R
        ux, uy = ux - turn * uy, uy + turn * ux
        norm = math.hypot(ux, uy)
        self.upstream = (ux / norm, uy / norm)
        return self._reference(x_m, y_m, psi_rad, math.nan)

    def _reference(self, x_m: float, y_m: float, psi_rad: float, heading_rad: float) -> Reference:
        p = self.params
        hx, hy = self.hold_xy
        # 3. the reference: the hold point, the bow pointed at the anchor
        ax, ay = self.anchor_xy
        dx, dy = ax - x_m, ay - y_m
        d = math.hypot(dx, dy)
        bearing = math.atan2(dy, dx) if d > 1e-9 else math.atan2(self.upstream[1], self.upstream[0])
        # 4. a large turn keeps one side: the bow is pointed at most 90 degrees off itself
        err = wrap_pi(bearing - psi_rad)
        if abs(err) <= _QUARTER:
            self.turn_side = 0
        else:
            if self.turn_side == 0:
                self.turn_side = 1 if err >= 0.0 else -1
            bearing = psi_rad + self.turn_side * _QUARTER
        h = p.hint_mps
        return Reference(hx, hy, h * math.cos(bearing), h * math.sin(bearing), 0.0, 0.0, psi_rad=heading_rad)
