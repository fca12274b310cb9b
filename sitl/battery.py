"""The simulated battery: state of charge, open-circuit voltage and I R drop. A pure core.

``Battery(spec).step(power_W, dt_s)`` draws ``power_W`` at the terminals for ``dt_s``
(the thrusters' electrical power, ``core.thrusters.ThrusterSpec.electrical_power_W`` plus
their idle draw, plus the spec's ``hotel_power_W``, summed by the caller). With the
open-circuit voltage ``E = OCV(soc)`` (``BatterySpec.open_circuit_V``) and the internal
resistance ``R``, the terminal voltage ``V = E - I R`` and ``P = V I`` give

    V = (E + sqrt(E^2 - 4 P R)) / 2,   I = P / V;

a demand above the pack's maximum ``E^2 / 4R`` is met at that maximum (``V = E/2``, and
``limited`` counts the steps). Charge leaves at ``I`` (explicit Euler over the step:
``soc -= I dt / 3600 C``), so over any run ``sum(E I dt) = sum(V I dt) + sum(I^2 R dt)``
(energy drawn from the cells = delivered + lost in ``R``). Empty (``soc = 0``) stays
empty. The battery reports; it does not limit the thrust (the plant stays the paper's).
``propulsion_power_W`` is the thrusters' part of the load.
"""

from __future__ import annotations

import math

from typing import Sequence

from core.battery import BatterySpec
from core.thrusters import ThrusterSpec

#: Time constant of ``average_power_W`` (BatteryInfo's ``average_power_10sec``) [s].
AVERAGE_POWER_TAU_S = 10.0


def propulsion_power_W(thrusts_N: Sequence[float], specs: Sequence[ThrusterSpec]) -> float:
    """Electrical power of the thrusters at these thrusts: ``electrical_power_W`` plus the
    idle draw ``idle_current_A x voltage_nominal_V`` of each [W]."""
    return sum(sp.electrical_power_W(t) + sp.idle_current_A * sp.voltage_nominal_V for t, sp in zip(thrusts_N, specs))


class Battery:
    """State of one pack (module doc); ``stats``: energy in Wh, charge in Ah."""

    def __init__(self, spec: BatterySpec) -> None:
        self.spec = spec
        self.soc = spec.initial_soc
        self.voltage_V = spec.open_circuit_V(self.soc)
        self.current_A = 0.0
        self.power_W = 0.0
        self.average_power_W = 0.0   # first-order average, time constant AVERAGE_POWER_TAU_S
        self.limited_steps = 0
        self.stats = {"delivered_Wh": 0.0, "lost_Wh": 0.0, "drawn_Wh": 0.0, "charge_Ah": 0.0,
                      "min_voltage_V": self.voltage_V}

    @property
    def open_circuit_V(self) -> float:
        return self.spec.open_circuit_V(self.soc)

    @property
    def remaining_Wh(self) -> float:
        """Energy left at rest [Wh] (``BatterySpec.energy_Wh_at``)."""
        return self.spec.energy_Wh_at(self.soc)

    def step(self, power_W: float, dt_s: float) -> None:
        """Draw ``power_W`` (>= 0, finite) at the terminals for ``dt_s`` seconds."""
        if not (math.isfinite(power_W) and power_W >= 0.0 and math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"battery: power_W and dt_s must be finite and >= 0, got {power_W!r}, {dt_s!r}")
        sp = self.spec
        e = sp.open_circuit_V(self.soc)
        r = sp.internal_resistance_ohm
        if r == 0.0:
            v, i = e, power_W / e
        elif e * e >= 4.0 * power_W * r:
            v = (e + math.sqrt(e * e - 4.0 * power_W * r)) / 2.0
            i = power_W / v
        else:  # more than the pack can give: its maximum power point
            self.limited_steps += 1
            v, i = e / 2.0, e / (2.0 * r)
        if self.soc <= 0.0:  # empty: nothing more comes out
            v, i = e, 0.0
        self.voltage_V, self.current_A, self.power_W = v, i, v * i
        self.average_power_W += (v * i - self.average_power_W) * (1.0 - math.exp(-dt_s / AVERAGE_POWER_TAU_S))
        h = dt_s / 3600.0
        st = self.stats
        st["delivered_Wh"] += v * i * h
        st["lost_Wh"] += i * i * r * h
        st["drawn_Wh"] += e * i * h
        st["charge_Ah"] += i * h
        st["min_voltage_V"] = min(st["min_voltage_V"], v)
        self.soc = max(0.0, self.soc - i * h / sp.capacity_Ah)

