"""A vessel description is data: a TOML file in ``core/vessels/`` (or any path).

``VesselModel`` holds the 3-DOF rigid-body-plus-added-mass inertia, linear damping, the
uncertain ("unmodeled") terms of eq (51), the generalised force limits of eq (2), the
thrusters (``core.thruster_config``) and the battery (``core.battery``). A second vessel is
a second file, not new code.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.battery import BatterySpec, battery_from_table
from core.fields import ConfigError, number_field
from core.interface import YAW_COUPLINGS, ForceBox, NominalModel


class VesselFileError(ValueError):
    """A vessel file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True, slots=True)
class VesselModel:
    name: str
    m11: float
    m22: float
    m33: float
    d11: float
    d22: float
    d33: float
    m23: float = 0.0
    m32: float = 0.0
    d23: float = 0.0
    d32: float = 0.0
    d11_quad: float = 0.0
    d22_quad: float = 0.0
    d33_quad: float = 0.0
    yaw_coupling: str = "ur"
    quadratic: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cubic: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tau_u_N: tuple[float, float] = (-250.0, 250.0)
    tau_r_Nm: tuple[float, float] = (-450.0, 450.0)
    description: str = ""
    thrusters: tuple = ()  # core.thrusters.ThrusterSpec, ESC index order
    battery: BatterySpec | None = None  # [battery]; None: no battery simulated or monitored

    def __post_init__(self) -> None:
        if not (self.m11 > 0 and self.m22 > 0 and self.m33 > 0):
            raise ValueError(f"vessel {self.name}: m11, m22, m33 must be > 0")
        if self.m22 * self.m33 - self.m23 * self.m32 <= 0:
            raise ValueError(f"vessel {self.name}: the sway-yaw inertia block must be positive definite")
        if self.yaw_coupling not in YAW_COUPLINGS:
            raise ValueError(f"vessel {self.name}: coupling.yaw must be one of {YAW_COUPLINGS}")

    def nominal_model(self) -> NominalModel:
        """The part of the model a controller may know: eq (4) without the uncertain terms."""
        return NominalModel(self.m11, self.m22, self.m33, self.d11, self.d22, self.d33, self.yaw_coupling)

    def force_box(self) -> ForceBox:
        return ForceBox(self.tau_u_N[0], self.tau_u_N[1], self.tau_r_Nm[0], self.tau_r_Nm[1])


def _num(src: str, table: dict[str, Any], section: str, key: str, default: float | None = None) -> float:
    kw = {} if default is None else {"default": default}
    try:
        return number_field(table, key, section, error=VesselFileError, **kw)
    except VesselFileError as exc:
        raise VesselFileError(f"{src}: {exc}") from None


def _vec(src: str, table: dict[str, Any], section: str, key: str, n: int, default: tuple) -> tuple:
    if key not in table:
        return default
    val = table[key]
    if not isinstance(val, list) or len(val) != n:
        raise VesselFileError(f"{src}: field [{section}].{key} must be a list of {n} numbers, got {val!r}")
    out = []
    for i, x in enumerate(val):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise VesselFileError(f"{src}: field [{section}].{key}[{i}] must be a finite number, got {x!r}")
        out.append(float(x))
    return tuple(out)


def vessel_from_dict(data: dict[str, Any], src: str = "<vessel>") -> VesselModel:
    """Build a vessel from parsed TOML; every error names ``src`` and the field."""
    known = {"name", "description", "mass", "damping", "damping_quadratic", "coupling", "unmodeled", "limits", "thrusters", "battery"}
    for key in data:
        if key not in known:
            raise VesselFileError(f"{src}: unknown field {key!r} (known: {sorted(known)})")
    mass = data.get("mass", {})
    damp = data.get("damping", {})
    coup = data.get("coupling", {})
    unm = data.get("unmodeled", {})
    lim = data.get("limits", {})
    quad = data.get("damping_quadratic", {})
    for section, table in (("mass", mass), ("damping", damp), ("damping_quadratic", quad), ("coupling", coup),
                           ("unmodeled", unm), ("limits", lim)):
        if not isinstance(table, dict):
            raise VesselFileError(f"{src}: [{section}] must be a table")
    yaw = coup.get("yaw", "ur")
    if yaw not in YAW_COUPLINGS:
        raise VesselFileError(f"{src}: field [coupling].yaw must be one of {', '.join(YAW_COUPLINGS)}, got {yaw!r}")
    tau_u = _vec(src, lim, "limits", "tau_u_N", 2, (-250.0, 250.0))
    tau_r = _vec(src, lim, "limits", "tau_r_Nm", 2, (-450.0, 450.0))
    if not (tau_u[0] < 0 < tau_u[1] and tau_r[0] < 0 < tau_r[1]):
        raise VesselFileError(f"{src}: [limits] need min < 0 < max, got tau_u_N={tau_u}, tau_r_Nm={tau_r}")
    try:
        return VesselModel(
            name=str(data.get("name", Path(src).stem)),
            description=str(data.get("description", "")),
            m11=_num(src, mass, "mass", "m11"),
            m22=_num(src, mass, "mass", "m22"),
            m33=_num(src, mass, "mass", "m33"),
            m23=_num(src, mass, "mass", "m23", 0.0),
            m32=_num(src, mass, "mass", "m32", 0.0),
            d11=_num(src, damp, "damping", "d11"),
            d22=_num(src, damp, "damping", "d22"),
            d33=_num(src, damp, "damping", "d33"),
            d23=_num(src, damp, "damping", "d23", 0.0),
            d32=_num(src, damp, "damping", "d32", 0.0),
            d11_quad=_num(src, quad, "damping_quadratic", "d11", 0.0),
            d22_quad=_num(src, quad, "damping_quadratic", "d22", 0.0),
            d33_quad=_num(src, quad, "damping_quadratic", "d33", 0.0),
            yaw_coupling=yaw,
            quadratic=_vec(src, unm, "unmodeled", "quadratic", 3, (0.0, 0.0, 0.0)),
            cubic=_vec(src, unm, "unmodeled", "cubic", 3, (0.0, 0.0, 0.0)),
            tau_u_N=tau_u,
            tau_r_Nm=tau_r,
            thrusters=_thrusters(data, src),
            battery=_battery(data, src),
        )
    except ValueError as exc:
        if isinstance(exc, VesselFileError):
            raise
        raise VesselFileError(f"{src}: {exc}") from None


VESSEL_DIR = Path(__file__).resolve().parent / "vessels"


def shipped_vessels() -> list[str]:
    return sorted(p.stem for p in VESSEL_DIR.glob("*.toml") if not p.stem.startswith("thrusters_"))


def _thrusters(data: dict[str, Any], src: str) -> tuple:
    if "thrusters" not in data:
        return ()
    from .thruster_config import thrusters_from_toml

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
    path = Path(name_or_path)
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
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VesselFileError(f"{src}: not valid TOML: {exc}") from None
    return vessel_from_dict(data, src)
