"""The gains the adaptive scheme (``asmc``) and the sliding-mode baseline share, declared once.

Virtual laws (9), sliding surfaces (12), (22), reaching gains, shunting models (13), (25)
and the guard on the yaw-law coefficient (Remark 3). Defaults are Table 2's. Each
controller's parameter class extends ``SlidingParams`` (``AsmcParams``, ``SmcParams``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from core.fields import Param, check_fields, spec


@dataclass(frozen=True, slots=True)
class SlidingParams:
    OWNER: ClassVar[str] = "sliding"

    # virtual laws (9)
    lam: float = spec(4.5, "m/s", "Virtual-law gain lambda (9): largest approach speed to the reference "
                      "(Remark 1: keep v_ref + lambda below top speed); > 0, 50 m/s is beyond any USV",
                      gt=0.0, param=Param("LAMBDA", 0.01, 50.0))
    big_m: float = spec(2.0, "m^2", "Virtual-law constant M (9): sqrt(M) ~ one hull length, where the "
                        "approach slows; > 0, up to 100 m", gt=0.0, param=Param("M", 0.01, 1.0e4))
    # surfaces (12), (22)
    gamma1: float = spec(0.1, "1/s", "Surge-surface integral gain gamma1 (12); > 0, at most 10 1/s "
                         "(well below the loop rate)", gt=0.0, param=Param("GAMMA1", 1.0e-3, 10.0))
    gamma2: float = spec(0.1, "1/s", "Sway-surface gain gamma2 (22); > 0, at most 10 1/s",
                         gt=0.0, param=Param("GAMMA2", 1.0e-3, 10.0))
    # reaching laws (16), (28)
    eps1: float = spec(1.0, "m/s", "Surge boundary-layer width eps1 of the switching term in s1; > 0",
                       gt=0.0, param=Param("EPS1", 1.0e-4, 100.0))
    eps2: float = spec(0.05, "m/s^2", "Sway boundary-layer width eps2 of the switching term in s2; > 0",
                       gt=0.0, param=Param("EPS2", 1.0e-5, 100.0))
    rho1: float = spec(0.1, "N s/m", "Surge reaching gain rho1, force per m/s of s1; >= 0",
                       ge=0.0, param=Param("RHO1", 0.0, 1.0e5))
    rho2: float = spec(0.1, "kg m^2/s", "Yaw reaching gain rho2 on s2; >= 0",
                       ge=0.0, param=Param("RHO2", 0.0, 1.0e5))
    # shunting models (13), (25); errata row 6: B and D are not given, B = D as the proof needs
    A_u: float = spec(1.0, "1/s", "Decay rate A of the surge shunting model (13); >= 0",
                      ge=0.0, param=Param("A_U", 0.0, 1.0e3))
    B_u: float = spec(10.0, "m/s", "Upper bound B of the surge shunting model (13); keep B = D "
                      "(errata row 6); >= 0", ge=0.0, param=Param("B_U", 0.0, 1.0e3))
    D_u: float = spec(10.0, "m/s", "Lower bound D of the surge shunting model (13); >= 0",
                      ge=0.0, param=Param("D_U", 0.0, 1.0e3))
    A_r: float = spec(1.0, "1/s", "Decay rate A of the yaw shunting model (25); >= 0",
                      ge=0.0, param=Param("A_R", 0.0, 1.0e3))
    B_r: float = spec(10.0, "m/s^2", "Upper bound B of the yaw shunting model (25); keep B = D "
                      "(errata row 6); >= 0", ge=0.0, param=Param("B_R", 0.0, 1.0e3))
    D_r: float = spec(10.0, "m/s^2", "Lower bound D of the yaw shunting model (25); >= 0",
                      ge=0.0, param=Param("D_R", 0.0, 1.0e3))
    # errata row 9: the guard on the yaw-law coefficient
    g_min_mps: float = spec(0.5, "m/s", "Guard on the yaw-law coefficient, |g| >= g_min (Remark 3, "
                            "errata row 9); > 0", gt=0.0, param=Param("G_MIN", 1.0e-3, 100.0))

    def __post_init__(self) -> None:
        check_fields(self, self.OWNER)
