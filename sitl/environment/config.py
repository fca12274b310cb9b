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

from core.fields import ConfigError

from .current import GaussMarkovCurrent
from .waves import WaveForces
from .wind import Wind

COMPONENT_NAMES = ("current", "wind", "waves")

_REQUIRED = object()


def component_seed(seed: int, name: str) -> int:
    """A 63-bit seed from the scenario ``seed`` and the component ``name``:
    ``SeedSequence(seed mod 2^64, spawn_key=(crc32(name),))`` (stable across runs and
    Python processes, unlike ``hash``)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigError(f"seed must be an integer, got {seed!r}")
    ss = np.random.SeedSequence(int(seed) % (1 << 64), spawn_key=(zlib.crc32(name.encode("utf-8")),))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True)
class _Field:
    """One key of a sub-table: its constructor parameter, kind, default and constraints."""

    key: str
    param: str
    default: Any = _REQUIRED
    kind: str = "number"  # "number" | "triple" | "choice"
    ge: float | None = None
    gt: float | None = None
    lt: float | None = None
    allow_inf: bool = False
    options: tuple[str, ...] = ()


def _is_number(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float))


def _parse(field: _Field, table: dict[str, Any], where: str) -> Any:
    key = field.key
    if key not in table:
        if field.default is _REQUIRED:
            raise ConfigError(f"[{where}].{key} is required")
        return field.default
    val = table[key]
    if field.kind == "choice":
        if val not in field.options:
            raise ConfigError(f"[{where}].{key} must be one of {', '.join(map(repr, field.options))}, got {val!r}")
        return val
    if field.kind == "triple":
        if not (isinstance(val, (list, tuple)) and len(val) == 3
                and all(_is_number(x) and math.isfinite(x) for x in val)):
            raise ConfigError(f"[{where}].{key} must be an array of three finite numbers [u, v, r], got {val!r}")
        if field.ge is not None and any(x < field.ge for x in val):
            raise ConfigError(f"[{where}].{key} entries must be >= {field.ge:g}, got {val!r}")
        return (float(val[0]), float(val[1]), float(val[2]))
    if not _is_number(val) or math.isnan(val) or (math.isinf(val) and not field.allow_inf):
        raise ConfigError(f"[{where}].{key} must be a finite number, got {val!r}")
    if field.ge is not None and not val >= field.ge:
        raise ConfigError(f"[{where}].{key} must be >= {field.ge:g}, got {val!r}")
    if field.gt is not None and not val > field.gt:
        raise ConfigError(f"[{where}].{key} must be > {field.gt:g}, got {val!r}")
    if field.lt is not None and not val < field.lt:
        raise ConfigError(f"[{where}].{key} must be < {field.lt:g}, got {val!r}")
    return float(val)


def _f(key: str, default: Any = _REQUIRED, param: str | None = None, **kw: Any) -> _Field:
    return _Field(key, param or key, default, **kw)


_SPECS: dict[str, tuple[Callable[..., Any], tuple[_Field, ...]]] = {
    "current": (GaussMarkovCurrent, (
        _f("mean_speed_mps", ge=0.0),
        _f("sigma_speed", 0.0, ge=0.0),
        _f("mu_speed", 0.0, ge=0.0),
        _f("speed_min_mps", 0.0, ge=0.0),
        _f("speed_max_mps", math.inf, ge=0.0, allow_inf=True),
        _f("mean_direction_rad", 0.0),
        _f("sigma_direction", 0.0, ge=0.0),
        _f("mu_direction", 0.0, ge=0.0),
    )),
    "wind": (Wind, (
        _f("speed_mps", ge=0.0),
        _f("direction_rad", 0.0),
        _f("gust_sigma_mps", 0.0, ge=0.0),
        _f("gust_mu", 0.1, ge=0.0),
        _f("A_Fw_m2", 0.3, gt=0.0),
        _f("A_Lw_m2", 0.8, gt=0.0),
        _f("L_m", 2.0, gt=0.0),
        _f("s_L_m", 0.0),
        _f("CD_t", 0.90, gt=0.0),
        _f("CD_lAF_bow", 0.55, ge=0.0),
        _f("CD_lAF_stern", 0.80, ge=0.0),
        _f("delta", 0.55, ge=0.0),
        _f("rho_air", 1.224, gt=0.0),
    )),
    "waves": (WaveForces, (
        _f("Hs_m", ge=0.0),
        _f("w0_radps", gt=0.0),
        _f("lambda", 0.1, param="lambda_", gt=0.0, lt=1.0),
        _f("gains_per_m", kind="triple"),
        _f("drift_mean", (0.0, 0.0, 0.0), kind="triple"),
        _f("drift_sigma", (0.0, 0.0, 0.0), kind="triple", ge=0.0),
        _f("drift_mu", 0.01, ge=0.0),
        _f("gamma", 3.3, ge=1.0),
        _f("sigma_match", "peak", kind="choice", options=("peak", "variance")),
    )),
}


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
    if isinstance(seed, bool) or not isinstance(seed, int):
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
