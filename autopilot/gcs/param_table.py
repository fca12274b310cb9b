"""The autopilot's parameter list, and how parameters map onto the frozen configuration.

Every controller gain, saturation limit, rate, failsafe setting and guidance limit is a
MAVLink parameter (``params.ParamSpec``: id, type, range, unit, description, what a change
resets). The configuration itself stays in frozen dataclasses; this module maps between them.

* ``ParamConfigs``: the configuration objects a parameter can change, in one frozen value:
  the controller name and control rate, ``AsmcParams``, ``SmcParams``, ``LosPidParams``,
  ``ForceBox``, ``AutopilotConfig``, and three small settings objects defined here
  (``GcsFailsafe``, ``GuidanceDefaults``, ``ManualLimits``) for settings no other module owns yet.
* ``effective_configs(...)``: a scenario's effective ``ParamConfigs``, built the way
  ``control.registry.make_controller`` builds its controllers (controller table overrides,
  the vessel's nominal model and force box, the baseline's switching gains, the
  ``[autopilot]`` config, the trajectory's speed and turn radius). It takes explicit
  arguments; it does not import ``tools.scenario``, so this stays a core module.
* ``build_param_table(configs, **overrides) -> ConfigParamTable``: the ``ParamTable``
  whose defaults are the values of ``configs``. Its ``set`` also refuses what the
  configuration would refuse, so PARAM_SET and ``load_params`` refuse at once and report
  the value still in force. There is one source of truth: the specs are
  built from the dataclasses (``dataclasses.fields``) and a table of rows
  ``(param, field, unit, min, max, description, reset)``. Any field without a row must be
  listed in ``EXCLUDED_FIELDS`` with a reason, or the import fails.
* ``apply_changes(configs, changes) -> ApplyResult``: NEW frozen objects
  (``dataclasses.replace``) for the changed parameters. Objects whose parameters did not
  change stay the *same* objects. A change the dataclass refuses (``__post_init__``), or
  that breaks a rule below, is refused with the reason, and the old value stays in force.
* ``markdown_table(table)``: the parameter list for the README.

Names and exclusions
--------------------
Ids are at most 16 characters, with ArduPilot-like prefixes: ``CTRL_`` (controller
selection and rate), ``FRC_`` (force box of eq 2), ``FS_`` (failsafes), ``NAV_`` (mission
guidance defaults), ``MAN_`` (manual limits), ``ASMC_`` (``AsmcParams``, used by ``asmc``
and ``asmc_corrected``), ``SMC_`` (``SmcParams``), ``LOS_`` (``LosPidParams``). The paper's
capital Gamma is ``ASMC_BGAMMA1/2``: ids are upper case, so ``Gamma1`` and ``gamma1`` would
collide. "B" stands for big, as ``ASMC_M`` stands for ``big_m``.

Not parameters (``EXCLUDED_FIELDS``): ``AsmcParams.variant`` (``CTRL_TYPE`` selects it:
``asmc`` is ``"paper"``, ``asmc_corrected`` is ``"corrected"``); the RBF **centres**
``rbf.centres_u/v/r``, which can only be set in the configuration file
(``[controller.asmc] rbf = {centres_u = [...], ...}``): a list is not a MAVLink parameter, and
moving centres in flight changes what the learned ``theta_hat`` means. Only the RBF widths
are parameters. Also excluded are ``AutopilotConfig.nav_extrapolate``, ``node_id``,
``esc_node_id`` and ``node_status_rate_hz``: the estimator's mode and the DroneCAN bus
identity are fixed when the process starts, and they are set in the scenario's ``[autopilot]`` table.

When a change takes effect (the ``reset`` note of each spec)
--------------------------------------------------------------
The control loop drains ``table.pending_changes()`` at a step boundary, calls
``apply_changes`` and hands the new objects to their users. In short:

* a controller gain (``ASMC_*``, ``SMC_*``, ``LOS_*``) applies at the next step. Every
  internal state is kept: adaptive estimates, shunting, auxiliary states and integrators.
  The command therefore changes only by the gain's own effect, with no jump from a reset.
  The LOS+PID integrators hold their force contribution, so changing an I gain changes only
  how fast they move. The gains of a controller that is not running are stored and used when
  ``CTRL_TYPE`` selects it.
* ``CTRL_TYPE`` switches controllers at the next step boundary. The new controller starts
  from its initial state (estimates at ``du0``/``dr0``, integrators and filters at zero),
  and the old one's state is discarded.
* ``CTRL_RATE_HZ`` applies at the next **restart**. The running loop keeps its period,
  because every controller's ``dt``, the allocation and the lockstep tick are built on it.
  The value is stored and saved with the parameters, and ``ApplyResult.restart_required`` names it.
* ``FRC_*`` applies at the next step: the saturation of eq (2), allocation and the LOS+PID
  integrator clamps. No state is reset. The box must keep ``min < 0 < max``: a zero command
  (failsafe, controller start) must lie strictly inside it.
* ``FS_*`` applies at the next failsafe check; a failsafe in progress keeps its action.
* ``NAV_*`` is used when a mission reference is next built (upload, restart of the
  mission). The reference being followed is not re-planned, since re-planning would jump it.
* ``MAN_*`` applies at the next manual step.

Values
------
REAL32 values travel as float32. A change is stored in the configuration as the shortest
decimal that reads back as the same float32 (a GCS sending 0.2 gives ``0.2``, not
``0.20000000298``). A value that rounds to the float32 already in force is no change, and
the object stays the same. Enums and booleans are INT32: ``CTRL_TYPE`` 0 asmc,
1 asmc_corrected, 2 smc_baseline, 3 los_pid; ``FS_GCS_ACTION`` 0 continue, 1 HOLD, 2 RTL.

Units follow docs/otter.md: the yaw law's bracket ("inner", before division by ``g``) is in
kg m^3/s^3, and ``ASMC_DR0``, ``ASMC_SIGMA_R`` and ``SMC_K_R`` are in those units. Where the
paper's gains have no consistent dimension (``ASMC_KS1/2``, ``ASMC_EST_MAX``) the unit is empty.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import numbers
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from core.fields import replace_from_table

from autopilot.config import AutopilotConfig
from autopilot.control.asmc import DEAD_ZONE_RULES, V_DOT_SOURCES, AsmcParams
from core.interface import ForceBox, NominalModel
from autopilot.control.los_pid import LosPidParams
from autopilot.control.registry import CONTROLLERS, asmc_params
from autopilot.control.smc_baseline import SmcParams

from autopilot.guidance.mission import MissionReference
from .params import ParamChange, ParamSpec, ParamTable, ParamType, format_value, to_float32

#: CTRL_TYPE values, in wire order (fixed here: reordering ``registry.CONTROLLERS`` must
#: not silently renumber a saved parameter file).
CTRL_TYPES = ("asmc", "asmc_corrected", "smc_baseline", "los_pid")
if set(CTRL_TYPES) != set(CONTROLLERS):  # pragma: no cover - guards a registry change
    raise ImportError(f"param_table: CTRL_TYPES {CTRL_TYPES} do not match the registry {CONTROLLERS}")
_ASMC_VARIANT = {"asmc": "paper", "asmc_corrected": "corrected"}

#: FS_GCS_ACTION values, in wire order.
GCS_ACTIONS = ("continue", "hold", "rtl")

#: The control rate when a scenario gives none (``tools.scenario``'s default).
DEFAULT_CONTROL_RATE_HZ = 50.0

_MR_DEFAULTS = {k: p.default for k, p in inspect.signature(MissionReference.__init__).parameters.items()
                if p.default is not inspect.Parameter.empty}


def _finite(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


# -- settings objects no other module owns yet --------------------------------------------


@dataclass(frozen=True, slots=True)
class GcsFailsafe:
    """Loss of the ground-station link. ``timeout_s``: time without a GCS HEARTBEAT after
    which ``action`` is taken (``"continue"`` the mission, ``"hold"`` zero thrust, ``"rtl"``
    return to launch). It should arm only once a GCS has been heard, as in ArduPilot.
    The defaults are ArduPilot's 5 s and this autopilot's failsafe behaviour, HOLD."""

    timeout_s: float = 5.0
    action: str = "hold"

    def __post_init__(self) -> None:
        if not (_finite(self.timeout_s) and self.timeout_s > 0.0):
            raise ValueError(f"gcs failsafe: timeout_s must be a finite number > 0, got {self.timeout_s!r}")
        if self.action not in GCS_ACTIONS:
            raise ValueError(f"gcs failsafe: action must be one of {GCS_ACTIONS}, got {self.action!r}")


@dataclass(frozen=True, slots=True)
class GuidanceDefaults:
    """The mission defaults ``MissionReference`` is built with. ``acceptance_radius_m``,
    ``accel_mps2`` and ``loiter_radius_m`` default to ``MissionReference``'s own defaults.
    ``speed_mps`` is the paper circle's 9 m/s and ``turn_radius_m`` is the 10 m of
    ``otter_survey`` (the only shipped scenario that gives one). ``from_trajectory`` takes
    both from a scenario's trajectory."""

    speed_mps: float = 9.0
    acceptance_radius_m: float = float(_MR_DEFAULTS["default_acceptance_radius_m"])
    turn_radius_m: float = 10.0
    accel_mps2: float = float(_MR_DEFAULTS["accel_mps2"])
    loiter_radius_m: float = float(_MR_DEFAULTS["default_loiter_radius_m"])

    def __post_init__(self) -> None:
        for name in ("speed_mps", "turn_radius_m", "accel_mps2", "loiter_radius_m"):
            v = getattr(self, name)
            if not (_finite(v) and v > 0.0):
                raise ValueError(f"guidance: {name} must be a finite number > 0, got {v!r}")
        if not (_finite(self.acceptance_radius_m) and self.acceptance_radius_m >= 0.0):
            raise ValueError(f"guidance: acceptance_radius_m must be a finite number >= 0, "
                             f"got {self.acceptance_radius_m!r}")

    @classmethod
    def from_trajectory(cls, trajectory: Any, base: "GuidanceDefaults | None" = None) -> "GuidanceDefaults":
        """``base`` with the ``speed_mps`` and ``turn_radius_m`` of ``trajectory`` (a
        ``Circle`` has a speed, a ``WaypointPath`` has both). Missing attributes keep
        ``base``'s values."""
        base = base if base is not None else cls()
        changes = {}
        for name in ("speed_mps", "turn_radius_m"):
            v = getattr(trajectory, name, None)
            if _finite(v):
                changes[name] = float(v)
        return dataclasses.replace(base, **changes)


@dataclass(frozen=True, slots=True)
class ManualLimits:
    """The largest surge force and yaw moment a full manual stick commands. The result is
    still saturated by the force box. The defaults are ``ForceBox``'s maxima; ``from_box``
    gives a vessel's."""

    thrust_max_N: float = ForceBox.__dataclass_fields__["tau_u_max_N"].default
    yaw_max_Nm: float = ForceBox.__dataclass_fields__["tau_r_max_Nm"].default

    def __post_init__(self) -> None:
        for name in ("thrust_max_N", "yaw_max_Nm"):
            v = getattr(self, name)
            if not (_finite(v) and v >= 0.0):
                raise ValueError(f"manual: {name} must be a finite number >= 0, got {v!r}")

    @classmethod
    def from_box(cls, box: ForceBox) -> "ManualLimits":
        return cls(float(box.tau_u_max_N), float(box.tau_r_max_Nm))


def check_box_signs(box: ForceBox) -> None:
    """The rule on ``FRC_*``: ``min < 0 < max`` on both axes (``ValueError`` otherwise), so
    that a zero command lies strictly inside the box."""
    for axis, lo, hi, unit in (("surge", box.tau_u_min_N, box.tau_u_max_N, "N"),
                               ("yaw", box.tau_r_min_Nm, box.tau_r_max_Nm, "N m")):
        if not (lo < 0.0 < hi):
            raise ValueError(f"{axis} box needs min < 0 < max: "
                             f"[{format_value(float(lo))}, {format_value(float(hi))}] {unit}")


# -- the configuration in one value ----------------------------------------------------------


_MEMBER_TYPES = {"asmc": AsmcParams, "smc": SmcParams, "los": LosPidParams, "box": ForceBox,
                 "autopilot": AutopilotConfig, "gcs_failsafe": GcsFailsafe, "guidance": GuidanceDefaults,
                 "manual": ManualLimits}


@dataclass(frozen=True, slots=True)
class ParamConfigs:
    """Everything a parameter can change. ``manual`` ``None`` means the box's maxima
    (``ManualLimits.from_box``). When ``controller`` is ``asmc`` or ``asmc_corrected``,
    ``asmc.variant`` is set to match it (``"paper"``/``"corrected"``). For the other controllers
    ``asmc`` is kept as given. Raises ``TypeError`` or ``ValueError`` on a bad member, a
    controller name that is not a ``CTRL_TYPES`` entry, or a box without ``min < 0 < max``."""

    controller: str = "asmc"
    control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ
    asmc: AsmcParams = field(default_factory=AsmcParams)
    smc: SmcParams = field(default_factory=SmcParams)
    los: LosPidParams = field(default_factory=LosPidParams)
    box: ForceBox = field(default_factory=ForceBox)
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    gcs_failsafe: GcsFailsafe = field(default_factory=GcsFailsafe)
    guidance: GuidanceDefaults = field(default_factory=GuidanceDefaults)
    manual: ManualLimits | None = None

    def __post_init__(self) -> None:
        if self.controller not in CTRL_TYPES:
            raise ValueError(f"unknown controller {self.controller!r} (known: {', '.join(CTRL_TYPES)})")
        if not (_finite(self.control_rate_hz) and self.control_rate_hz > 0.0):
            raise ValueError(f"control_rate_hz must be a finite number > 0, got {self.control_rate_hz!r}")
        if self.manual is None and isinstance(self.box, ForceBox):
            object.__setattr__(self, "manual", ManualLimits.from_box(self.box))
        for name, cls in _MEMBER_TYPES.items():
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"ParamConfigs.{name} must be a {cls.__name__}, "
                                f"got {type(getattr(self, name)).__name__}")
        check_box_signs(self.box)
        variant = _ASMC_VARIANT.get(self.controller)
        if variant is not None and self.asmc.variant != variant:
            object.__setattr__(self, "asmc", dataclasses.replace(self.asmc, variant=variant))


def effective_configs(controller: str = "asmc", *, model: NominalModel | None = None,
                      box: ForceBox | None = None, controller_table: Mapping[str, Any] | None = None,
                      smc_gains: tuple[float, float] | None = None,
                      autopilot: AutopilotConfig | None = None, trajectory: Any = None,
                      control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                      guidance: GuidanceDefaults | None = None, gcs_failsafe: GcsFailsafe | None = None,
                      manual: ManualLimits | None = None) -> ParamConfigs:
    """A scenario's effective configuration, built as ``registry.make_controller`` builds
    its controllers. ``controller_table`` is the scenario's ``[controller]`` table (sub-tables
    ``asmc``, ``smc_baseline``, ``los_pid``); ``model`` and ``box`` are the vessel's nominal
    model and force box; ``smc_gains`` are the baseline's switching gains
    (``Scenario.smc_gains()``; ``None`` means ``SmcParams``' defaults, as in ``make_controller``);
    ``trajectory`` supplies the ``NAV_SPEED``/``NAV_TURN_R`` defaults
    (``GuidanceDefaults.from_trajectory``). With a ``tools.scenario.Scenario`` ``sc``::

        effective_configs(sc.controller, model=sc.vessel.nominal_model(),
                          box=sc.vessel.force_box(), controller_table=sc.controller_table,
                          smc_gains=sc.smc_gains(), autopilot=sc.autopilot_config(),
                          trajectory=sc.make_trajectory(), control_rate_hz=sc.control_rate_hz)

    Bad override tables raise ``ConfigError`` naming the field, as the registry does."""
    table = dict(controller_table or {})
    model = model if model is not None else NominalModel()
    asmc = asmc_params(table, _ASMC_VARIANT.get(controller, "paper"))
    k_u, k_r = smc_gains if smc_gains is not None else (SmcParams().k_u_N, SmcParams().k_r_Nm)
    smc = replace_from_table(SmcParams.from_asmc(asmc_params(table, "paper"), k_u, k_r),
                             table.get("smc_baseline", {}), "controller.smc_baseline")
    los = replace_from_table(LosPidParams.from_model(model), table.get("los_pid", {}), "controller.los_pid")
    guidance = guidance if guidance is not None else GuidanceDefaults()
    if trajectory is not None:
        guidance = GuidanceDefaults.from_trajectory(trajectory, guidance)
    return ParamConfigs(controller=controller, control_rate_hz=float(control_rate_hz), asmc=asmc, smc=smc,
                        los=los, box=box if box is not None else ForceBox(),
                        autopilot=autopilot if autopilot is not None else AutopilotConfig(),
                        gcs_failsafe=gcs_failsafe if gcs_failsafe is not None else GcsFailsafe(),
                        guidance=guidance, manual=manual)


# -- the rows ---------------------------------------------------------------------------------
# (param, field, unit, min, max, description, reset). Ranges are sane physical envelopes,
# wide enough for any shipped vessel (the Otter's scaled gains included); strict "> 0"
# fields get a small positive floor so the table itself refuses 0.

_R_ASMC = ("next step; adaptive estimates, shunting, auxiliary and integral states kept "
           "(the command changes only by the gain's own effect)")
_R_ASMC_SHUNT = "next step; the shunting state beta is kept and settles to the new steady state"
_R_ASMC_PRIOR = "next step; the estimate is kept, its leak now pulls towards the new value"
_R_ASMC_CAP = "next step; an estimate above the new cap is projected onto it"
_R_ASMC_RBF = "next step; theta_hat kept, Theta^T Theta changes at once"
_R_SMC = "next step; shunting states and the integral of u_e kept"
_R_LOS = "next step; integrators and derivative filter kept"
_R_LOS_I = "next step; the integrator is held as a force, so only its rate changes (no jump)"

# Rows shared by AsmcParams and SmcParams (prefix added per class).
_SHARED = [
    ("LAMBDA", "lam", "m/s", 0.01, 50.0,
     "Virtual-law gain lambda (9): largest approach speed to the reference (Remark 1: keep "
     "v_ref + lambda below top speed); > 0, 50 m/s is beyond any USV"),
    ("M", "big_m", "m^2", 0.01, 1.0e4,
     "Virtual-law constant M (9): sqrt(M) ~ one hull length, where the approach slows; > 0, up to 100 m"),
    ("GAMMA1", "gamma1", "1/s", 1.0e-3, 10.0,
     "Surge-surface integral gain gamma1 (12); > 0, at most 10 1/s (well below the loop rate)"),
    ("GAMMA2", "gamma2", "1/s", 1.0e-3, 10.0,
     "Sway-surface gain gamma2 (22); > 0, at most 10 1/s"),
    ("EPS1", "eps1", "m/s", 1.0e-4, 100.0,
     "Surge boundary-layer width eps1 of the switching term in s1; > 0"),
    ("EPS2", "eps2", "m/s^2", 1.0e-5, 100.0,
     "Sway boundary-layer width eps2 of the switching term in s2; > 0"),
    ("RHO1", "rho1", "N s/m", 0.0, 1.0e5, "Surge reaching gain rho1, force per m/s of s1; >= 0"),
    ("RHO2", "rho2", "kg m^2/s", 0.0, 1.0e5, "Yaw reaching gain rho2 on s2; >= 0"),
    ("A_U", "A_u", "1/s", 0.0, 1.0e3, "Decay rate A of the surge shunting model (13); >= 0"),
    ("B_U", "B_u", "m/s", 0.0, 1.0e3,
     "Upper bound B of the surge shunting model (13); keep B = D (errata row 6); >= 0"),
    ("D_U", "D_u", "m/s", 0.0, 1.0e3, "Lower bound D of the surge shunting model (13); >= 0"),
    ("A_R", "A_r", "1/s", 0.0, 1.0e3, "Decay rate A of the yaw shunting model (25); >= 0"),
    ("B_R", "B_r", "m/s^2", 0.0, 1.0e3,
     "Upper bound B of the yaw shunting model (25); keep B = D (errata row 6); >= 0"),
    ("D_R", "D_r", "m/s^2", 0.0, 1.0e3, "Lower bound D of the yaw shunting model (25); >= 0"),
    ("G_MIN", "g_min_mps", "m/s", 1.0e-3, 100.0,
     "Guard on the yaw-law coefficient, |g| >= g_min (Remark 3, errata row 9); > 0"),
]
_SHARED_RESET = {"A_u": _R_ASMC_SHUNT, "B_u": _R_ASMC_SHUNT, "D_u": _R_ASMC_SHUNT,
                 "A_r": _R_ASMC_SHUNT, "B_r": _R_ASMC_SHUNT, "D_r": _R_ASMC_SHUNT}

_ASMC_ONLY = [
    ("ASMC_BGAMMA1", "Gamma1", "N/m", 0.0, 1.0e5,
     "Adaptation gain Gamma1 (capital) of the surge disturbance bound du_hat (17); 0 freezes it", _R_ASMC),
    ("ASMC_KAPPA1", "kappa1", "m/(N s)", 0.0, 100.0,
     "Leak kappa1 of the du_hat law (17), towards ASMC_DU0; >= 0", _R_ASMC),
    ("ASMC_DU0", "du0", "N", 0.0, 1.0e5,
     "Prior du0 of the surge disturbance bound: initial du_hat and leak target (17); >= 0", _R_ASMC_PRIOR),
    ("ASMC_BGAMMA2", "Gamma2", "kg m^2/s^2", 0.0, 1.0e5,
     "Adaptation gain Gamma2 (capital) of the yaw disturbance bound dr_hat (29); 0 freezes it", _R_ASMC),
    ("ASMC_KAPPA2", "kappa2", "s/(kg m^2)", 0.0, 100.0,
     "Leak kappa2 of the dr_hat law (29), towards ASMC_DR0; >= 0", _R_ASMC),
    ("ASMC_DR0", "dr0", "kg m^3/s^3", 0.0, 1.0e5,
     "Prior dr0 of the yaw disturbance bound: initial dr_hat and leak target (29); >= 0", _R_ASMC_PRIOR),
    ("ASMC_VARSIGMA1", "varsigma1", "kg/m^2", 0.0, 1.0e6,
     "MLP adaptation gain varsigma1 of theta1_hat (19); Table 2's zeta_1 (errata row 4); >= 0", _R_ASMC),
    ("ASMC_PHI1", "phi1", "m^2/(kg s)", 0.0, 1.0e3, "Leak phi1 of the theta1_hat law (19); >= 0", _R_ASMC),
    ("ASMC_VARSIGMA2", "varsigma2", "kg s^2", 0.0, 1.0e6,
     "MLP adaptation gain varsigma2 of theta2_hat (31); Table 2's zeta_2 (errata row 4); >= 0", _R_ASMC),
    ("ASMC_PHI2", "phi2", "1/(kg s^3)", 0.0, 1.0e3, "Leak phi2 of the theta2_hat law (31); >= 0", _R_ASMC),
    ("ASMC_KZETA_U", "K_zeta_u", "1/s", 0.0, 1.0e3,
     "Decay rate K of the surge auxiliary system zeta_u (20); >= 0", _R_ASMC),
    ("ASMC_SIGMA_U", "sigma_u", "N", 0.0, 1.0e5, "Dead zone sigma of zeta_u (20); >= 0", _R_ASMC),
    ("ASMC_KS1", "ks1", "", 0.0, 1.0e3, "Gain k_s1 of zeta_u in the surge law (21); >= 0", _R_ASMC),
    ("ASMC_KZETA_R", "K_zeta_r", "1/s", 0.0, 1.0e3,
     "Decay rate K of the yaw auxiliary system zeta_r (32); >= 0", _R_ASMC),
    ("ASMC_SIGMA_R", "sigma_r", "kg m^3/s^3", 0.0, 1.0e5, "Dead zone sigma of zeta_r (32); >= 0", _R_ASMC),
    ("ASMC_KS2", "ks2", "", 0.0, 1.0e3, "Gain k_s2 of zeta_r in the yaw law (33); >= 0", _R_ASMC),
    ("ASMC_DZ_RULE", "dead_zone_rule", "", 0, 1,
     "Auxiliary state inside its dead zone (errata row 3)", _R_ASMC),
    ("ASMC_VDOT_SRC", "v_dot_source", "", 0, 1,
     "Sway acceleration v_dot in s2 (errata row 8; IMU or nominal f_v)", _R_ASMC),
    ("ASMC_EST_MAX", "estimate_max", "", 1.0, 1.0e9,
     "Upper bound of the adaptive estimates' projection (never reached in shipped scenarios)", _R_ASMC_CAP),
    ("ASMC_RBF_W_U", "rbf.width_u", "m/s", 0.01, 100.0,
     "RBF node width in u (errata row 7); centres are configuration-file only", _R_ASMC_RBF),
    ("ASMC_RBF_W_V", "rbf.width_v", "m/s", 0.01, 100.0,
     "RBF node width in v (errata row 7); centres are configuration-file only", _R_ASMC_RBF),
    ("ASMC_RBF_W_R", "rbf.width_r", "rad/s", 0.001, 10.0,
     "RBF node width in r (errata row 7); centres are configuration-file only", _R_ASMC_RBF),
]

_SMC_ONLY = [
    ("SMC_K_U", "k_u_N", "N", 0.0, 1.0e6,
     "Switching gain k_u of sat(s1/eps1): 1.2 x the surge uncertainty bound (switching_gains); >= 0", _R_SMC),
    ("SMC_K_R", "k_r_Nm", "kg m^3/s^3", 0.0, 1.0e6,
     "Switching gain k_r of sat(s2/eps2), before division by g (N m x m/s); >= 0", _R_SMC),
]

_LOS = [
    ("LOS_LA_TIME", "lookahead_time_s", "s", 0.0, 60.0,
     "Lookahead time: Delta = max(LOS_LA_MIN, LOS_LA_TIME x U_ref); >= 0", _R_LOS),
    ("LOS_LA_MIN", "lookahead_min_m", "m", 0.1, 1000.0, "Shortest lookahead distance Delta; > 0", _R_LOS),
    ("LOS_K_ALONG", "k_along_per_s", "1/s", 0.0, 10.0,
     "Along-track catch-up: U_cmd = U_ref - k e_along; >= 0", _R_LOS),
    ("LOS_SPEED_MAX", "speed_max_mps", "m/s", 0.05, 30.0, "Clamp on the speed command U_cmd; > 0", _R_LOS),
    ("LOS_REF_SPD_MIN", "ref_speed_min_mps", "m/s", 1.0e-6, 10.0,
     "Reference speed below which it is at rest (the course then points at it); > 0", _R_LOS),
    ("LOS_BETA_SPD_MIN", "sideslip_min_speed_mps", "m/s", 0.01, 10.0,
     "Floor on u in the sideslip beta = atan2(v, u); > 0", _R_LOS),
    ("LOS_K_PSI", "k_psi_per_s", "1/s", 1.0e-3, 100.0,
     "Heading P gain: turn-rate command per rad of heading error; > 0", _R_LOS),
    ("LOS_RATE_MAX", "r_max_radps", "rad/s", 1.0e-3, 10.0, "Clamp on the turn-rate command; > 0", _R_LOS),
    ("LOS_RATE_P", "rate_kp_Nms_per_rad", "N m s/rad", 0.0, 1.0e6, "Turn-rate PID: P gain; >= 0", _R_LOS),
    ("LOS_RATE_I", "rate_ki_Nm_per_rad", "N m/rad", 0.0, 1.0e6, "Turn-rate PID: I gain; >= 0", _R_LOS_I),
    ("LOS_RATE_D", "rate_kd_Nms2_per_rad", "N m s^2/rad", 0.0, 1.0e6, "Turn-rate PID: D gain; >= 0", _R_LOS),
    ("LOS_RATE_FLTD", "rate_d_filter_hz", "Hz", 0.01, 500.0,
     "Low-pass cut-off on the rate error's derivative; > 0", "next step; the filter state is kept"),
    ("LOS_RATE_FF_CPL", "rate_ff_coupling", "", 0, 1,
     "Turn-rate feed-forward: 1 -m33 f_r(u, v, r_cmd) with the hull coupling, 0 d33 r_cmd only", _R_LOS),
    ("LOS_SPD_P", "speed_kp_Ns_per_m", "N s/m", 0.0, 1.0e6, "Speed PI: P gain; >= 0", _R_LOS),
    ("LOS_SPD_I", "speed_ki_N_per_m", "N/m", 0.0, 1.0e6, "Speed PI: I gain; >= 0", _R_LOS_I),
]

_R_FRC = "next step (saturation, allocation, LOS+PID integrator clamps); no state reset"
_FRC = [
    ("FRC_U_MIN", "tau_u_min_N", "N", -1.0e6, 0.0,
     "Surge force box, eq (2): lower limit (astern); must stay < 0", _R_FRC),
    ("FRC_U_MAX", "tau_u_max_N", "N", 0.0, 1.0e6,
     "Surge force box, eq (2): upper limit (ahead); must stay > 0", _R_FRC),
    ("FRC_R_MIN", "tau_r_min_Nm", "N m", -1.0e6, 0.0,
     "Yaw moment box, eq (2): lower limit (to port); must stay < 0", _R_FRC),
    ("FRC_R_MAX", "tau_r_max_Nm", "N m", 0.0, 1.0e6,
     "Yaw moment box, eq (2): upper limit (to starboard); must stay > 0", _R_FRC),
]

_R_FS = "next failsafe check; a failsafe in progress keeps its action"
_AUTOPILOT = [
    ("FS_NAV_TIMEOUT", "nav_timeout_s", "s", 0.02, 60.0,
     "Navigation older than this trips the failsafe (zero thrust); 20 ms to 1 min", _R_FS),
    ("FS_SRC_TIMEOUT", "source_timeout_s", "s", 0.1, 600.0,
     "No MAVLink input from the navigation source for this long trips the failsafe (zero thrust)", _R_FS),
]
_GCS = [
    ("FS_GCS_TIMEOUT", "timeout_s", "s", 1.0, 600.0,
     "No GCS heartbeat for this long takes FS_GCS_ACTION (armed once a GCS was heard); 1 s to 10 min", _R_FS),
    ("FS_GCS_ACTION", "action", "", 0, 2, "Action on GCS link loss", _R_FS),
]

_R_NAV = "next mission reference built (upload, mission restart); the one followed is not re-planned"
_GUIDANCE = [
    ("NAV_SPEED", "speed_mps", "m/s", 0.05, 20.0,
     "Mission default speed (DO_CHANGE_SPEED -2 returns to it); > 0, at most 20 m/s", _R_NAV),
    ("NAV_ACCEPT_R", "acceptance_radius_m", "m", 0.0, 1000.0,
     "Default waypoint acceptance radius (a waypoint's param2 = 0); >= 0", _R_NAV),
    ("NAV_TURN_R", "turn_radius_m", "m", 0.1, 1000.0,
     "Minimum turn radius of fillets and loiter entries; tighter corners become stops; > 0", _R_NAV),
    ("NAV_ACCEL", "accel_mps2", "m/s^2", 0.01, 10.0,
     "Along-path acceleration and braking of the mission speed profile; > 0, at most 1 g", _R_NAV),
    ("NAV_LOITER_R", "loiter_radius_m", "m", 0.1, 1.0e4,
     "Default loiter radius (a loiter's param3 = 0), at least NAV_TURN_R; > 0", _R_NAV),
]
_R_MAN = "next manual step; nothing reset"
_MANUAL = [
    ("MAN_THR_MAX", "thrust_max_N", "N", 0.0, 1.0e6,
     "Surge force of a full manual throttle stick (then saturated by FRC_U_*); >= 0", _R_MAN),
    ("MAN_YAW_MAX", "yaw_max_Nm", "N m", 0.0, 1.0e6,
     "Yaw moment of a full manual steering stick (then saturated by FRC_R_*); >= 0", _R_MAN),
]
_TOP = [
    ("CTRL_TYPE", "controller", "", 0, len(CTRL_TYPES) - 1, "Trajectory-tracking controller",
     "next step boundary: switches controllers, the new one starts from its initial state"),
    ("CTRL_RATE_HZ", "control_rate_hz", "Hz", 1.0, 200.0,
     "Control loop rate; 1 to 200 Hz (ESC commands at this rate)",
     "applies at restart; the running loop keeps its period (stored and saved)"),
]

#: Fields that are deliberately not parameters: ``(class name, field) -> reason``.
EXCLUDED_FIELDS: Mapping[tuple[str, str], str] = types.MappingProxyType({
    ("AsmcParams", "variant"): "selected by CTRL_TYPE (asmc: paper, asmc_corrected: corrected)",
    ("GaussianGrid", "centres_u"): "configuration file only ([controller.asmc] rbf); a list, and "
                                   "moving centres changes what theta_hat means",
    ("GaussianGrid", "centres_v"): "configuration file only ([controller.asmc] rbf)",
    ("GaussianGrid", "centres_r"): "configuration file only ([controller.asmc] rbf)",
    ("AutopilotConfig", "nav_extrapolate"): "estimator mode, fixed at start ([autopilot] table)",
    ("AutopilotConfig", "start_mode"): "the mode at start ([autopilot] table); the GCS changes modes",
    ("AutopilotConfig", "start_armed"): "arming at start ([autopilot] table); the GCS arms and disarms",
    ("AutopilotConfig", "signing_passphrase"): "a secret: never served as a parameter ([autopilot] table or SETUP_SIGNING)",
    ("AutopilotConfig", "node_id"): "DroneCAN bus identity, fixed at start ([autopilot] table)",
    ("AutopilotConfig", "esc_node_id"): "DroneCAN bus identity, fixed at start ([autopilot] table)",
    ("AutopilotConfig", "node_status_rate_hz"): "DroneCAN NodeStatus rate, fixed at start ([autopilot] table)",
})


# -- bindings: a parameter and the field it maps to ----------------------------------------


@dataclass(frozen=True, slots=True)
class _Binding:
    name: str
    target: str                    # ParamConfigs attribute ("" : ParamConfigs itself)
    path: tuple[str, ...]          # field path inside the target, e.g. ("rbf", "width_u")
    unit: str
    min: float
    max: float
    description: str
    reset: str
    kind: str = "real"             # "real", "enum", "bool"
    choices: tuple[str, ...] = ()  # enum values, in wire order

    @property
    def ptype(self) -> ParamType:
        return ParamType.REAL32 if self.kind == "real" else ParamType.INT32

    def read(self, configs: ParamConfigs) -> Any:
        obj: Any = configs if not self.target else getattr(configs, self.target)
        for p in self.path:
            obj = getattr(obj, p)
        return obj

    def to_param(self, value: Any) -> float | int:
        """A configuration value as the parameter value."""
        if self.kind == "enum":
            if value not in self.choices:
                raise ValueError(f"{self.name}: {value!r} is not one of {self.choices}")
            return self.choices.index(value)
        if self.kind == "bool":
            return int(bool(value))
        return float(value)

    def to_config(self, value: float | int) -> Any:
        """A parameter value (already range-checked) as the configuration value."""
        if self.kind == "enum":
            return self.choices[int(value)]
        if self.kind == "bool":
            return bool(int(value))
        return float(format_value(to_float32(float(value))))

    def in_force(self, configs: ParamConfigs) -> float | int:
        """The parameter value of ``configs`` as a table holds it (REAL32: float32)."""
        v = self.to_param(self.read(configs))
        return to_float32(v) if self.kind == "real" else v

    def same(self, a: float | int, b: float | int) -> bool:
        """Whether two parameter values are the same value in force."""
        if self.kind == "real":
            return to_float32(float(a)) == to_float32(float(b))
        return int(a) == int(b)

    def full_description(self) -> str:
        if self.kind == "enum":
            return f"{self.description}: " + ", ".join(f"{i} {c}" for i, c in enumerate(self.choices))
        return self.description


# Enum values in wire order, fixed here (a reordered tuple elsewhere must not renumber them).
_DZ_RULES = ("leak", "paper")
_VDOT_SOURCES = ("measured", "model")
if set(_DZ_RULES) != set(DEAD_ZONE_RULES) or set(_VDOT_SOURCES) != set(V_DOT_SOURCES):  # pragma: no cover
    raise ImportError("param_table: ASMC enum values do not match autopilot.control.asmc")
_ENUMS = {("asmc", "dead_zone_rule"): _DZ_RULES, ("asmc", "v_dot_source"): _VDOT_SOURCES,
          ("gcs_failsafe", "action"): GCS_ACTIONS, ("", "controller"): CTRL_TYPES}
_BOOLS = {("los", "rate_ff_coupling")}


def _bind(target: str, row: tuple) -> _Binding:
    name, fpath, unit, lo, hi, desc, reset = row
    path = tuple(fpath.split("."))
    key = (target, fpath)
    if key in _ENUMS:
        if (lo, hi) != (0, len(_ENUMS[key]) - 1):  # pragma: no cover - a row typo
            raise ImportError(f"param_table: {name} range must be 0..{len(_ENUMS[key]) - 1}")
        return _Binding(name, target, path, unit, lo, hi, desc, reset, "enum", _ENUMS[key])
    if key in _BOOLS:
        return _Binding(name, target, path, unit, lo, hi, desc, reset, "bool")
    return _Binding(name, target, path, unit, lo, hi, desc, reset)


def _covered(cls: type, target: str, rows: list[tuple]) -> list[_Binding]:
    """Bindings for every field of ``cls`` (nested dataclasses: their fields), in field
    order; each field needs a row or an ``EXCLUDED_FIELDS`` entry (checked at import)."""
    by_field = {r[1]: r for r in rows}
    out = []
    for f in dataclasses.fields(cls):
        ftype = f.default_factory if f.default_factory is not dataclasses.MISSING else None
        if isinstance(ftype, type) and dataclasses.is_dataclass(ftype):
            for sub in dataclasses.fields(ftype):
                key = f"{f.name}.{sub.name}"
                if key in by_field:
                    out.append(_bind(target, by_field.pop(key)))
                elif (ftype.__name__, sub.name) not in EXCLUDED_FIELDS:
                    raise ImportError(f"param_table: {cls.__name__}.{key} has no parameter and no exclusion")
            continue
        if f.name in by_field:
            out.append(_bind(target, by_field.pop(f.name)))
        elif (cls.__name__, f.name) not in EXCLUDED_FIELDS:
            raise ImportError(f"param_table: {cls.__name__}.{f.name} has no parameter and no exclusion")
    if by_field:
        raise ImportError(f"param_table: rows for unknown {cls.__name__} fields {sorted(by_field)}")
    return out


def _shared_rows(prefix: str, reset: str, extra: list[tuple]) -> list[tuple]:
    rows = [(f"{prefix}_{suffix}", fname, unit, lo, hi, desc,
             _SHARED_RESET.get(fname, reset) if prefix == "ASMC" else reset)
            for suffix, fname, unit, lo, hi, desc in _SHARED]
    return rows + list(extra)


def _all_bindings() -> tuple[_Binding, ...]:
    top = [_bind("", r) for r in _TOP]
    groups = [
        top,
        _covered(ForceBox, "box", _FRC),
        _covered(AutopilotConfig, "autopilot", _AUTOPILOT),
        _covered(GcsFailsafe, "gcs_failsafe", _GCS),
        _covered(GuidanceDefaults, "guidance", _GUIDANCE),
        _covered(ManualLimits, "manual", _MANUAL),
        _covered(AsmcParams, "asmc", _shared_rows("ASMC", _R_ASMC, _ASMC_ONLY)),
        _covered(SmcParams, "smc", _shared_rows("SMC", _R_SMC, _SMC_ONLY)),
        _covered(LosPidParams, "los", _LOS),
    ]
    out = tuple(b for g in groups for b in g)
    names = [b.name for b in out]
    if len(set(names)) != len(names):  # pragma: no cover - a row typo
        raise ImportError("param_table: duplicate parameter names")
    return out


_BINDINGS: tuple[_Binding, ...] = _all_bindings()
_BY_NAME: dict[str, _Binding] = {b.name: b for b in _BINDINGS}
_TARGETS: tuple[str, ...] = tuple(dict.fromkeys(b.target for b in _BINDINGS))

#: Parameter name -> ``(ParamConfigs attribute, field path)``; ``""`` is ParamConfigs itself.
PARAM_FIELDS: Mapping[str, tuple[str, str]] = types.MappingProxyType(
    {b.name: (b.target, ".".join(b.path)) for b in _BINDINGS})
#: Parameters whose change waits for a restart.
RESTART_PARAMS = frozenset({"CTRL_RATE_HZ"})


def _spec(b: _Binding, default: float | int) -> ParamSpec:
    return ParamSpec(b.name, default, b.min, b.max, b.unit, b.full_description(), b.ptype, b.reset)


# The static ranges, as a table (its defaults are the minima): ``apply_changes`` checks
# values exactly as the live table does, and names the range the same way.
_RANGES = ParamTable(_spec(b, b.min) for b in _BINDINGS)


def param_specs(configs: ParamConfigs | None = None) -> tuple[ParamSpec, ...]:
    """The specs, in ``param_index`` order, with defaults from ``configs`` (``ParamConfigs()``
    by default). A configured value outside a parameter's range raises ``ValueError``
    naming the parameter."""
    configs = configs if configs is not None else ParamConfigs()
    out = []
    for b in _BINDINGS:
        value = b.to_param(b.read(configs))
        try:
            out.append(_spec(b, value))
        except ValueError as exc:
            raise ValueError(f"configured value of {b.name} ({'.'.join((b.target,) + b.path).lstrip('.')} = "
                             f"{b.read(configs)!r}) cannot be a parameter default: {exc}") from None
    return tuple(out)


def param_values(configs: ParamConfigs) -> dict[str, float | int]:
    """The parameter values ``configs`` implies, in ``param_index`` order (unrounded)."""
    return {b.name: b.to_param(b.read(configs)) for b in _BINDINGS}


# -- applying changes --------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Refusal:
    """A change not applied: ``value`` asked for, ``value_in_force`` (the parameter value of
    the configuration still in force, as a table holds it; ``None`` for an unknown name)
    and why."""

    name: str
    value: Any
    value_in_force: float | int | None
    reason: str


@dataclass(frozen=True, slots=True)
class ApplyResult:
    """What ``apply_changes`` did. ``configs``: the configuration now in force (the input
    object itself when nothing changed); ``applied``: parameters that changed it, in order;
    ``resets``: ``(name, reset note)`` of each applied one; ``refused``: changes not applied;
    ``restart_required``: applied parameters that act only after a restart;
    ``controller_switched``: ``CTRL_TYPE`` selected another controller."""

    configs: ParamConfigs
    applied: tuple[str, ...] = ()
    resets: tuple[tuple[str, str], ...] = ()
    refused: tuple[Refusal, ...] = ()
    restart_required: tuple[str, ...] = ()
    controller_switched: bool = False

    @property
    def ok(self) -> bool:
        return not self.refused


def _items(changes: Any) -> list[tuple[Any, Any]]:
    if isinstance(changes, Mapping):
        return list(changes.items())
    out = []
    for c in changes:
        if isinstance(c, ParamChange):
            out.append((c.name, c.new))
        else:
            name, value = c
            out.append((name, value))
    return out


def _nested_replace(obj: Any, path: tuple[str, ...], value: Any) -> Any:
    if len(path) == 1:
        return dataclasses.replace(obj, **{path[0]: value})
    return dataclasses.replace(obj, **{path[0]: _nested_replace(getattr(obj, path[0]), path[1:], value)})


def _validated(target: str, obj: Any) -> Any:
    if target == "box":
        check_box_signs(obj)
    return obj


def _build(target: str, base: Any, updates: list[tuple[_Binding, Any]]) -> Any:
    """``base`` with every update applied in one ``replace`` (nested members, e.g. ``rbf``,
    in one ``replace`` each); ``ValueError`` or ``TypeError`` when the result is refused."""
    top: dict[str, Any] = {}
    nested: dict[str, list[tuple[tuple[str, ...], Any]]] = {}
    for b, value in updates:
        if len(b.path) == 1:
            top[b.path[0]] = value
        else:
            nested.setdefault(b.path[0], []).append((b.path[1:], value))
    for member, subs in nested.items():
        obj = getattr(base, member)
        for path, value in subs:
            obj = _nested_replace(obj, path, value)
        top[member] = obj
    return _validated(target, dataclasses.replace(base, **top))


def apply_changes(configs: ParamConfigs,
                  changes: Mapping[str, Any] | Iterable[ParamChange] | Iterable[tuple[str, Any]]) -> ApplyResult:
    """NEW frozen objects for the changed parameters (module doc). ``changes`` is a mapping
    ``name -> value``, ``table.pending_changes()`` or ``(name, value)`` pairs. Each change is
    checked as the table checks it (known name, number, range, integer), then applied.
    The changes to one object are applied together when the combination is valid. Otherwise
    they are applied one at a time in the given order, and each one the dataclass (or the box
    rule) refuses is reported with its reason, keeping the previous value. Objects with
    no applied change stay the same objects (``is``). A refused change leaves the caller to
    put the value in force back into its table (``revert_refused``)."""
    if not isinstance(configs, ParamConfigs):
        raise TypeError(f"apply_changes needs a ParamConfigs, got {type(configs).__name__}")
    items = _items(changes)
    refused: list[Refusal] = []
    pending: dict[str, dict[str, tuple[_Binding, Any, Any]]] = {}  # target -> name -> (b, cfg value, asked)
    for name, value in items:
        b = _BY_NAME.get(name) if isinstance(name, str) else None
        held, reason = _RANGES.check(name, value)
        if b is None or held is None:
            refused.append(Refusal(str(name), value, None if b is None else b.in_force(configs), reason))
            continue
        per_target = pending.setdefault(b.target, {})
        per_target.pop(name, None)  # the last value for a name wins, in its new position
        per_target[name] = (b, b.to_config(held), value)

    new_objs: dict[str, Any] = {}
    applied: list[str] = []
    for target in _TARGETS:
        entries = pending.get(target)
        if not entries:
            continue
        base = configs if not target else getattr(configs, target)
        # changes equal to the value in force are no changes
        todo = [(b, v, asked) for b, v, asked in entries.values()
                if not b.same(b.to_param(v), b.to_param(b.read(configs)))]
        if not todo:
            continue
        if not target:  # the ParamConfigs scalars: validated when the new ParamConfigs is built
            new_objs.update({b.path[0]: v for b, v, _ in todo})
            applied.extend(b.name for b, _, _ in todo)
            continue
        try:
            new_objs[target] = _build(target, base, [(b, v) for b, v, _ in todo])
            applied.extend(b.name for b, _, _ in todo)
        except (ValueError, TypeError):
            obj = base
            for b, v, asked in todo:
                try:
                    obj = _build(target, obj, [(b, v)])
                    applied.append(b.name)
                except (ValueError, TypeError) as exc:
                    refused.append(Refusal(b.name, asked, b.in_force(configs), f"{b.name}: {exc}"))
            if obj is not base:
                new_objs[target] = obj

    if not new_objs:
        return ApplyResult(configs, (), (), tuple(refused))
    try:
        new_configs = dataclasses.replace(configs, **new_objs)
    except (ValueError, TypeError) as exc:  # only a top-level combination gets here
        names = tuple(applied)
        refused.extend(Refusal(n, None, _BY_NAME[n].in_force(configs), f"{n}: {exc}")
                       for n in names)
        return ApplyResult(configs, (), (), tuple(refused))
    order = {n: i for i, (n, _) in enumerate(items) if isinstance(n, str)}
    applied.sort(key=lambda n: order.get(n, 0))
    return ApplyResult(
        new_configs, tuple(applied), tuple((n, _BY_NAME[n].reset) for n in applied), tuple(refused),
        tuple(n for n in applied if n in RESTART_PARAMS), new_configs.controller != configs.controller)


def revert_refused(table: ParamTable, result: ApplyResult) -> tuple[str, ...]:
    """Put the values in force back into ``table`` for every refused change. The returned
    names are those whose table value changed; the caller announces each with a
    PARAM_VALUE (``ParamService.value_message(table.index_of(name))``). The pending change
    this queues is a no-op for ``apply_changes``."""
    out = []
    for r in result.refused:
        if r.value_in_force is None or r.name not in table:
            continue
        before = table.get(r.name)
        if table.set(r.name, r.value_in_force).ok and table.get(r.name) != before:
            out.append(r.name)
    return tuple(out)


# -- the table ---------------------------------------------------------------------------------


class ConfigParamTable(ParamTable):
    """A ``ParamTable`` built from a ``ParamConfigs`` whose ``set`` (so also PARAM_SET and
    ``load_params``) also refuses values the configuration would refuse. Examples are
    ``FRC_U_MIN = 0`` and anything a dataclass's ``__post_init__`` rejects, checked against the
    values in force of the same object. A refused PARAM_SET is then answered with the old
    value, as the protocol asks, instead of being reverted at the next step."""

    def __init__(self, configs: ParamConfigs) -> None:
        if not isinstance(configs, ParamConfigs):
            raise TypeError(f"ConfigParamTable needs a ParamConfigs, got {type(configs).__name__}")
        self._base = configs
        super().__init__(param_specs(configs))

    @property
    def base_configs(self) -> ParamConfigs:
        """The configuration the table was built from (its defaults)."""
        return self._base

    def configs_in_force(self) -> ParamConfigs:
        """``base_configs`` with every value in force applied."""
        return apply_changes(self._base, self.snapshot()).configs

    def check(self, name: Any, value: Any) -> tuple[float | int | None, str]:
        held, reason = ParamTable.check(self, name, value)
        if held is None:
            return held, reason
        b = _BY_NAME[name]
        values = {x.name: self.get(x.name) for x in _BINDINGS if x.target == b.target}
        values.pop(name)
        values[name] = held
        result = apply_changes(self._base, values)
        for r in result.refused:
            if r.name == name:
                return None, r.reason
        return held, ""


def build_param_table(configs: ParamConfigs | None = None, *, controller: str | None = None,
                      control_rate_hz: float | None = None, asmc: AsmcParams | None = None,
                      smc: SmcParams | None = None, los: LosPidParams | None = None,
                      box: ForceBox | None = None, autopilot: AutopilotConfig | None = None,
                      gcs_failsafe: GcsFailsafe | None = None, guidance: GuidanceDefaults | None = None,
                      manual: ManualLimits | None = None) -> ConfigParamTable:
    """The parameter table whose defaults are ``configs`` (``ParamConfigs()`` when ``None``;
    a scenario's: ``effective_configs``), with any of its members replaced by the
    keyword arguments. When ``configs`` is ``None`` and ``manual`` is not given, the manual limits
    follow ``box``."""
    kw = {k: v for k, v in (("controller", controller), ("control_rate_hz", control_rate_hz), ("asmc", asmc),
                            ("smc", smc), ("los", los), ("box", box), ("autopilot", autopilot),
                            ("gcs_failsafe", gcs_failsafe), ("guidance", guidance), ("manual", manual))
          if v is not None}
    configs = ParamConfigs(**kw) if configs is None else (dataclasses.replace(configs, **kw) if kw else configs)
    return ConfigParamTable(configs)


# -- documentation -------------------------------------------------------------------------------


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown_table(table: ParamTable, *, with_exclusions: bool = False) -> str:
    """The parameter list as a Markdown table, one row per parameter in index order:
    name, default, range, unit, type, description, what a change does. With
    ``with_exclusions``, a list of the fields that are not parameters follows it."""
    lines = ["| Parameter | Default | Range | Unit | Type | Description | On change |",
             "|---|---|---|---|---|---|---|"]
    for s in table.specs:
        b = _BY_NAME.get(s.name)
        default = format_value(s.default)
        if b is not None and b.kind == "enum":
            default = f"{s.default} ({b.choices[int(s.default)]})"
        rng = f"{format_value(s.min)} .. {format_value(s.max)}"
        lines.append(f"| `{s.name}` | {default} | {rng} | {_cell(s.unit) or '-'} | {s.type.name} | "
                     f"{_cell(s.description)} | {_cell(s.reset) or '-'} |")
    text = "\n".join(lines) + "\n"
    if with_exclusions:
        text += "\nNot parameters:\n\n" + "".join(
            f"- `{cls}.{fname}`: {reason}\n" for (cls, fname), reason in EXCLUDED_FIELDS.items())
    return text
