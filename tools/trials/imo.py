"""The IMO manoeuvrability criteria (Resolution MSC.137(76), 2002) on the trials' figures.

Written for ships of 100 m and more; here they are the common yardstick of a hull and of a
plant model, with ``L`` the vessel's ``[hull] length_m`` and ``V`` the approach speed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Optional


@dataclass(frozen=True)
class Criterion:
    criterion: str
    value: Optional[float]
    limit: float
    unit: str
    passed: Optional[bool]  # None: the figure is missing (the manoeuvre did not get there)

    def as_dict(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        verdict = {True: "PASS", False: "FAIL", None: "n/a "}[self.passed]
        value = "-" if self.value is None else f"{self.value:.2f}"
        return (
            f"{verdict}  {self.criterion}: {value} {self.unit} (limit {self.limit:.2f} {self.unit})"
        )


def zigzag10_limits(l_over_v_s: float) -> tuple[float, float]:
    """10/10 zig-zag limits on the first and second overshoot [deg] as functions of L/V [s]."""
    if l_over_v_s < 10.0:
        return 10.0, 25.0
    if l_over_v_s >= 30.0:
        return 20.0, 40.0
    return 5.0 + 0.5 * l_over_v_s, 17.5 + 0.75 * l_over_v_s


def _judge(name: str, value: Optional[float], limit: float, unit: str) -> Criterion:
    return Criterion(name, value, limit, unit, None if value is None else bool(value <= limit))


def criteria(
    length_m: float,
    speed_mps: float,
    advance_m: dict[str, Optional[float]],
    tactical_m: dict[str, Optional[float]],
    initial_turning_distance_m: Optional[float],
    zz10: tuple[Optional[float], Optional[float]],
    zz20_first_deg: Optional[float],
    track_reach_m: Optional[float],
) -> list[Criterion]:
    """Every criterion as pass/fail: ``advance_m``/``tactical_m`` per side of the full-differential
    turning circles, the 10/10 overshoots ``zz10``, the 20/20 first overshoot, the stopping track reach."""
    L = length_m
    out = []
    for side, adv in advance_m.items():
        out.append(_judge(f"turning circle ({side}): advance <= 4.5 L", adv, 4.5 * L, "m"))
    for side, td in tactical_m.items():
        out.append(_judge(f"turning circle ({side}): tactical diameter <= 5 L", td, 5.0 * L, "m"))
    out.append(
        _judge(
            "initial turning: 10 deg of heading at delta = 10/35 within 2.5 L travelled",
            initial_turning_distance_m,
            2.5 * L,
            "m",
        )
    )
    lv = L / speed_mps
    first, second = zigzag10_limits(lv)
    out.append(_judge(f"10/10 zig-zag: first overshoot (L/V = {lv:.2f} s)", zz10[0], first, "deg"))
    out.append(
        _judge(f"10/10 zig-zag: second overshoot (L/V = {lv:.2f} s)", zz10[1], second, "deg")
    )
    out.append(_judge("20/20 zig-zag: first overshoot", zz20_first_deg, 25.0, "deg"))
    out.append(_judge("stopping: track reach <= 15 L", track_reach_m, 15.0 * L, "m"))
    return out
