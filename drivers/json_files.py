"""Strict JSON out: every JSON document the project writes goes through here.

Python's ``json`` writes ``NaN`` and ``Infinity`` for non-finite floats by default, which
strict parsers (jq, JavaScript's ``JSON.parse``, RFC 8259) reject. :func:`dumps` writes a
non-finite number as ``null`` (a figure that has no value: a run that never armed has no
MIAC), numpy scalars and arrays as numbers and lists, tuples as lists, paths as strings,
and then refuses anything else that is not JSON (``allow_nan=False`` as the last guard).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any


def strict(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by ``None`` (recursively), numpy values
    as Python ones, tuples as lists and ``Path`` as ``str``; mapping keys as strings."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k) if not isinstance(k, str) else k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    item = getattr(obj, "item", None)  # numpy scalars (and 0-d arrays)
    tolist = getattr(obj, "tolist", None)  # numpy arrays
    if tolist is not None and getattr(obj, "ndim", 0) > 0:
        return strict(tolist())
    if item is not None:
        return strict(item())
    return obj  # json.dumps refuses it, naming its type


def dumps(obj: Any, *, indent: int | None = 2, sort_keys: bool = False) -> str:
    """``obj`` as strict JSON text (module doc)."""
    return json.dumps(strict(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)


def write(
    path: str | os.PathLike, obj: Any, *, indent: int | None = 2, sort_keys: bool = False
) -> Path:
    """Write ``obj`` to ``path`` as strict JSON with a final newline; returns the path."""
    p = Path(path)
    p.write_text(dumps(obj, indent=indent, sort_keys=sort_keys) + "\n")
    return p


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"not strict JSON: {name}")


def loads_strict(text: str) -> Any:
    """Parse ``text`` as a strict parser does (``NaN``, ``Infinity`` refused): for tests and
    for reading back what :func:`write` wrote."""
    return json.loads(text, parse_constant=_refuse_constant)
