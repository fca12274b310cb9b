"""The one interface every trajectory-tracking controller implements.

A controller is a pure object: it is stepped at a fixed period ``dt_s`` with what the
autopilot measured and the reference it must track, and returns the commanded and the
saturated generalised forces plus the internal signals the paper plots. It holds its own
internal states explicitly and integrates them once per step; it does no I/O and reads no
clock.

Frames: NED earth frame (x north, y east), body x forward / y starboard, heading ``psi``
from north, clockwise positive, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import NamedTuple, Protocol

from core.fields import Param, check_fields, spec
from core.native import python_class

NAN = math.nan


class Measurement(NamedTuple):
    """What the autopilot knows about the boat at one control instant (immutable; a named
    tuple because one is built every control step and a frozen dataclass costs ~4x more).

    ``v_dot_mps2`` is the sway acceleration the second-order sway surface (eq 22) needs
    (errata row 8): on a boat it comes from the IMU, ``v_dot = a_y - u r``.
    """

    x_m: float
    y_m: float
    psi_rad: float
    u_mps: float
    v_mps: float
    r_radps: float
    v_dot_mps2: float = 0.0


class Reference(NamedTuple):
    """A point of a smooth time-parameterised reference trajectory, NED frame (immutable).

    ``psi_rad``: a heading to hold while the reference is at rest (the ground station's
    fixed heading in HOLD; NaN, the default: the controller chooses, e.g. weathervaning)."""

    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    ax_mps2: float
    ay_mps2: float
    jx_mps3: float = 0.0
    jy_mps3: float = 0.0
    psi_rad: float = NAN


#: commanded forces beyond this are reported as this (only absurd inputs get there)
COMMAND_CAP = 1.0e12


def _capped(x: float) -> float:
    if x != x:
        return 0.0
    return COMMAND_CAP if x > COMMAND_CAP else (-COMMAND_CAP if x < -COMMAND_CAP else x)


@python_class
@dataclass(frozen=True, slots=True)
class ForceBox:
    """The saturation box of eq (2) on the generalised forces (Table 2 defaults)."""

    tau_u_min_N: float = spec(-250.0, "N", "Surge force box, eq (2): lower limit (astern); must stay < 0",
                              param=Param("U_MIN", -1.0e6, 0.0))
    tau_u_max_N: float = spec(250.0, "N", "Surge force box, eq (2): upper limit (ahead); must stay > 0",
                              param=Param("U_MAX", 0.0, 1.0e6))
    tau_r_min_Nm: float = spec(-450.0, "N m", "Yaw moment box, eq (2): lower limit (to port); must stay < 0",
                               param=Param("R_MIN", -1.0e6, 0.0))
    tau_r_max_Nm: float = spec(450.0, "N m", "Yaw moment box, eq (2): upper limit (to starboard); must stay > 0",
                               param=Param("R_MAX", 0.0, 1.0e6))

    def __post_init__(self) -> None:
        if not (self.tau_u_min_N < self.tau_u_max_N and self.tau_r_min_Nm < self.tau_r_max_Nm):
            raise ValueError(f"force box needs min < max, got {self}")

    def command(self, tau_cu_N: float, tau_cr_Nm: float) -> tuple[float, float, float, float]:
        """``(tau_cu, tau_cr, tau_u, tau_r)``: the commanded pair made finite (NaN -> 0,
        magnitudes capped at ``COMMAND_CAP``) and its saturation by eq (2)."""
        cu = _capped(tau_cu_N)
        cr = _capped(tau_cr_Nm)
        u, r = self.saturate(cu, cr)
        return cu, cr, u, r

    def saturate(self, tau_cu_N: float, tau_cr_Nm: float) -> tuple[float, float]:
        """Eq (2): clamp each commanded force into its limits; NaN becomes 0."""
        u = tau_cu_N if tau_cu_N == tau_cu_N else 0.0
        r = tau_cr_Nm if tau_cr_Nm == tau_cr_Nm else 0.0
        u = self.tau_u_max_N if u > self.tau_u_max_N else (self.tau_u_min_N if u < self.tau_u_min_N else u)
        r = self.tau_r_max_Nm if r > self.tau_r_max_Nm else (self.tau_r_min_Nm if r < self.tau_r_min_Nm else r)
        return u, r


#: the product in the yaw equation's coupling term (see NominalModel)
YAW_COUPLINGS = ("ur", "uv", "none")


@python_class
@dataclass(frozen=True, slots=True)
class NominalModel:
    """The controller's nominal model of the hull: eq (4) without the uncertain terms.

    ``yaw_coupling`` names the product in ``f_r``: ``"ur"`` as eq (4) is printed,
    ``"uv"`` for the Munk-moment form of Fossen's model, ``"none"`` where the model
    neglects it (the Otter reference model). It must match the plant the controller was
    designed for (see docs/controller.md).
    """

    m11: float = spec(25.8, "kg", "Surge inertia (rigid body + added mass)", gt=0.0)
    m22: float = spec(33.8, "kg", "Sway inertia (rigid body + added mass)", gt=0.0)
    m33: float = spec(2.76, "kg m^2", "Yaw inertia (rigid body + added mass)", gt=0.0)
    d11: float = spec(0.72, "kg/s", "Linear surge damping")
    d22: float = spec(0.8896, "kg/s", "Linear sway damping")
    d33: float = spec(1.9, "kg m^2/s", "Linear yaw damping")
    yaw_coupling: str = spec("ur", "", "Product in the yaw coupling term of f_r", choices=YAW_COUPLINGS)
    # the full nominal model (issue 10; zero for the paper's diagonal model): eq (4)'s laws
    # above use none of these, the extended controller (asmc_extended) all
    m23: float = spec(0.0, "kg m", "Sway-yaw inertia coupling")
    m32: float = spec(0.0, "kg m", "Yaw-sway inertia coupling")
    d23: float = spec(0.0, "kg m/s", "Sway-yaw damping coupling")
    d32: float = spec(0.0, "kg m/s", "Yaw-sway damping coupling")
    d11_quad: float = spec(0.0, "kg/m", "Quadratic surge damping")
    d22_quad: float = spec(0.0, "kg/m", "Quadratic sway damping")
    d33_quad: float = spec(0.0, "kg m^2", "Quadratic yaw damping")

    def __post_init__(self) -> None:
        check_fields(self, "nominal model")

    def f_u(self, u: float, v: float, r: float) -> float:
        """Eq (4): ``f_u = (m22/m11) v r - (d11/m11) u``."""
        return (self.m22 * v * r - self.d11 * u) / self.m11

    def f_v(self, u: float, v: float, r: float) -> float:
        """Eq (4): ``f_v = -(m11/m22) u r - (d22/m22) v``."""
        return (-self.m11 * u * r - self.d22 * v) / self.m22

    def f_r(self, u: float, v: float, r: float) -> float:
        """Eq (4): ``f_r = ((m11 - m22)/m33) u r - (d33/m33) r`` (or ``u v``, see class doc)."""
        yc = self.yaw_coupling
        c = u * r if yc == "ur" else (u * v if yc == "uv" else 0.0)
        return ((self.m11 - self.m22) * c - self.d33 * r) / self.m33


class ControlOutput(NamedTuple):
    """One step's result. Forces in N / N m; signals NaN where a controller has none. A
    named tuple (immutable): a log row is the output itself, in ``SIGNALS`` order."""

    tau_cu_N: float
    tau_cr_Nm: float
    tau_u_N: float
    tau_r_Nm: float
    x_e_m: float = NAN
    y_e_m: float = NAN
    u_e_mps: float = NAN
    v_e_mps: float = NAN
    s1: float = NAN
    s2: float = NAN
    alpha_u_mps: float = NAN
    alpha_v_mps: float = NAN
    du_hat_N: float = NAN
    dr_hat_Nm: float = NAN
    theta1_hat: float = NAN
    theta2_hat: float = NAN
    nn_u_N: float = NAN
    nn_r: float = NAN
    zeta_u: float = NAN
    zeta_r: float = NAN
    beta_u: float = NAN
    beta_r: float = NAN

    @property
    def saturated(self) -> bool:
        return self.tau_u_N != self.tau_cu_N or self.tau_r_Nm != self.tau_cr_Nm


#: The signal names of :class:`ControlOutput`, in order (for logs and figures).
SIGNALS: tuple[str, ...] = ControlOutput._fields


class Controller(Protocol):
    """A trajectory-tracking controller stepped at a fixed period."""

    name: str
    dt_s: float

    def step(self, meas: Measurement, ref: Reference) -> ControlOutput:
        """Advance one control period: compute, saturate, integrate internal states."""
        ...

    def reset(self) -> None:
        """Return every internal state to its initial value."""
        ...
