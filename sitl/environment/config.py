"""Scenario sub-tables ``[environment.current]``, ``[environment.wind]``, ``[environment.waves]``
into environment components.

Keys are the constructor parameter names (SI, units in the names, angles in radians;
``lambda`` for ``WaveForces(lambda_=...)``, arrays of three numbers ``[u, v, r]`` for the
per-axis wave parameters), plus an optional integer ``seed`` that overrides the derived
one. Example::

    [environment.current]
    mean_speed_mps = 0.3          # required
    mean_direction_rad = 1.5708   # flows TOWARDS the east
    sigma_speed = 0.02            # noise intensity, m/s per sqrt(s)
    mu_speed = 0.01
    speed_max_mps = 0.6

    [environment.wind]
    speed_mps = 6.0               # required
    direction_rad = 0.0           # comes FROM the north
    gust_sigma_mps = 1.0
    gust_mu = 0.1

    [environment.waves]
    Hs_m = 0.3                    # required
    w0_radps = 2.1                # required
    gains_per_m = [100.0, 100.0, 10.0]   # required: N/m, N/m, N m/m
    drift_mean = [2.0, 0.0, 0.0]

Seeds: each component's seed is derived from the scenario seed and the component's name
only (:func:`component_seed`), so adding, removing or reordering components never changes
another component's random stream.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from core.fields import ConfigError, FieldSpec, is_integer, problem

from .current import GaussMarkovCurrent
from .waves import WaveForces
from .wind import Wind

COMPONENT_NAMES = ("current", "wind", "waves")

_REQUIRED = object()


def component_seed(seed: int, name: str) -> int:
    """A 63-bit seed from the scenario ``seed`` and the component ``name``:
    ``SeedSequence(seed mod 2^64, spawn_key=(crc32(name),))`` (stable across runs and
    Python processes, unlike ``hash``)."""
    if not is_integer(seed):
        raise ConfigError(f"seed must be an integer, got {seed!r}")
    ss = np.random.SeedSequence(int(seed) % (1 << 64), spawn_key=(zlib.crc32(name.encode("utf-8")),))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True, slots=True)
class _Field:
    """One key of a sub-table: its constructor parameter, default (``_REQUIRED``: none),
    kind (``"float"``, ``"tuple"``, ``"str"``) and declaration (``core.fields.FieldSpec``)."""

    key: str
    param: str
    default: Any
    kind: str
    spec: FieldSpec


def _parse(field: _Field, table: dict[str, Any], where: str) -> Any:
    key = field.key
    if key not in table:
        if field.default is _REQUIRED:
            raise ConfigError(f"[{where}].{key} is required")
        return field.default
    val = table[key]
    bad = problem(field.spec, field.kind, val)
    if bad:
        raise ConfigError(f"[{where}].{key} {bad}")
    if field.kind == "tuple":
        return tuple(float(x) for x in val)
    return val if field.kind == "str" else float(val)


def _f(key: str, unit: str, doc: str, default: Any = _REQUIRED, param: str | None = None,
       kind: str = "float", **rule: Any) -> _Field:
    if kind == "tuple":
        rule = {"length": 3, "hint": "[u, v, r]", **rule}
    return _Field(key, param or key, default, kind, FieldSpec(unit, doc, **rule))


_PER_AXIS = "per axis [u, v, r]"
_SPECS: dict[str, tuple[Callable[..., Any], tuple[_Field, ...]]] = {
    "current": (GaussMarkovCurrent, (
        _f("mean_speed_mps", "m/s", "Mean current speed (required)", ge=0.0),
        _f("sigma_speed", "m/s/sqrt(s)", "Noise intensity of the speed", 0.0, ge=0.0),
        _f("mu_speed", "1/s", "Inverse correlation time of the speed (0: random walk)", 0.0, ge=0.0),
        _f("speed_min_mps", "m/s", "Lower clamp of the speed", 0.0, ge=0.0),
        _f("speed_max_mps", "m/s", "Upper clamp of the speed (inf: none)", math.inf, ge=0.0, allow_inf=True),
        _f("mean_direction_rad", "rad", "Mean direction the current flows TOWARDS", 0.0),
        _f("sigma_direction", "rad/sqrt(s)", "Noise intensity of the direction", 0.0, ge=0.0),
        _f("mu_direction", "1/s", "Inverse correlation time of the direction", 0.0, ge=0.0),
    )),
    "wind": (Wind, (
        _f("speed_mps", "m/s", "Mean wind speed (required)", ge=0.0),
        _f("direction_rad", "rad", "Direction the wind comes FROM", 0.0),
        _f("gust_sigma_mps", "m/s", "Stationary standard deviation of the gusts", 0.0, ge=0.0),
        _f("gust_mu", "1/s", "Inverse correlation time of the gusts", 0.1, ge=0.0),
        _f("A_Fw_m2", "m^2", "Frontal projected area above water", 0.3, gt=0.0),
        _f("A_Lw_m2", "m^2", "Lateral projected area above water", 0.8, gt=0.0),
        _f("L_m", "m", "Length overall (moment arm scale)", 2.0, gt=0.0),
        _f("s_L_m", "m", "Centre of the lateral area ahead of midships", 0.0),
        _f("CD_t", "", "Blendermann transverse drag coefficient", 0.90, gt=0.0),
        _f("CD_lAF_bow", "", "Longitudinal drag coefficient, head wind", 0.55, ge=0.0),
        _f("CD_lAF_stern", "", "Longitudinal drag coefficient, stern wind", 0.80, ge=0.0),
        _f("delta", "", "Blendermann cross-force parameter", 0.55, ge=0.0),
        _f("rho_air", "kg/m^3", "Air density", 1.224, gt=0.0),
    )),
    "waves": (WaveForces, (
        _f("Hs_m", "m", "Significant wave height (required)", ge=0.0),
        _f("w0_radps", "rad/s", "Peak frequency (required)", gt=0.0),
        _f("lambda", "", "Damping ratio of the shaping filter", 0.1, param="lambda_", gt=0.0, lt=1.0),
        _f("gains_per_m", "N/m, N/m, N m/m", "First-order force gains " + _PER_AXIS + " (required)",
           kind="tuple"),
        _f("drift_mean", "N, N, N m", "Mean second-order drift force " + _PER_AXIS, (0.0, 0.0, 0.0), kind="tuple"),
        _f("drift_sigma", "N, N, N m", "Stationary standard deviation of the drift " + _PER_AXIS,
           (0.0, 0.0, 0.0), kind="tuple", ge=0.0),
        _f("drift_mu", "1/s", "Inverse correlation time of the drift", 0.01, ge=0.0),
        _f("gamma", "", "JONSWAP peak-enhancement factor", 3.3, ge=1.0),
        _f("sigma_match", "", "Match the spectrum's peak or its variance", "peak", kind="str",
           choices=("peak", "variance")),
    )),
}


def schema(name: str) -> tuple[_Field, ...]:
    """The declared keys of ``[environment.<name>]`` (docs/parameters.md)."""
    return _SPECS[name][1]


def known_fields(name: str) -> tuple[str, ...]:
    """The keys accepted in ``[environment.<name>]`` (sorted, including ``seed``)."""
    return tuple(sorted([f.key for f in _SPECS[name][1]] + ["seed"]))


def _build(name: str, table: Any, where: str, derived_seed: int) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table, got {type(table).__name__}")
    known = known_fields(name)
    for key in table:  # unknown keys first: a misspelt required key gets the helpful message
        if key not in known:
            raise ConfigError(f"unknown field [{where}].{key} (known: {', '.join(known)})")
    cls, fields = _SPECS[name]
    kwargs = {f.param: _parse(f, table, where) for f in fields}
    seed = table.get("seed", derived_seed)
    if not is_integer(seed):
        raise ConfigError(f"[{where}].seed must be an integer, got {seed!r}")
    try:
        return cls(**kwargs, seed=seed % (1 << 63))
    except ValueError as exc:  # cross-field constraints checked by the constructors
        raise ConfigError(f"[{where}]: {exc}") from exc


def components_from_table(table: dict[str, Any], where: str = "environment", seed: int = 0) -> list:
    """The components of the ``current``, ``wind`` and ``waves`` sub-tables of ``table`` (the
    ``[environment]`` table), in that order; other keys of ``table`` are left to the caller
    (``COMPONENT_NAMES`` lists the ones handled here). Raises ``ConfigError`` (a
    ``ValueError``) naming the field, e.g. ``[environment.wind].speed_mps must be >= 0, got -3``.
    """
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table")
    parts: list = []
    for name in COMPONENT_NAMES:
        if name in table:
            parts.append(_build(name, table[name], f"{where}.{name}", component_seed(seed, name)))
    return parts
