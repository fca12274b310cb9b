"""The boat the trials steer: the SITL's plant core (``sitl.dynamics.Hull`` behind the
ESCs and propellers of ``sitl.thrusters``), stepped as the SITL steps it, driven by
propeller speed commands.

``Boat`` is what a manoeuvre needs from a plant: a state, a clock, a step under two
propeller speed commands, and the thrust curve to choose those commands from. ``PlantBoat``
is the project's: each step the commands go to the ESCs as RawCommand values, the
propellers advance over the period, their thrusts become ``(tau_u, tau_r)`` and the hull
advances with them held (``sitl/runner.py`` does the same, with the commands from CAN).
"""

from __future__ import annotations

import math
from typing import Protocol, Sequence

from core.thrusters import RAW_MAX, ThrusterSpec, generalised_forces
from core.vessel import VesselModel
from sitl.dynamics import Hull
from sitl.environment import Calm, Environment
from sitl.thrusters import EscEmulator


class TrialError(ValueError):
    """A vessel or a request the trials cannot run (one line, exit 2)."""


def twin_thrusters(vessel: VesselModel) -> tuple[ThrusterSpec, ThrusterSpec]:
    """The vessel's (port, starboard) thrusters; a :class:`TrialError` unless it has
    exactly two, one each side."""
    th = vessel.thrusters
    if len(th) != 2 or not (th[0].y_m < 0.0 < th[1].y_m):
        raise TrialError(
            f"vessel {vessel.name}: the trials steer by differential thrust and need two thrusters, "
            f"port (y < 0) first and starboard (y > 0) second"
        )
    return th[0], th[1]


class Boat(Protocol):
    """A plant the manoeuvres can steer."""

    dt_s: float
    t_s: float
    thrusters: tuple[ThrusterSpec, ThrusterSpec]

    @property
    def state(self) -> Sequence[float]:
        """``[x_m, y_m, psi_rad, u_mps, v_mps, r_radps]`` (NED, body velocities)."""
        ...

    def step(self, n_port_radps: float, n_stbd_radps: float) -> None:
        """Advance ``dt_s`` with these propeller speed commands."""
        ...


def raw_command(spec: ThrusterSpec, n_radps: float) -> int:
    """The RawCommand value whose ESC speed command is nearest ``n_radps`` (``core.thrusters``
    maps ``c`` to ``c / 8191`` of ``n_max`` ahead and of ``|n_min|`` astern)."""
    full = spec.n_max_radps if n_radps >= 0.0 else -spec.n_min_radps
    return max(-RAW_MAX, min(RAW_MAX, int(round(n_radps / full * RAW_MAX))))


class PlantBoat:
    """The project's plant core under propeller speed commands (module docstring)."""

    def __init__(
        self,
        vessel: VesselModel,
        dt_s: float,
        environment: Environment | None = None,
        substeps: int = 1,
        state: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    ) -> None:
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise TrialError(f"the time step must be > 0, got {dt_s!r}")
        self.vessel = vessel
        self.thrusters = twin_thrusters(vessel)
        self.hull = Hull(vessel, environment if environment is not None else Calm())
        self.esc = EscEmulator(self.thrusters, command_timeout_s=math.inf)
        self.dt_s = float(dt_s)
        self.substeps = substeps
        self.t_s = 0.0
        self._k = 0
        self._x = list(state)
        self.thrusts_N: tuple[float, ...] = (0.0, 0.0)

    @property
    def state(self) -> list[float]:
        return self._x

    def step(self, n_port_radps: float, n_stbd_radps: float) -> None:
        t = self.t_s
        p, s = self.thrusters
        self.esc.command([raw_command(p, n_port_radps), raw_command(s, n_stbd_radps)], t)
        self.esc.step(t, self.dt_s)
        self.thrusts_N = self.esc.thrusts_N()
        tau_u, tau_r = generalised_forces(self.thrusts_N, self.thrusters)
        self._x = self.hull.step(t, self._x, tau_u, tau_r, self.dt_s, self.substeps)
        self._k += 1
        self.t_s = self._k * self.dt_s
