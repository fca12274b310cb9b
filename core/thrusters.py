"""The thruster model shared by allocation (autopilot) and simulation (SITL): a pure core.

What a thruster *is* (geometry, thrust curve, limits, deadband, electrical figures) lives
here; how its propeller speed evolves and how its ESC behaves is simulated in
``sitl/thrusters.py``.

Numbers in, numbers out: no sockets, no clocks (time is an argument everywhere).

Conventions: body x forward, y starboard, z down (NED); yaw moment positive turning the
bow to starboard (clockwise seen from above); SI units.

Command chain of one thruster (vessels.md sections 3 and 4)::

    RawCommand int14 c in [-8191, 8191]
      -> ESC: n_cmd = 0                          if |c| <= deadband_raw   (deadband)
              n_cmd = c / 8191 * n_max           if c > 0                 (forward)
              n_cmd = c / 8191 * |n_min|         if c < 0                 (reverse)
      -> propeller speed lag  n_dot = (n_cmd - n) / T_n                   [rad/s]
      -> thrust  T = k_pos n |n| (n >= 0),  T = k_neg n |n| (n < 0)       [N]

``deadband_raw = floor(deadband * 8191)``: a command is inside the deadband when
``|c| <= deadband_raw``, so the smallest command that turns the propeller is
``deadband_raw + 1`` and it gives ``n = (deadband_raw + 1) / 8191 * n_max`` (a jump, as a
real ESC's start-up speed). The advance-speed term of the thrust curve (``T_|n|u`` in
vessels.md section 2) is neglected: the curve is the bollard-pull curve.

Generalised forces of fixed propellers pointing along +x at body position (x_i, y_i):
the force is (T_i, 0) so ``tau_X = sum T_i``, ``tau_Y = 0`` and the moment about z is
``N = x F_y - y F_x = -sum y_i T_i``. A starboard propeller (y > 0) pushing forward turns
the boat to port: negative yaw moment. This is the Otter formula
``tau_N = -l1 T1 - l2 T2`` with l1 = -0.395 m (port), l2 = +0.395 m (starboard).

Electrical figures for ``uavcan.equipment.esc.Status`` (a simple documented model, good
enough for telemetry and battery-budget plausibility, not a motor model):

- ideal (momentum-theory) propulsive power  P_i = |T|^1.5 / sqrt(2 rho A),
  A = pi D^2 / 4 the propeller disc, rho = 1025 kg/m^3;
- electrical power  P_e = P_i / efficiency  (efficiency = motor x ESC x figure of merit);
- current  I = idle_current_A + P_e / V_nominal  [A]; voltage reported = V_nominal;
- power_rating_pct = 100 P_e / P_e(max |T|), clamped to [0, 127] (uint7 on the bus);
- temperature: first order towards ambient + R_th * P_loss, P_loss = P_e - P_i, time
  constant tau_th (exact exponential step).
"""

from __future__ import annotations

from core.native import python_class

import functools
import math
from dataclasses import MISSING, dataclass

from core.fields import check_fields, spec
from typing import Sequence

RAW_MAX = 8191
"""Full-scale magnitude of a ``uavcan.equipment.esc.RawCommand`` int14 value."""

RHO_WATER_KGPM3 = 1025.0
AMBIENT_K = 293.15


@python_class
@dataclass(frozen=True, slots=True)
class ThrusterSpec:
    """One fixed, forward-pointing propeller and its ESC.

    Geometry ``x_m, y_m`` in the body frame (y positive starboard); ``x_m`` does not enter
    the forces of a forward-pointing thruster, it is kept for completeness and plots.
    Thrust curve ``T = k n|n|`` with ``k_pos`` [N/(rad/s)^2] forward and ``k_neg`` reverse;
    speed limits ``n_max_radps > 0`` and ``n_min_radps < 0``; first-order propeller speed
    lag ``time_constant_s`` (0 means instantaneous); ``deadband`` a fraction in [0, 1) of
    the full command. Electrical figures: see the module docstring.
    """

    name: str = spec(MISSING, "", "Thruster name (unique in the vessel)", nonempty=True)
    y_m: float = spec(MISSING, "m", "Lateral position in the body frame, positive starboard")
    k_pos: float = spec(MISSING, "N/(rad/s)^2", "Thrust coefficient forward, T = k n|n|", gt=0.0)
    k_neg: float = spec(MISSING, "N/(rad/s)^2", "Thrust coefficient reverse", gt=0.0)
    n_max_radps: float = spec(MISSING, "rad/s", "Largest forward propeller speed", gt=0.0)
    n_min_radps: float = spec(MISSING, "rad/s", "Largest reverse propeller speed (negative)", lt=0.0)
    time_constant_s: float = spec(MISSING, "s", "First-order propeller speed lag (0: instantaneous)", ge=0.0)
    x_m: float = spec(0.0, "m", "Longitudinal position in the body frame (plots only)")
    deadband: float = spec(0.0, "", "Fraction of the full command the ESC treats as zero", ge=0.0, lt=1.0)
    voltage_nominal_V: float = spec(24.0, "V", "Nominal bus voltage", gt=0.0)
    propeller_diameter_m: float = spec(0.2, "m", "Propeller diameter", gt=0.0)
    efficiency: float = spec(0.5, "", "Shaft-to-electric efficiency", gt=0.0, le=1.0)
    idle_current_A: float = spec(0.2, "A", "Current drawn at zero speed", ge=0.0)
    thermal_resistance_K_per_W: float = spec(0.05, "K/W", "Winding temperature rise per watt lost", ge=0.0)
    thermal_time_constant_s: float = spec(120.0, "s", "Thermal time constant of the motor", gt=0.0)

    def __post_init__(self) -> None:
        check_fields(self, "")

    # -- thrust curve -------------------------------------------------------------------
    @property
    def thrust_max_N(self) -> float:
        """Forward bollard thrust at ``n_max``: ``k_pos n_max^2`` [N]."""
        return self.k_pos * self.n_max_radps * self.n_max_radps

    @property
    def thrust_min_N(self) -> float:
        """Reverse bollard thrust at ``n_min`` (negative): ``-k_neg n_min^2`` [N]."""
        return -self.k_neg * self.n_min_radps * self.n_min_radps

    @property
    def deadband_raw(self) -> int:
        """Largest ``|c|`` the ESC treats as zero: ``floor(deadband * 8191)``."""
        return int(math.floor(self.deadband * RAW_MAX))

    def n_cmd_from_raw(self, cmd_raw: int) -> float:
        """ESC mapping of a RawCommand value to a commanded propeller speed [rad/s].

        Out-of-range values are clamped to [-8191, 8191]; inside the deadband -> 0.
        """
        c = max(-RAW_MAX, min(RAW_MAX, int(cmd_raw)))
        return esc_speed_cmd(c, self.n_max_radps, -self.n_min_radps, self.deadband_raw)

    def thrust_from_n(self, n_radps: float) -> float:
        """``T = k_pos n|n|`` for ``n >= 0``, ``k_neg n|n|`` for ``n < 0`` [N]."""
        return thrust_curve(n_radps, self.k_pos, self.k_neg)

    def steady_thrust_from_raw(self, cmd_raw: int) -> float:
        """Thrust once the propeller has settled on the command (``n = n_cmd``) [N]."""
        return self.thrust_from_n(self.n_cmd_from_raw(cmd_raw))

    # -- electrical model ---------------------------------------------------------------
    def ideal_power_W(self, thrust_N: float) -> float:
        """Momentum theory: ``P_i = |T|^1.5 / sqrt(2 rho A)``, ``A = pi D^2 / 4`` [W]."""
        return abs(thrust_N) ** 1.5 / _momentum_divisor(self.propeller_diameter_m)

    def electrical_power_W(self, thrust_N: float) -> float:
        """``P_e = P_i / efficiency`` [W]."""
        return self.ideal_power_W(thrust_N) / self.efficiency

    def current_A(self, thrust_N: float) -> float:
        """``I = idle_current_A + P_e / V_nominal`` [A]."""
        return self.idle_current_A + self.electrical_power_W(thrust_N) / self.voltage_nominal_V

    @property
    def electrical_power_max_W(self) -> float:
        return self.electrical_power_W(max(self.thrust_max_N, -self.thrust_min_N))


@functools.lru_cache(maxsize=64)
def _momentum_divisor(diameter_m: float) -> float:
    """``sqrt(2 rho A)``, ``A = pi D^2 / 4``: the momentum-theory divisor of a propeller."""
    area = math.pi * diameter_m ** 2 / 4.0
    return math.sqrt(2.0 * RHO_WATER_KGPM3 * area)


def generalised_forces(thrusts_N: Sequence[float], specs: Sequence[ThrusterSpec]) -> tuple[float, float]:
    """``(tau_u_N, tau_r_Nm)`` of fixed forward-pointing thrusters.

    ``tau_u = sum T_i`` [N], ``tau_r = -sum y_i T_i`` [N m] (positive to starboard);
    the sway force of such thrusters is zero (see ``generalised_forces_3dof``).
    """
    if len(thrusts_N) != len(specs):
        raise ValueError(f"{len(thrusts_N)} thrusts for {len(specs)} thrusters")
    tau_u = 0.0
    tau_r = 0.0
    for t, s in zip(thrusts_N, specs):
        tau_u += t
        tau_r -= s.y_m * t
    return tau_u, tau_r


def generalised_forces_3dof(thrusts_N: Sequence[float], specs: Sequence[ThrusterSpec]) -> tuple[float, float, float]:
    """``(tau_X_N, tau_Y_N, tau_N_Nm)`` with ``tau_Y = 0`` for fixed forward-pointing thrusters."""
    u, r = generalised_forces(thrusts_N, specs)
    return u, 0.0, r


def esc_speed_cmd(c: int, n_max_radps: float, n_min_abs_radps: float, deadband_raw: int) -> float:
    """ESC mapping of a RawCommand value already in [-8191, 8191] to a propeller speed
    [rad/s]: 0 inside the deadband, ``c / 8191`` of ``n_max`` ahead or of ``|n_min|`` astern."""
    if abs(c) <= deadband_raw:
        return 0.0
    if c > 0:
        return c / RAW_MAX * n_max_radps
    return c / RAW_MAX * n_min_abs_radps


def thrust_curve(n_radps: float, k_pos: float, k_neg: float) -> float:
    """``T = k_pos n|n|`` for ``n >= 0``, ``k_neg n|n|`` for ``n < 0`` [N]."""
    k = k_pos if n_radps >= 0.0 else k_neg
    return k * n_radps * abs(n_radps)
