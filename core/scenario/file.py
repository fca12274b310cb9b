"""The scenario file: read, TOML, top-level validation, one view per process.

``read_scenario_data(name_or_path)`` gives the raw TOML dict of a shipped name
(``core/scenarios/``) or a path; ``scenario_from_data(data, src, base_dir)`` validates the
top level and the shared parts (vessel file, home, timing) into a ``Scenario``;
``load_scenario`` is both. Each process builds its own part from its view
(``Scenario.autopilot_view()``, ``Scenario.sitl_view()``: ``core.scenario.views``) and
checks it there (``autopilot.setup``, ``sitl.setup``); ``tools.compose`` builds both, so
``usv run``/``reproduce`` reject a bad field of either part before anything starts.
Errors are ``ScenarioError`` naming the file and the field. Rules: docs/scenarios.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from core.fields import ConfigError, is_finite_number, read_table, replace_from_table, spec
from core.geodesy import DEFAULT_HOME, Home
from core.interface import NominalModel
from core.vessel import VesselFileError, VesselModel, load_vessel

from .views import AutopilotView, RobustDesign, SitlView

DEFAULT_SCENARIO = "paper_circle"
SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"
_TOP = {"name", "description", "t_final_s", "control_rate_hz", "substeps", "steady_after_s", "seed", "home",
        "vessel", "environment", "trajectory", "initial_state", "controller", "sensors", "sitl", "autopilot"}
_SCALARS = ("name", "description", "t_final_s", "control_rate_hz", "substeps", "steady_after_s", "seed")
_TABLES = ("environment", "trajectory", "initial_state", "controller", "sensors", "sitl", "autopilot")
#: sub-tables of ``[autopilot]`` read here, not by ``AutopilotConfig``
_AUTOPILOT_SUBTABLES = ("design", "model_error")


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the file and the field."""


@contextlib.contextmanager
def scenario_errors(src: str) -> Iterator[None]:
    """Turn a field error raised while building a part of scenario ``src`` into a
    ``ScenarioError`` naming the file."""
    try:
        yield
    except (ConfigError, VesselFileError) as exc:
        raise ScenarioError(f"{src}: {exc}") from None


@dataclass(frozen=True)
class Scenario:
    """The whole file; a process reads only its view of it."""

    name: str
    description: str
    source: str
    t_final_s: float
    control_rate_hz: float
    substeps: int
    steady_after_s: float
    seed: int
    vessel: VesselModel
    home: Home = DEFAULT_HOME
    environment_table: dict[str, Any] = field(default_factory=dict, repr=False)
    trajectory_table: dict[str, Any] = field(default_factory=dict, repr=False)
    initial_state_table: dict[str, Any] = field(default_factory=dict, repr=False)
    controller: str = "asmc"
    controller_table: dict[str, Any] = field(default_factory=dict, repr=False)
    sensors_table: dict[str, Any] = field(default_factory=dict, repr=False)   # without ``home``
    sitl_table: dict[str, Any] = field(default_factory=dict, repr=False)
    autopilot_table: dict[str, Any] = field(default_factory=dict, repr=False)  # without sub-tables
    #: ``[autopilot.design]``: the disturbance bound (d_u [N], d_r [N m]) the robust design assumes, if declared
    design_disturbance: tuple[float, float] | None = None
    #: ``[autopilot.model_error]``: how the autopilot's nominal model differs from the hull
    model_error: "ModelError" = field(default_factory=lambda: ModelError())

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    def run_length_s(self, tf_s: float | None = None) -> float:
        """``--tf`` if given, else ``t_final_s``; anything but a positive finite length is a
        ``ValueError`` naming the flag."""
        tf = float(tf_s) if tf_s is not None else self.t_final_s
        if not (math.isfinite(tf) and 0 < tf <= MAX_RUN_S):
            raise ValueError(f"--tf must be a positive number of seconds up to {MAX_RUN_S:g}, got {tf_s}")
        return tf

    def _common(self) -> dict[str, Any]:
        return dict(name=self.name, source=self.source, t_final_s=self.t_final_s,
                    control_rate_hz=self.control_rate_hz, steady_after_s=self.steady_after_s, home=self.home)

    def autopilot_model(self):
        """The nominal model the autopilot is given: the vessel file's nominal part, scaled
        by ``[autopilot.model_error]`` (the hull, ``sitl_view``, is never scaled)."""
        return self.model_error.apply(self.vessel.nominal_model())

    def autopilot_view(self, design_disturbance: tuple[float, float] | None = None) -> AutopilotView:
        """What the autopilot reads. ``design_disturbance`` is the robust design's disturbance
        bound when the file declares none (``tools.compose`` passes the simulated
        environment's); with neither the design assumes no disturbance."""
        vs = self.vessel
        dist = self.design_disturbance or design_disturbance or (0.0, 0.0)
        design = RobustDesign(dist[0], dist[1], (vs.d11, vs.quadratic[0], vs.cubic[0]),
                              (vs.d33, vs.quadratic[2], vs.cubic[2]))
        return AutopilotView(**self._common(), vessel_name=vs.name, model=self.autopilot_model(),
                             force_box=vs.force_box(), thrusters=vs.thrusters, controller=self.controller,
                             controller_table=self.controller_table, trajectory_table=self.trajectory_table,
                             settings_table=self.autopilot_table, design=design,
                             nav_rate_hz=_positive(self.sensors_table.get("nav_rate_hz")),
                             nav_model=str(self.sensors_table.get("model", "gnss_ins")), actuator=vs.actuator,
                             r_max_radps=vs.r_max_radps)

    def sitl_view(self) -> SitlView:
        """What the SITL reads: the true vessel, the environment, sensors, start state."""
        return SitlView(**self._common(), vessel=self.vessel, seed=self.seed, substeps=self.substeps,
                        environment_table=self.environment_table, initial_state_table=self.initial_state_table,
                        sensors_table=self.sensors_table, settings_table=self.sitl_table)

    def with_overrides(self, **changes: Any) -> "Scenario":
        return dataclasses.replace(self, **changes)


def shipped_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def read_scenario_data(name_or_path: str | Path) -> tuple[dict[str, Any], str, Path | None]:
    """The raw TOML dict of a shipped scenario name or a ``.toml`` path, the source name
    used in messages, and the folder relative vessel paths are resolved against."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        try:
            text, src, base = path.read_text(), str(path), path.parent
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario file {path}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{path}: not a text file (byte at offset {exc.start} is not UTF-8)") from None
    else:
        ref = SCENARIO_DIR / f"{name_or_path}.toml"
        if not ref.is_file():
            raise ScenarioError(f"unknown scenario {name_or_path!r} (shipped: {', '.join(shipped_scenarios())}; "
                                "or give a .toml path)")
        text, src, base = ref.read_text(), f"scenario {name_or_path}", SCENARIO_DIR
    try:
        return tomllib.loads(text), src, base
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{src}: not valid TOML: {exc}") from None


#: the longest run a scenario or ``--tf`` may ask for (11.6 days; a run's log and the design
#: rules' reference-speed scan grow with it, so a typo of a few zeros is refused, not run)
MAX_RUN_S = 1.0e6


@dataclass(frozen=True, slots=True)
class RunFields:
    """The scenario's top-level scalars, declared once (docs/parameters.md)."""

    name: str = spec("", "", "Scenario name (default: the file's stem)")
    description: str = spec("", "", "One line for listings and reports")
    t_final_s: float = spec(600.0, "s", "Run length t_f of eq (53)", gt=0.0, le=MAX_RUN_S)
    control_rate_hz: float = spec(50.0, "Hz", "Control loop rate (the autopilot's CTRL_RATE_HZ default: 1 to 200 Hz)",
                                  ge=1.0, le=200.0)
    substeps: int = spec(1, "", "Integrator steps per control period", ge=1)
    steady_after_s: float = spec(200.0, "s", "Start of the steady window of the metrics", ge=0.0)
    seed: int = spec(0, "", "Seed of the simulator's random streams")


@dataclass(frozen=True, slots=True)
class DesignFields:
    """``[autopilot.design]``: the disturbance bound the robust design assumes."""

    disturbance_u_N: float = spec(0.0, "N", "Bound on the surge disturbance", ge=0.0)
    disturbance_r_Nm: float = spec(0.0, "N m", "Bound on the yaw disturbance", ge=0.0)


_INERTIA = ("m11", "m22", "m33", "m23", "m32")
_DAMPING = ("d11", "d22", "d33", "d23", "d32", "d11_quad", "d22_quad", "d33_quad")


@dataclass(frozen=True, slots=True)
class ModelError:
    """``[autopilot.model_error]``: factors on the inertia and damping terms of the nominal
    model the autopilot's controllers are built with (the simulated hull is unchanged)."""

    mass_scale: float = spec(1.0, "", "Factor on the nominal inertia terms m11, m22, m33, m23, m32",
                             ge=0.1, le=10.0)
    damping_scale: float = spec(1.0, "", "Factor on the nominal damping terms (linear, coupling, quadratic)",
                                ge=0.1, le=10.0)

    def apply(self, model: NominalModel) -> NominalModel:
        if self.mass_scale == 1.0 and self.damping_scale == 1.0:
            return model
        scaled = {k: getattr(model, k) * self.mass_scale for k in _INERTIA}
        scaled.update({k: getattr(model, k) * self.damping_scale for k in _DAMPING})
        return dataclasses.replace(model, **scaled)


def _positive(v: Any) -> float | None:
    return float(v) if is_finite_number(v) and v > 0 else None


def _model_error(src: str, table: Any) -> ModelError:
    if not isinstance(table, dict):
        raise ScenarioError(f"{src}: [autopilot.model_error] must be a table")
    return ModelError(**_fields(src, ModelError, table, "autopilot.model_error"))


def _fields(src: str, cls: type, table: dict[str, Any], where: str = "") -> dict[str, Any]:
    try:
        return read_table(cls, table, where, error=ScenarioError)
    except ScenarioError as exc:
        raise ScenarioError(f"{src}: {exc}") from None


def _home(src: str, data: dict[str, Any], sensors: dict[str, Any]) -> Home:
    """The scenario's home (origin of the NED frame, for both processes): ``[home]``, or in
    older files ``[sensors].home``; both given must agree."""
    with scenario_errors(src):
        top = replace_from_table(DEFAULT_HOME, data["home"], "home") if "home" in data else None
        old = replace_from_table(DEFAULT_HOME, sensors["home"], "sensors.home") if "home" in sensors else None
    if top is not None and old is not None and top != old:
        raise ScenarioError(f"{src}: field [sensors].home differs from [home]: give the home once, in [home]")
    return top or old or DEFAULT_HOME


def _design(src: str, table: dict[str, Any]) -> tuple[float, float] | None:
    if not isinstance(table, dict):
        raise ScenarioError(f"{src}: [autopilot.design] must be a table")
    if not table:
        return None
    d = DesignFields(**_fields(src, DesignFields, table, "autopilot.design"))
    return d.disturbance_u_N, d.disturbance_r_Nm


def scenario_from_data(data: dict[str, Any], src: str, base_dir: Path | None, vessel: VesselModel | None = None) -> Scenario:
    """Validate the top level and the shared parts of a scenario's TOML dict and build it.
    The processes' own tables are checked when each builds its part (``tools.compose``).
    ``vessel``: the hull itself (a generated one, ``tools.hull_family``) in place of ``[vessel]``."""
    for key in data:
        if key not in _TOP:
            raise ScenarioError(f"{src}: unknown field {key!r} (known: {', '.join(sorted(_TOP))})")
    for key in _TABLES:
        if not isinstance(data.get(key, {}), dict):
            raise ScenarioError(f"{src}: [{key}] must be a table")
    vessel_tab = data.get("vessel", {}) if vessel is None else {"model": vessel.name}
    for key in vessel_tab if isinstance(vessel_tab, dict) else ():
        if key != "model":
            raise ScenarioError(f"{src}: unknown field [vessel].{key} (known: model)")
    if not isinstance(vessel_tab, dict) or "model" not in vessel_tab or not isinstance(vessel_tab["model"], str):
        raise ScenarioError(f"{src}: field [vessel].model must name a vessel (or a .toml path)")
    model_ref = vessel_tab["model"]
    if model_ref.endswith(".toml") and base_dir is not None and not Path(model_ref).is_absolute():
        model_ref = str(Path(base_dir) / model_ref)
    ctrl_tab = data.get("controller", {})
    ctrl_name = ctrl_tab.get("type", "asmc")
    if not isinstance(ctrl_name, str):
        raise ScenarioError(f"{src}: field [controller].type must name a controller, got {ctrl_name!r}")
    sensors = dict(data.get("sensors", {}))
    autopilot = dict(data.get("autopilot", {}))
    sub = {k: autopilot.pop(k) for k in _AUTOPILOT_SUBTABLES if k in autopilot}
    run = RunFields(**{"name": Path(src).stem,
                       **_fields(src, RunFields, {k: data[k] for k in _SCALARS if k in data})})
    if vessel is None:
        try:
            vessel = load_vessel(model_ref)
        except VesselFileError as exc:
            raise ScenarioError(f"{src}: [vessel].model {vessel_tab['model']!r}: {exc}") from None
    return Scenario(
        name=run.name,
        description=run.description,
        source=src,
        t_final_s=run.t_final_s,
        control_rate_hz=run.control_rate_hz,
        substeps=run.substeps,
        steady_after_s=run.steady_after_s,
        seed=run.seed,
        vessel=vessel,
        home=_home(src, data, sensors),
        environment_table=data.get("environment", {}),
        trajectory_table=data.get("trajectory", {}),
        initial_state_table=data.get("initial_state", {}),
        controller=ctrl_name,
        controller_table={k: v for k, v in ctrl_tab.items() if k != "type"},
        sensors_table={k: v for k, v in sensors.items() if k != "home"},
        sitl_table=data.get("sitl", {}),
        autopilot_table=autopilot,
        design_disturbance=_design(src, sub.get("design", {})),
        model_error=_model_error(src, sub.get("model_error", {})),
    )


def load_scenario(name_or_path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """``scenario_from_data(*read_scenario_data(name_or_path))``."""
    return scenario_from_data(*read_scenario_data(name_or_path))
