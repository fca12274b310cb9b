"""What a vessel's battery *is* (a ``[battery]`` table of the vessel file): a pure core.

``BatterySpec``: ``cells_series`` cells in series, ``capacity_Ah``, ``internal_resistance_ohm``
(the pack's, at the terminals), ``initial_soc`` in (0, 1], ``hotel_power_W`` (avionics,
radios, lights: drawn whenever the boat is powered) and the per-cell open-circuit voltage
curve ``ocv_soc`` -> ``ocv_cell_V`` (default: a Li-ion NMC cell, 3.0 V empty, 4.2 V full),
interpolated linearly. How the state of charge evolves is simulated in ``sitl/battery.py``.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

from core.fields import ConfigError, check_fields, spec

#: Li-ion NMC cell at rest (typical datasheet curve, 0.05 C), state of charge -> volts.
LI_ION_SOC = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
LI_ION_CELL_V = (3.0, 3.3, 3.45, 3.55, 3.62, 3.68, 3.74, 3.82, 3.9, 3.98, 4.07, 4.2)


@dataclass(frozen=True, slots=True)
class BatterySpec:
    cells_series: int = spec(13, "", "Cells in series", ge=1, integer=True)
    capacity_Ah: float = spec(20.0, "Ah", "Rated capacity", gt=0.0)
    internal_resistance_ohm: float = spec(0.05, "ohm", "Pack resistance at the terminals (the I R drop)", ge=0.0)
    initial_soc: float = spec(1.0, "", "State of charge at the start of a run", gt=0.0, le=1.0)
    hotel_power_W: float = spec(10.0, "W", "Avionics, radios and lights, drawn whenever powered", ge=0.0)
    ocv_soc: tuple[float, ...] = spec(LI_ION_SOC, "", "State-of-charge points of the open-circuit curve, 0 ... 1",
                                      nonempty=True)
    ocv_cell_V: tuple[float, ...] = spec(LI_ION_CELL_V, "V", "One cell's open-circuit voltage at those points "
                                         "(default Li-ion NMC)", nonempty=True)

    def __post_init__(self) -> None:
        check_fields(self, "")
        s, v = self.ocv_soc, self.ocv_cell_V
        if len(s) != len(v) or len(s) < 2:
            raise ValueError("ocv_soc and ocv_cell_V need the same length, at least 2")
        if s[0] != 0.0 or s[-1] != 1.0 or any(b <= a for a, b in zip(s, s[1:])):
            raise ValueError("ocv_soc must rise strictly from 0 to 1")
        if any(not x > 0 for x in v) or any(b < a for a, b in zip(v, v[1:])):
            raise ValueError("ocv_cell_V must be positive and not decreasing")

    def open_circuit_V(self, soc: float) -> float:
        """The pack's open-circuit voltage at ``soc`` (clamped to [0, 1]) [V]."""
        s, v = self.ocv_soc, self.ocv_cell_V
        soc = min(1.0, max(0.0, soc))
        i = min(len(s) - 2, max(0, bisect.bisect_right(s, soc) - 1))
        w = (soc - s[i]) / (s[i + 1] - s[i])
        return self.cells_series * (v[i] + w * (v[i + 1] - v[i]))

    @property
    def energy_Wh(self) -> float:
        """Energy of a full pack at rest [Wh]."""
        return self.energy_Wh_at(1.0)

    def energy_Wh_at(self, soc: float) -> float:
        """Energy at rest between empty and ``soc``: capacity x the integral of the
        open-circuit voltage over [0, soc] (exact for the piecewise-linear curve) [Wh]."""
        s, v = self.ocv_soc, self.ocv_cell_V
        soc = min(1.0, max(0.0, soc))
        wh = 0.0
        for a, b, p, q in zip(s, s[1:], v, v[1:]):
            if soc <= a:
                break
            hi = min(b, soc)
            wh += (hi - a) * (p + (p + (q - p) * (hi - a) / (b - a))) / 2
        return wh * self.capacity_Ah * self.cells_series

def battery_from_table(table: Any, src: str = "<vessel>") -> BatterySpec:
    """A ``[battery]`` table -> ``BatterySpec``; errors name ``src`` and the field."""
    if not isinstance(table, dict):
        raise ConfigError(f"{src}: [battery] must be a table")
    known = BatterySpec.__dataclass_fields__
    kwargs: dict[str, Any] = {}
    for key, val in table.items():
        if key not in known:
            raise ConfigError(f"{src}: unknown field [battery].{key} (known: {', '.join(known)})")
        if key in ("ocv_soc", "ocv_cell_V"):
            if not isinstance(val, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in val):
                raise ConfigError(f"{src}: [battery].{key} must be a list of numbers, got {val!r}")
            val = tuple(float(x) for x in val)
        elif key != "cells_series" and isinstance(val, int) and not isinstance(val, bool):
            val = float(val)
        kwargs[key] = val
    try:
        return BatterySpec(**kwargs)
    except ValueError as exc:
        raise ConfigError(f"{src}: [battery].{exc}") from None
