"""``ParamConfigs``: every configuration object a parameter can change, in one frozen value,
and ``effective_configs``: a scenario's, built as the controller registry builds controllers.

Its members: ``controller`` (a registered name) and ``control_rate_hz``; one member per
controller parameter class, named by its MAVLink prefix in lower case (``asmc``, ``smc``,
``los``: from ``autopilot.control.registry``, so a new controller adds its own); ``box``
(``ForceBox``), ``autopilot`` (``AutopilotConfig``), ``gcs_failsafe``, ``guidance``,
``manual`` (``settings``), ``battery`` (``battery_monitor``), ``fence``, ``rally`` and ``arming``
(``settings``), ``rc`` and ``rc1`` .. ``rc8`` (``params.rc_input``), ``compass``
(``navigation.compass``). ``manual`` ``None`` means the box's maxima. When ``controller``
fixes fields of its class (``asmc_corrected``: ``variant="corrected"``) they are set to match.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from core.fields import Param, is_finite_number, spec
from core.interface import ForceBox, NominalModel

from autopilot.battery_monitor import BatteryFailsafe
from autopilot.config import AutopilotConfig
from autopilot.control import registry
from autopilot.control.registry import member_of
from autopilot.params.rc_input import RC_CHANNELS, RcChannel, RcInput
from autopilot.navigation.compass import CompassSettings

from .settings import (ArmingSettings, FenceSettings, GcsFailsafe, GuidanceDefaults, ManualLimits, RallySettings,
                       check_box_signs)

#: The control rate when a scenario gives none (the scenario loader's default).
DEFAULT_CONTROL_RATE_HZ = 50.0


#: controller parameter members: member name -> the first registry entry of its sub-table
CONTROLLER_MEMBERS: Mapping[str, registry.ControllerEntry] = {
    member_of(t): registry.table_entry(t) for t in registry.tables()}
#: the other members: name -> class
SETTINGS_MEMBERS: Mapping[str, type] = {"box": ForceBox, "autopilot": AutopilotConfig,
                                        "gcs_failsafe": GcsFailsafe, "guidance": GuidanceDefaults,
                                        "manual": ManualLimits, "battery": BatteryFailsafe, "fence": FenceSettings,
                                        "arming": ArmingSettings, "rc": RcInput,
                                        **{f"rc{n}": RcChannel for n in range(1, RC_CHANNELS + 1)},
                                        "compass": CompassSettings, "rally": RallySettings}


def _post_init(self: Any) -> None:
    if self.controller not in registry.CONTROLLERS:
        raise ValueError(f"unknown controller {self.controller!r} (known: {', '.join(registry.CONTROLLERS)})")
    if not (is_finite_number(self.control_rate_hz) and self.control_rate_hz > 0.0):
        raise ValueError(f"control_rate_hz must be a finite number > 0, got {self.control_rate_hz!r}")
    if self.manual is None and isinstance(self.box, ForceBox):
        object.__setattr__(self, "manual", ManualLimits.from_box(self.box))
    members = {**{m: e.params_type for m, e in CONTROLLER_MEMBERS.items()}, **SETTINGS_MEMBERS}
    for name, cls in members.items():
        if not isinstance(getattr(self, name), cls):
            raise TypeError(f"ParamConfigs.{name} must be a {cls.__name__}, "
                            f"got {type(getattr(self, name)).__name__}")
    check_box_signs(self.box)
    e = registry.entry(self.controller)
    member = member_of(e.table)
    current = getattr(self, member)
    if e.fixed and any(getattr(current, k) != v for k, v in e.fixed.items()):
        object.__setattr__(self, member, dataclasses.replace(current, **e.fixed))


def _make() -> type:
    fields: list[tuple] = [
        ("controller", str, spec("asmc", "", "Trajectory-tracking controller", choices=registry.CONTROLLERS,
                                 param=Param("TYPE", 0, len(registry.CONTROLLERS) - 1))),
        ("control_rate_hz", float, spec(DEFAULT_CONTROL_RATE_HZ, "Hz", "Control loop rate; 1 to 200 Hz (ESC "
                                        "commands at this rate)", gt=0.0, param=Param("RATE_HZ", 1.0, 200.0))),
    ]
    fields += [(m, e.params_type, dataclasses.field(default_factory=e.params_type))
               for m, e in CONTROLLER_MEMBERS.items()]
    fields += [(m, cls, dataclasses.field(default_factory=cls)) for m, cls in SETTINGS_MEMBERS.items()
               if m != "manual"]
    fields.append(("manual", ManualLimits | None, dataclasses.field(default=None)))
    cls = dataclasses.make_dataclass("ParamConfigs", fields, frozen=True, slots=True,
                                     namespace={"__post_init__": _post_init, "__module__": __name__})
    cls.__doc__ = ("Everything a parameter can change (module doc). Raises ``TypeError`` or "
                   "``ValueError`` on a bad member, an unknown controller name, or a box without "
                   "``min < 0 < max``.")
    return cls


ParamConfigs = _make()


def effective_configs(controller: str = "asmc", *, model: NominalModel | None = None,
                      box: ForceBox | None = None, controller_table: Mapping[str, Any] | None = None,
                      smc_gains: tuple[float, float] | None = None,
                      autopilot: AutopilotConfig | None = None, trajectory: Any = None,
                      control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                      guidance: GuidanceDefaults | None = None, gcs_failsafe: GcsFailsafe | None = None,
                      manual: ManualLimits | None = None) -> Any:
    """A scenario's effective configuration, built as ``registry.make_controller`` builds
    its controllers: ``controller_table`` is the scenario's ``[controller]`` table,
    ``model``/``box`` the vessel's nominal model and force box, ``smc_gains`` the baseline's
    switching gains (``Scenario.smc_gains()``; ``None``: the class defaults), ``trajectory``
    supplies ``NAV_SPEED``/``NAV_TURN_R`` (``GuidanceDefaults.from_trajectory``). Each
    controller member is built by the selected controller's entry when it shares the
    sub-table, else by the sub-table's first entry. Bad tables raise ``ConfigError``."""
    inputs = registry.DesignInputs(model if model is not None else NominalModel(), dict(controller_table or {}),
                                   (lambda: smc_gains) if smc_gains is not None else None)
    selected = registry.entry(controller)
    members = {}
    for m, first in CONTROLLER_MEMBERS.items():
        e = selected if selected.table == first.table else first
        members[m] = e.params(inputs)
    guidance = guidance if guidance is not None else GuidanceDefaults()
    if trajectory is not None:
        guidance = GuidanceDefaults.from_trajectory(trajectory, guidance)
    return ParamConfigs(controller=controller, control_rate_hz=float(control_rate_hz), **members,
                        box=box if box is not None else ForceBox(),
                        autopilot=autopilot if autopilot is not None else AutopilotConfig(),
                        gcs_failsafe=gcs_failsafe if gcs_failsafe is not None else GcsFailsafe(),
                        guidance=guidance, manual=manual)
