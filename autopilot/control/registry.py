"""Controllers by name: one ``ControllerEntry`` per controller, registered once.

An entry says everything the rest of the tree needs: the name (the key of ``table3.json``,
``summary.json`` and ``CTRL_TYPE``), its fixed ``CTRL_TYPE`` wire value, a description, the
frozen parameter dataclass (whose fields declare units, rules and MAVLink ids:
``core.fields``), the scenario sub-table ``[controller.<table>]``, the MAVLink prefix and
what a live change of each parameter resets, the factory from (parameters, nominal model,
force box, dt) and how a live re-tune carries the internal state over. The registry, the
parameter table (``autopilot.params``), the runner's re-tune, ``usv reproduce``, scenario
loading and ``docs/parameters.md`` all read ``CONTROLLERS``/``ENTRIES``.

Adding a controller: one module with its parameter class and controller, and one
``register(ControllerEntry(...))`` line at the end of this file (docs/controller.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from core.fields import ConfigError, replace_from_table
from core.interface import Controller, ForceBox, NominalModel


@dataclass(frozen=True, slots=True)
class DesignInputs:
    """What a controller's default parameters may be designed from: the nominal model, the
    scenario's ``[controller]`` sub-tables, and (optional, computed on demand where costly)
    the baseline's switching gains, the autopilot's vessel description (inertia couplings,
    thrusters), the control period and the largest reference speed. A design rule that
    needs one that is ``None`` uses its own default or raises ``ConfigError``."""

    model: NominalModel = field(default_factory=NominalModel)
    tables: Mapping[str, Any] = field(default_factory=dict)
    switching_gains: Callable[[], tuple[float, float]] | None = None
    vessel: Any = None
    dt_s: float | None = None
    reference_speed_mps: Callable[[], float] | None = None


def carry_state(old: Controller, new: Controller) -> None:
    """The default re-tune rule: the new controller continues from the old one's ``state``."""
    new.state = old.state  # type: ignore[attr-defined]


@dataclass(frozen=True, slots=True)
class ControllerEntry:
    name: str
    ctrl_type: int | None                # CTRL_TYPE wire value: fixed, a saved file must not renumber;
                                         # None: experimental, built by name only (not in CONTROLLERS)
    description: str
    params_type: type                    # frozen parameter dataclass, fields declared with core.fields.spec
    build: Callable[[Any, NominalModel, ForceBox, float], Controller]
    table: str                           # scenario sub-table [controller.<table>]; also the ParamConfigs member
    param_prefix: str                    # MAVLink ids: PREFIX_<Param.id>
    param_resets: Mapping[str, str]      # field name -> what a live change resets ("*": every other field)
    defaults: Callable[[DesignInputs], Any] | None = None   # parameters before the table (None: the class's)
    fixed: Mapping[str, Any] = field(default_factory=dict)  # fields the name fixes (e.g. variant)
    retune: Callable[[Controller, Controller], None] = carry_state

    def params(self, inputs: DesignInputs) -> Any:
        """The parameters of a scenario: the designed defaults, the scenario's sub-table,
        then the fields the name fixes."""
        base = self.defaults(inputs) if self.defaults is not None else self.params_type()
        table = inputs.tables.get(self.table, {})
        if self.fixed and isinstance(table, dict):
            table = {k: v for k, v in table.items() if k not in self.fixed}
        p = replace_from_table(base, table, f"controller.{self.table}")
        return dataclasses.replace(p, **self.fixed) if self.fixed else p


ENTRIES: dict[str, ControllerEntry] = {}
#: the names, in CTRL_TYPE order
CONTROLLERS: tuple[str, ...] = ()


def register(entry: ControllerEntry) -> ControllerEntry:
    """Add ``entry``. A listed controller (``ctrl_type`` not ``None``) takes the next
    ``CTRL_TYPE`` value and appears in ``CONTROLLERS`` (scenarios, parameters, ``usv
    reproduce``); an experimental one is only built by name (``make_controller``)."""
    global CONTROLLERS
    if entry.name in ENTRIES:
        raise ValueError(f"controller {entry.name!r} registered twice")
    listed = [e for e in ENTRIES.values() if e.ctrl_type is not None]
    if entry.ctrl_type is not None and entry.ctrl_type != len(listed):
        raise ValueError(f"controller {entry.name!r}: CTRL_TYPE {entry.ctrl_type} must be the next value, "
                         f"{len(listed)}")
    shared = [e for e in ENTRIES.values() if e.table == entry.table]
    if shared and (shared[0].params_type is not entry.params_type or shared[0].param_prefix != entry.param_prefix):
        raise ValueError(f"controller {entry.name!r} shares [controller.{entry.table}] with a different class")
    ENTRIES[entry.name] = entry
    CONTROLLERS = tuple(sorted((n for n, e in ENTRIES.items() if e.ctrl_type is not None),
                               key=lambda n: ENTRIES[n].ctrl_type))
    return entry


def entry(name: str) -> ControllerEntry:
    try:
        return ENTRIES[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})") from None


def tables() -> tuple[str, ...]:
    """The ``[controller]`` sub-tables of the listed controllers (one per parameter class),
    in registration order."""
    return tuple(dict.fromkeys(e.table for e in ENTRIES.values() if e.ctrl_type is not None))


def table_entry(table: str) -> ControllerEntry:
    """The first entry of a sub-table: the one its parameters are built with when another
    controller is selected."""
    return next(e for e in ENTRIES.values() if e.table == table and e.ctrl_type is not None)


def controller_params(name: str, inputs: DesignInputs) -> Any:
    return entry(name).params(inputs)


def build(name: str, inputs: DesignInputs, box: ForceBox, dt_s: float) -> Controller:
    """Controller ``name`` with the parameters ``inputs`` design (``ControllerEntry.params``)."""
    e = entry(name)
    return e.build(e.params(inputs), inputs.model, box, dt_s)


def asmc_params(overrides: dict[str, Any] | None, variant: str) -> Any:
    """``AsmcParams`` of a ``[controller]`` table with ``variant`` (kept for callers written
    against the earlier registry; new code: ``controller_params``)."""
    name = next(e.name for e in ENTRIES.values() if e.table == "asmc" and e.fixed.get("variant") == variant)
    return controller_params(name, DesignInputs(tables=overrides or {}))


def make_controller(name: str, model: NominalModel, box: ForceBox, dt_s: float,
                    overrides: dict[str, Any] | None = None,
                    smc_gains: tuple[float, float] | None = None) -> Controller:
    """Build controller ``name``; ``overrides`` is the scenario's ``[controller]`` table
    (one sub-table per parameter class); ``smc_gains`` the baseline's switching gains."""
    return build(name, DesignInputs(model, overrides or {}, (lambda: smc_gains) if smc_gains is not None else None),
                 box, dt_s)


def rebuild(old: Controller, name: str, params: Any, model: NominalModel, box: ForceBox,
            switched: bool) -> Controller:
    """The live re-tune: controller ``name`` with new parameters and box, at ``old``'s
    period. Its state carries over (``retune``) unless the controller type changed, in
    which case it starts from its initial state."""
    e = entry(name)
    new = e.build(params, model, box, old.dt_s)  # type: ignore[attr-defined]
    if not switched and type(new) is type(old):
        e.retune(old, new)
    return new


# -- the registrations ----------------------------------------------------------------------
# Imports here, below the machinery: each controller module is plain and imports nothing above.

from .asmc import AsmcController, AsmcParams  # noqa: E402
from .los_pid import LosPid, LosPidParams  # noqa: E402
from .smc_baseline import SmcBaseline, SmcParams  # noqa: E402

_R_ASMC = ("next step; adaptive estimates, shunting, auxiliary and integral states kept "
           "(the command changes only by the gain's own effect)")
_R_ASMC_SHUNT = "next step; the shunting state beta is kept and settles to the new steady state"
_R_ASMC_PRIOR = "next step; the estimate is kept, its leak now pulls towards the new value"
_R_ASMC_RESETS = {"*": _R_ASMC, **{f: _R_ASMC_SHUNT for f in ("A_u", "B_u", "D_u", "A_r", "B_r", "D_r")},
                  "du0": _R_ASMC_PRIOR, "dr0": _R_ASMC_PRIOR,
                  "estimate_max": "next step; an estimate above the new cap is projected onto it",
                  **{f"rbf.width_{k}": "next step; theta_hat kept, Theta^T Theta changes at once" for k in "uvr"}}
_R_LOS = "next step; integrators and derivative filter kept"
_R_LOS_I = "next step; the integrator is held as a force, so only its rate changes (no jump)"


def _smc_defaults(inputs: DesignInputs) -> SmcParams:
    """Table 2's shared gains as the scenario's ``[controller.asmc]`` sets them, and the
    switching gains of ``smc_baseline.switching_gains``."""
    gains = inputs.switching_gains() if inputs.switching_gains is not None else None
    k_u, k_r = gains if gains is not None else (SmcParams().k_u_N, SmcParams().k_r_Nm)
    return SmcParams.from_asmc(controller_params("asmc", inputs), k_u, k_r)


register(ControllerEntry(
    "asmc", 0, "proposed scheme, paper-faithful (eq 33 as printed, guarded)", AsmcParams, AsmcController,
    "asmc", "ASMC", _R_ASMC_RESETS, fixed={"variant": "paper"}))
register(ControllerEntry(
    "asmc_corrected", 1, "proposed scheme, corrected r_dot coefficient (errata row 9)", AsmcParams,
    AsmcController, "asmc", "ASMC", _R_ASMC_RESETS, fixed={"variant": "corrected"}))
register(ControllerEntry(
    "smc_baseline", 2, "sliding-mode baseline, reconstruction of (Zhu et al. 2012) (errata row 12)",
    SmcParams, SmcBaseline, "smc_baseline", "SMC", {"*": "next step; shunting states and the integral of u_e kept"},
    defaults=_smc_defaults))
register(ControllerEntry(
    "los_pid", 3, "LOS guidance + PID turn-rate / PI speed loops (ArduPilot-style)", LosPidParams, LosPid,
    "los_pid", "LOS", {"*": _R_LOS, "rate_ki_Nm_per_rad": _R_LOS_I, "speed_ki_N_per_m": _R_LOS_I,
                       "rate_d_filter_hz": "next step; the filter state is kept"},
    defaults=lambda inputs: LosPidParams.from_model(inputs.model)))

from .asmc_extended import ExtendedParams, build_asmc_extended, extended_defaults, retune_extended  # noqa: E402

register(ControllerEntry(
    "asmc_extended", 4, "extended ASMC for real boats: pivot point, realisable saturation, one gain rule, "
    "low-speed regularisation, velocity observer (issue 10)", ExtendedParams, build_asmc_extended,
    "asmc_extended", "ASMCX", {"*": "next step; rebuilt with the rule's gains, adaptive, auxiliary and observer "
                               "states kept"}, defaults=extended_defaults, retune=retune_extended))


def member_of(table: str) -> str:
    """The ``ParamConfigs`` member of a controller sub-table: its MAVLink prefix, lower case."""
    return table_entry(table).param_prefix.lower()
