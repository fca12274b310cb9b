"""A vessel description is data: a TOML file in ``core/vessels/`` (or any path).

``VesselModel`` holds the 3-DOF rigid-body-plus-added-mass inertia, linear, quadratic and
cross-flow damping, the uncertain ("unmodeled") terms of eq (51), the generalised force limits
of eq (2), the actuator and the battery (``core.battery``). A second vessel is a second file,
not new code.

The actuator is declared once: ``[[thrusters]]`` (``core.thruster_config``: the ESCs and
propellers the SITL simulates and the autopilot allocates to), or ``[actuator] type =
"generalised_force"``: an ideal actuator that applies the commanded ``(tau_u, tau_r)`` at
once within ``[limits]`` (eq 2), as the paper's plant does (tau enters eq (4) directly).
Both runners use the same model (``sitl/actuators.py``, ``autopilot/command.py``).

``base = "NAME"`` (a shipped vessel or a ``.toml`` path) starts from that file: its tables,
field by field, under this file's; an actuator declared here replaces the base's.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import MISSING, dataclass
from pathlib import Path
from typing import Any

from core.battery import BatterySpec, battery_from_table
from core.fields import ConfigError, check_fields, field_spec, kind_of, problem, spec
from core.interface import YAW_COUPLINGS, ForceBox, NominalModel
from core.thruster_config import thrusters_from_toml
from core.vessel_files import VESSEL_DIR, VesselFileError


#: what a vessel's actuator can be (module doc)
ACTUATORS = ("thrusters", "generalised_force")


@dataclass(frozen=True, slots=True)
class VesselModel:
    name: str = spec(MISSING, "", "Vessel name (default: the file's stem)", key="name")
    m11: float = spec(MISSING, "kg", "Surge inertia, rigid body + added mass", gt=0.0, key="mass.m11")
    m22: float = spec(MISSING, "kg", "Sway inertia, rigid body + added mass", gt=0.0, key="mass.m22")
    m33: float = spec(MISSING, "kg m^2", "Yaw inertia, rigid body + added mass", gt=0.0, key="mass.m33")
    d11: float = spec(MISSING, "kg/s", "Linear surge damping", key="damping.d11")
    d22: float = spec(MISSING, "kg/s", "Linear sway damping", key="damping.d22")
    d33: float = spec(MISSING, "kg m^2/s", "Linear yaw damping", key="damping.d33")
    m23: float = spec(0.0, "kg m", "Sway-yaw inertia coupling (m x_g)", key="mass.m23")
    m32: float = spec(0.0, "kg m", "Yaw-sway inertia coupling", key="mass.m32")
    d23: float = spec(0.0, "kg m/s", "Sway-yaw damping coupling", key="damping.d23")
    d32: float = spec(0.0, "kg m/s", "Yaw-sway damping coupling", key="damping.d32")
    d11_quad: float = spec(0.0, "kg/m", "Quadratic surge damping", key="damping_quadratic.d11")
    d22_quad: float = spec(0.0, "kg/m", "Quadratic sway damping", key="damping_quadratic.d22")
    d33_quad: float = spec(0.0, "kg m^2", "Quadratic yaw damping", key="damping_quadratic.d33")
    # cross quadratic damping (Skjetne et al. 2004's form: d22(nu) = d22 + d22_quad |v| + d22_r |r|, ...)
    d22_r: float = spec(0.0, "kg", "Sway damping |r| v (-Y_|r|v)", key="damping_quadratic.d22_r")
    d23_v: float = spec(0.0, "kg", "Sway damping |v| r (-Y_|v|r)", key="damping_quadratic.d23_v")
    d23_r: float = spec(0.0, "kg m", "Sway damping |r| r (-Y_|r|r)", key="damping_quadratic.d23_r")
    d32_v: float = spec(0.0, "kg", "Yaw damping |v| v (-N_|v|v)", key="damping_quadratic.d32_v")
    d32_r: float = spec(0.0, "kg m", "Yaw damping |r| v (-N_|r|v)", key="damping_quadratic.d32_r")
    d33_v: float = spec(0.0, "kg m", "Yaw damping |v| r (-N_|v|r)", key="damping_quadratic.d33_v")
    crossflow_length_m: float = spec(0.0, "m", "Strip-theory cross-flow drag: length of the strip integral, "
                                     "centred on the origin (0: no cross-flow term)", ge=0.0, key="crossflow.length_m")
    crossflow_draft_m: float = spec(0.0, "m", "Strip-theory cross-flow drag: draft of the strips", ge=0.0,
                                    key="crossflow.draft_m")
    crossflow_cd: float = spec(0.0, "", "Strip-theory cross-flow drag: 2-D drag coefficient of a strip "
                               "(Hoerner's curve of B/2T)", ge=0.0, key="crossflow.drag_coefficient")
    water_density_kgpm3: float = spec(1025.0, "kg/m^3", "Water density of the cross-flow drag", gt=0.0,
                                      key="crossflow.density_kgpm3")
    length_m: float = spec(0.0, "m", "Hull length L (the L of usv trials and the IMO criteria; 0: not given)",
                           ge=0.0, key="hull.length_m")
    beam_m: float = spec(0.0, "m", "Hull beam B (0: not given)", ge=0.0, key="hull.beam_m")
    yaw_coupling: str = spec("ur", "", "Product in the yaw coupling term of eq (4)", choices=YAW_COUPLINGS,
                             key="coupling.yaw")
    quadratic: tuple[float, float, float] = spec((0.0, 0.0, 0.0), "", "Eq (51): quadratic unmodeled term "
                                                 "per axis [u, v, r], times d_ii nu_i^2", length=3,
                                                 key="unmodeled.quadratic")
    cubic: tuple[float, float, float] = spec((0.0, 0.0, 0.0), "", "Eq (51): cubic unmodeled term per axis "
                                             "[u, v, r], times d_ii nu_i^3", length=3, key="unmodeled.cubic")
    tau_u_N: tuple[float, float] = spec((-250.0, 250.0), "N", "Surge force limits [min, max] of eq (2); "
                                        "min < 0 < max", length=2, key="limits.tau_u_N")
    tau_r_Nm: tuple[float, float] = spec((-450.0, 450.0), "N m", "Yaw moment limits [min, max] of eq (2); "
                                         "min < 0 < max", length=2, key="limits.tau_r_Nm")
    r_max_radps: float = spec(float("inf"), "rad/s", "Admissible yaw rate: the steady turn at full differential "
                              "thrust (tools.flight.steady_turn_radps, usv trials)", gt=0.0, allow_inf=True,
                              key="limits.r_max_radps")
    description: str = spec("", "", "One line for listings", key="description")
    thrusters: tuple = ()  # core.thrusters.ThrusterSpec, ESC index order ([[thrusters]], core.thruster_config)
    battery: BatterySpec | None = None  # [battery] (core.battery); None: no battery simulated or monitored
    actuator: str = spec("thrusters", "", "The actuator: thrusters ([[thrusters]]) or generalised_force (ideal: "
                         "the commanded forces at once within [limits], the paper's plant)",
                         choices=ACTUATORS, key="actuator.type")

    def __post_init__(self) -> None:
        check_fields(self, f"vessel {self.name}")
        if self.actuator == "generalised_force" and self.thrusters:
            raise ValueError(f"vessel {self.name}: declare one actuator, [[thrusters]] or [actuator] "
                             "type = \"generalised_force\"")
        if self.m22 * self.m33 - self.m23 * self.m32 <= 0:
            raise ValueError(f"vessel {self.name}: the sway-yaw inertia block must be positive definite")
        cf = (self.crossflow_length_m, self.crossflow_draft_m, self.crossflow_cd)
        if any(cf) and not all(cf):
            raise ValueError(f"vessel {self.name}: [crossflow] needs length_m, draft_m and drag_coefficient > 0 "
                             f"(or none of them), got {cf}")

    @property
    def crossflow_gain(self) -> float:
        """``k = rho T C_d / 2`` [kg/m^3 * m]: the cross-flow drag per unit length is
        ``-k |v + x r| (v + x r)`` (0 without a cross-flow term)."""
        return 0.5 * self.water_density_kgpm3 * self.crossflow_draft_m * self.crossflow_cd

    def nominal_model(self) -> NominalModel:
        """The part of the model a controller may know: eq (4) without the uncertain terms.
        The cross-flow drag enters as its pure-sway and pure-yaw limits, quadratic damping
        ``k L`` and ``k L^4 / 32``; the cross quadratic terms (``d22_r`` ...) are left out."""
        d22q, d33q = self.d22_quad, self.d33_quad
        if self.crossflow_length_m:  # the cross-flow's pure-sway and pure-yaw limits (its v-r coupling left out)
            k, cl = self.crossflow_gain, self.crossflow_length_m
            d22q, d33q = d22q + k * cl, d33q + k * cl ** 4 / 32.0
        return NominalModel(self.m11, self.m22, self.m33, self.d11, self.d22, self.d33, self.yaw_coupling,
                            self.m23, self.m32, self.d23, self.d32, self.d11_quad, d22q, d33q)

    def force_box(self) -> ForceBox:
        return ForceBox(self.tau_u_N[0], self.tau_u_N[1], self.tau_r_Nm[0], self.tau_r_Nm[1])


_SECTIONS = ("mass", "damping", "damping_quadratic", "coupling", "crossflow", "hull", "unmodeled", "limits",
             "actuator")


def vessel_from_dict(data: dict[str, Any], src: str = "<vessel>") -> VesselModel:
    """Build a vessel from parsed TOML, each field read where its declaration says
    (``FieldSpec.key``); every error names ``src`` and the field."""
    known = {"name", "description", *_SECTIONS, "thrusters", "battery", "base"}
    for key in data:
        if key not in known:
            raise VesselFileError(f"{src}: unknown field {key!r} (known: {sorted(known)})")
    for section in _SECTIONS:
        if not isinstance(data.get(section, {}), dict):
            raise VesselFileError(f"{src}: [{section}] must be a table")
    if "base" in data:
        data = _with_base(data, src)
    values: dict[str, Any] = {"name": Path(src).stem}
    declared: dict[str, set[str]] = {}
    for f in dataclasses.fields(VesselModel):
        s = field_spec(f)
        if s is None:
            continue
        section, _, key = s.key.rpartition(".")
        declared.setdefault(section, set()).add(key)
        table = data.get(section, {}) if section else data
        if key not in table:
            if f.default is MISSING and f.name != "name":
                raise VesselFileError(f"{src}: missing field [{section}].{key}")
            continue
        val = table[key]
        bad = problem(s, kind_of(f), val)
        if bad:
            raise VesselFileError(f"{src}: field {f'[{section}].' if section else ''}{key} {bad}")
        values[f.name] = tuple(float(x) for x in val) if kind_of(f) == "tuple" else (
            val if kind_of(f) == "str" else float(val))
    for section in _SECTIONS:
        for key in data.get(section, {}):
            if key not in declared.get(section, ()):
                raise VesselFileError(f"{src}: unknown field [{section}].{key} "
                                      f"(known: {', '.join(sorted(declared.get(section, ())))})")
    tau_u, tau_r = values.get("tau_u_N", (-250.0, 250.0)), values.get("tau_r_Nm", (-450.0, 450.0))
    if not (tau_u[0] < 0 < tau_u[1] and tau_r[0] < 0 < tau_r[1]):
        raise VesselFileError(f"{src}: [limits] need min < 0 < max, got tau_u_N={tau_u}, tau_r_Nm={tau_r}")
    try:
        return VesselModel(**values, thrusters=_thrusters(data, src),
                           battery=_battery(data, src))
    except ValueError as exc:
        if isinstance(exc, VesselFileError):
            raise
        raise VesselFileError(f"{src}: {exc}") from None


def shipped_vessels() -> list[str]:
    return sorted(p.stem for p in VESSEL_DIR.glob("*.toml") if not p.stem.startswith("thrusters_"))


def _with_base(data: dict[str, Any], src: str) -> dict[str, Any]:
    """``data`` over its ``base`` vessel's (module doc): tables merged field by field, the
    actuator (``[[thrusters]]`` or ``[actuator]``) the one this file declares, else the base's."""
    ref = data["base"]
    if not isinstance(ref, str):
        raise VesselFileError(f"{src}: field base must name a vessel (or a .toml path), got {ref!r}")
    parent = _read(ref, Path(src).parent if src.endswith(".toml") else None)[0]
    if "base" in parent:
        parent = _with_base(parent, str(ref))
    merged = {k: v for k, v in parent.items() if k not in ("name", "description", "base")}
    if "thrusters" in data or "actuator" in data:
        merged.pop("thrusters", None)
        merged.pop("actuator", None)
    for key, value in data.items():
        if key == "base":
            continue
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def _thrusters(data: dict[str, Any], src: str) -> tuple:
    if "thrusters" not in data:
        return ()
    return thrusters_from_toml(data["thrusters"], src)


def _battery(data: dict[str, Any], src: str) -> BatterySpec | None:
    if "battery" not in data:
        return None
    try:
        return battery_from_table(data["battery"], src)
    except ConfigError as exc:
        raise VesselFileError(str(exc)) from None


def load_vessel(name_or_path: str | Path) -> VesselModel:
    """Load ``core/vessels/NAME.toml`` or a TOML file at a path."""
    return vessel_from_dict(*_read(name_or_path))


def _read(name_or_path: str | Path, base_dir: Path | None = None) -> tuple[dict[str, Any], str]:
    """The TOML data of a vessel file and its name in messages (a relative path from ``base_dir``)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and base_dir is not None and not path.is_absolute():
        path = base_dir / path
    if path.suffix != ".toml":
        ref = VESSEL_DIR / f"{name_or_path}.toml"
        if not ref.is_file():
            raise VesselFileError(f"unknown vessel {name_or_path!r} (shipped: {', '.join(shipped_vessels())}; or give a .toml path)")
        text, src = ref.read_text(), f"vessel {name_or_path}"
    else:
        try:
            text, src = path.read_text(), str(path)
        except OSError as exc:
            raise VesselFileError(f"cannot read vessel file {path}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise VesselFileError(f"{path}: not a text file (byte at offset {exc.start} is not UTF-8)") from None
    try:
        return tomllib.loads(text), src
    except tomllib.TOMLDecodeError as exc:
        raise VesselFileError(f"{src}: not valid TOML: {exc}") from None
