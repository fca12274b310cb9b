"""Controllers by name, built from the nominal model, the force box and TOML overrides.

Names (the keys of ``table3.json`` and ``summary.json``): ``asmc`` (paper-faithful),
``asmc_corrected`` (errata row 9), ``smc_baseline`` (reconstructed Table 3 baseline),
``los_pid`` (line-of-sight guidance with PID/PI loops, as ArduPilot Rover users run).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from core.fields import ConfigError, replace_from_table

from .asmc import AsmcController, AsmcParams
from core.interface import Controller, ForceBox, NominalModel
from .smc_baseline import SmcBaseline, SmcParams

CONTROLLERS = ("asmc", "asmc_corrected", "smc_baseline", "los_pid")
#: issue 10, experimental: built by name but not yet in CONTROLLERS (scenarios, param table)
EXTENDED = "asmc_extended"


def asmc_params(overrides: dict[str, Any] | None, variant: str) -> AsmcParams:
    table = dict((overrides or {}).get("asmc", {}))
    table.pop("variant", None)
    return dataclasses.replace(replace_from_table(AsmcParams(), table, "controller.asmc"), variant=variant)


def make_controller(name: str, model: NominalModel, box: ForceBox, dt_s: float,
                    overrides: dict[str, Any] | None = None,
                    smc_gains: tuple[float, float] | None = None,
                    vessel: Any = None, reference_speed_mps: float | None = None) -> Controller:
    """Build controller ``name``; ``overrides`` is the scenario's ``[controller]`` table
    (sub-tables ``asmc``, ``smc_baseline``, ``los_pid``); ``smc_gains`` the baseline's
    switching gains from ``smc_baseline.switching_gains`` (the table may still override)."""
    overrides = overrides or {}
    if name == "asmc":
        return AsmcController(asmc_params(overrides, "paper"), model, box, dt_s)
    if name == "asmc_corrected":
        return AsmcController(asmc_params(overrides, "corrected"), model, box, dt_s)
    if name == "smc_baseline":
        k_u, k_r = smc_gains if smc_gains is not None else (SmcParams().k_u_N, SmcParams().k_r_Nm)
        base = SmcParams.from_asmc(asmc_params(overrides, "paper"), k_u, k_r)
        params = replace_from_table(base, overrides.get("smc_baseline", {}), "controller.smc_baseline")
        return SmcBaseline(params, model, box, dt_s)
    if name == "los_pid":
        from .los_pid import LosPid, LosPidParams

        base = LosPidParams.from_model(model)
        params = replace_from_table(base, overrides.get("los_pid", {}), "controller.los_pid")
        return LosPid(params, model, box, dt_s)
    if name == EXTENDED:  # needs the vessel (m23, thrusters) and the reference speed bound
        from .asmc_extended import make_asmc_extended

        return make_asmc_extended(vessel if vessel is not None else model, dt_s, reference_speed_mps, box=box)
    raise ConfigError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")
