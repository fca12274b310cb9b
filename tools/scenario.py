"""A scenario is a TOML file: vessel, environment, trajectory, controller and its
parameters, control rate, ``t_final_s``, initial state. Shipped ones live in
``tools/scenarios/``; ``paper_circle`` is the default.

Loading validates every field and raises ``ScenarioError`` naming the file and field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core.fields import ConfigError, number_field
from autopilot.control import registry
from autopilot.control.registry import CONTROLLERS, DesignInputs
from autopilot.control.smc_baseline import switching_gains
from core.interface import Controller
from autopilot.guidance.config import build_trajectory
from autopilot.guidance.trajectory import Trajectory
from autopilot.config import AutopilotConfig, autopilot_config
from sitl.config import SitlConfig, build_environment, initial_state, sensor_config, sitl_config
from sitl.environment import Environment
from core.vessel import VesselFileError, VesselModel, load_vessel

DEFAULT_SCENARIO = "paper_circle"
_TOP = {"name", "description", "t_final_s", "control_rate_hz", "substeps", "steady_after_s", "seed",
        "vessel", "environment", "trajectory", "initial_state", "controller", "sensors", "sitl", "autopilot"}


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the file and the field."""


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    t_final_s: float
    control_rate_hz: float
    substeps: int
    steady_after_s: float
    seed: int
    vessel: VesselModel
    environment_table: dict[str, Any] = field(repr=False)
    trajectory_table: dict[str, Any] = field(repr=False)
    initial_state: tuple[float, ...] = (0.0,) * 6
    controller: str = "asmc"
    controller_table: dict[str, Any] = field(default_factory=dict, repr=False)
    sensors_table: dict[str, Any] = field(default_factory=dict, repr=False)
    sitl_table: dict[str, Any] = field(default_factory=dict, repr=False)
    autopilot_table: dict[str, Any] = field(default_factory=dict, repr=False)

    def sensor_config(self):
        return sensor_config(self.sensors_table)

    def sitl_config(self) -> SitlConfig:
        return sitl_config(self.sitl_table)

    def autopilot_config(self) -> AutopilotConfig:
        return autopilot_config(self.autopilot_table)

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    def run_length_s(self, tf_s: float | None = None) -> float:
        """``--tf`` if given, else ``t_final_s``; anything but a positive finite length is a
        ``ValueError`` naming the flag."""
        tf = float(tf_s) if tf_s is not None else self.t_final_s
        if not (math.isfinite(tf) and tf > 0):
            raise ValueError(f"--tf must be a positive number of seconds, got {tf_s}")
        return tf

    def make_environment(self) -> Environment:
        return build_environment(self.environment_table, seed=self.seed)

    def make_trajectory(self) -> Trajectory:
        return build_trajectory(self.trajectory_table)

    def reference_speed_bound_mps(self) -> float:
        """The largest reference speed over the run (sampled each second)."""
        traj = self.make_trajectory()
        n = int(self.t_final_s) + 1
        return max(math.hypot(r.vx_mps, r.vy_mps) for r in (traj.sample(float(t)) for t in range(n)))

    def smc_gains(self) -> tuple[float, float]:
        """The sliding-mode baseline's switching gains by its documented rule
        (``autopilot.control.smc_baseline.switching_gains``): the uncertainty bounds a
        robust design assumes known, from the vessel file and the environment."""
        vs = self.vessel
        bu, _, br = self.make_environment().bound()
        lam = registry.controller_params("asmc", DesignInputs(vs.nominal_model(), self.controller_table)).lam
        return switching_gains(bu, br, (vs.d11, vs.quadratic[0], vs.cubic[0]), (vs.d33, vs.quadratic[2], vs.cubic[2]),
                               self.reference_speed_bound_mps() + lam)

    def make_controller(self, name: str | None = None) -> Controller:
        inputs = DesignInputs(self.vessel.nominal_model(), self.controller_table, self.smc_gains,
                              vessel=self.vessel, dt_s=self.dt_s, reference_speed_mps=self.reference_speed_bound_mps)
        return registry.build(name or self.controller, inputs, self.vessel.force_box(), self.dt_s)

    def with_overrides(self, **changes: Any) -> "Scenario":
        import dataclasses

        return dataclasses.replace(self, **changes)


SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


def shipped_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def _read(name_or_path: str | Path) -> tuple[str, str, Path | None]:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        try:
            return path.read_text(), str(path), path.parent
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario file {path}: {exc.strerror}") from None
    ref = SCENARIO_DIR / f"{name_or_path}.toml"
    if not ref.is_file():
        raise ScenarioError(f"unknown scenario {name_or_path!r} (shipped: {', '.join(shipped_scenarios())}; or give a .toml path)")
    return ref.read_text(), f"scenario {name_or_path}", SCENARIO_DIR


def _num(src: str, data: dict[str, Any], key: str, default: float, positive: bool = True) -> float:
    try:
        val = number_field(data, key, "", default, error=ScenarioError)
    except ScenarioError as exc:
        raise ScenarioError(f"{src}: field {str(exc).replace('[].', '')}") from None
    if positive and not val > 0:
        raise ScenarioError(f"{src}: field {key} must be > 0, got {val!r}")
    return val


def load_scenario(name_or_path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    text, src, base = _read(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{src}: not valid TOML: {exc}") from None
    for key in data:
        if key not in _TOP:
            raise ScenarioError(f"{src}: unknown field {key!r} (known: {', '.join(sorted(_TOP))})")
    substeps = data.get("substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ScenarioError(f"{src}: field substeps must be an integer >= 1, got {substeps!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ScenarioError(f"{src}: field seed must be an integer, got {seed!r}")
    vessel_tab = data.get("vessel", {})
    if not isinstance(vessel_tab, dict) or "model" not in vessel_tab or not isinstance(vessel_tab["model"], str):
        raise ScenarioError(f"{src}: field [vessel].model must name a vessel (or a .toml path)")
    model_ref = vessel_tab["model"]
    if model_ref.endswith(".toml") and base is not None and not Path(model_ref).is_absolute():
        model_ref = str(base / model_ref)
    ctrl_tab = data.get("controller", {})
    if not isinstance(ctrl_tab, dict):
        raise ScenarioError(f"{src}: [controller] must be a table")
    ctrl_name = ctrl_tab.get("type", "asmc")
    if ctrl_name not in CONTROLLERS:
        raise ScenarioError(f"{src}: field [controller].type must be one of {', '.join(CONTROLLERS)}, got {ctrl_name!r}")
    for key in ctrl_tab:
        if key != "type" and key not in registry.tables():
            raise ScenarioError(f"{src}: unknown field [controller].{key}")
    try:
        vessel = load_vessel(model_ref)
        sc = Scenario(
            name=str(data.get("name", Path(src).stem)),
            description=str(data.get("description", "")),
            source=src,
            t_final_s=_num(src, data, "t_final_s", 600.0),
            control_rate_hz=_num(src, data, "control_rate_hz", 50.0),
            substeps=substeps,
            steady_after_s=_num(src, data, "steady_after_s", 200.0, positive=False),
            seed=seed,
            vessel=vessel,
            environment_table=data.get("environment", {}),
            trajectory_table=data.get("trajectory", {}),
            initial_state=tuple(initial_state(data.get("initial_state", {}))),
            controller=ctrl_name,
            controller_table={k: v for k, v in ctrl_tab.items() if k != "type"},
            sensors_table=data.get("sensors", {}),
            sitl_table=data.get("sitl", {}),
            autopilot_table=data.get("autopilot", {}),
        )
        sc.sensor_config()
        sc.sitl_config()
        sc.autopilot_config()
        # build once so every error surfaces at load time, naming its field
        sc.make_environment()
        sc.make_trajectory()
        for name in CONTROLLERS:
            sc.make_controller(name)
    except (ConfigError, VesselFileError) as exc:
        raise ScenarioError(f"{src}: {exc}") from None
    return sc
