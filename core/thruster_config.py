"""``[[thrusters]]`` tables of a vessel file -> ``ThrusterSpec`` tuple.

Each table has the fields of ``sitl.thrusters.ThrusterSpec``. Required: ``name``, ``y_m``
(body frame, positive starboard), ``k_pos``, ``k_neg`` (N/(rad/s)^2, ``T = k n|n|``),
``n_max_radps`` (> 0), ``n_min_radps`` (< 0), ``time_constant_s`` (propeller speed lag).
Optional (default): ``x_m`` (0), ``deadband`` (0, fraction of full command),
``voltage_nominal_V`` (24), ``propeller_diameter_m`` (0.2), ``efficiency`` (0.5),
``idle_current_A`` (0.2), ``thermal_resistance_K_per_W`` (0.05),
``thermal_time_constant_s`` (120). The order of the tables is the ESC index order of the
RawCommand array.

The shipped layouts are in the vessel files themselves (``core/vessels/cybership2_paper_twin.toml``,
``core/vessels/otter.toml``), with the arithmetic that justifies them in their comments.
"""

from __future__ import annotations

import tomllib
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any, Sequence

from core.fields import field_spec, kind_of, problem
from core.thrusters import ThrusterSpec
from core.vessel_files import VESSEL_DIR, VesselFileError


class ThrusterConfigError(VesselFileError):
    """A ``[[thrusters]]`` table that cannot be used; the message names the source and field."""


_FIELDS = {f.name: f for f in fields(ThrusterSpec)}
_REQUIRED = [name for name, f in _FIELDS.items() if f.default is MISSING]


def thrusters_from_toml(tables: Sequence[dict[str, Any]] | Any, src: str = "<vessel>") -> tuple[ThrusterSpec, ...]:
    """Build the thruster specs from the parsed ``[[thrusters]]`` array of tables.

    Every error is a ``ThrusterConfigError`` naming ``src``, the 0-based table index and
    the field, e.g. ``vessel otter: [[thrusters]][1].k_neg must be > 0``.
    """
    if not isinstance(tables, (list, tuple)) or not tables:
        raise ThrusterConfigError(f"{src}: [[thrusters]] must be a non-empty array of tables")
    specs = []
    names: set[str] = set()
    for i, table in enumerate(tables):
        where = f"{src}: [[thrusters]][{i}]"
        if not isinstance(table, dict):
            raise ThrusterConfigError(f"{where} must be a table")
        for key in table:
            if key not in _FIELDS:
                raise ThrusterConfigError(f"{where}: unknown field {key!r} (known: {sorted(_FIELDS)})")
        for key in _REQUIRED:
            if key not in table:
                raise ThrusterConfigError(f"{where}: missing field {key}")
        kwargs: dict[str, Any] = {}
        for key, val in table.items():
            f = _FIELDS[key]
            kind = kind_of(f)
            bad = problem(field_spec(f), kind, val)
            if bad:
                raise ThrusterConfigError(f"{where}.{key} {bad}")
            kwargs[key] = val if kind == "str" else float(val)
        if kwargs["name"] in names:
            raise ThrusterConfigError(f"{where}.name {kwargs['name']!r} is used twice")
        names.add(kwargs["name"])
        try:
            specs.append(ThrusterSpec(**kwargs))
        except ValueError as exc:
            # ThrusterSpec messages start with the field name: "k_neg must be > 0"
            raise ThrusterConfigError(f"{where}.{exc}") from None
    return tuple(specs)


def load_thrusters(name_or_path: str | Path) -> tuple[ThrusterSpec, ...]:
    """Read the ``[[thrusters]]`` array of a vessel file: a path, or ``NAME`` for
    ``core/vessels/NAME.toml``."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path, src = VESSEL_DIR / f"{name_or_path}.toml", f"vessel {name_or_path}"
    else:
        src = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ThrusterConfigError(f"cannot read {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ThrusterConfigError(f"{src}: not valid TOML: {exc}") from None
    if "thrusters" not in data:
        raise ThrusterConfigError(f"{src}: no [[thrusters]] array")
    return thrusters_from_toml(data["thrusters"], src)
