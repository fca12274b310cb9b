"""ArduPilot's packed parameter file, ``@PARAM/param.pck``: every parameter in one transfer.

The format (ArduPilot's ``AP_Filesystem_Param``; QGroundControl's
``ParameterManager::_parseParamFile``, pymavlink's ``mavftp.ftp_param_decode`` and MAVProxy's
``param ftp`` read it), little-endian:

* header: ``uint16 magic`` (0x671B, or 0x671C when defaults are included), ``uint16
  num_params`` (in this file), ``uint16 total_params`` (the vehicle's);
* per parameter: ``uint8 type | flags << 4`` (type: AP_PARAM INT8 1, INT16 2, INT32 3,
  FLOAT 4; flag bit 0: a default follows), ``uint8 common_len | (name_len - 1) << 4`` (the
  name's bytes shared with the previous name, at most 15, then ``name_len`` new ones), the
  new name bytes, the value (1, 2 or 4 bytes), and with the flag the default, same type.

Zero bytes where a record would start are padding and skipped by readers. ArduPilot pads so
that no value crosses a read block, because it packs live values block by block; here the
file is a snapshot of the values when it is opened (``pack_params``), so a block re-read
gets the same bytes and no padding is needed: the file's size is exact at open, whatever
the client's read size.

``?withdefaults=1`` adds, as ArduPilot does, the default of each parameter whose value
differs from it (the default here: the value the table was built with, the scenario's);
``?start=N&count=C`` select ``C`` parameters from index ``N`` (``num_params`` < ``total``).
"""

from __future__ import annotations

import struct
from typing import Mapping

from .encoding import ParamType
from .table import ParamTable

MAGIC = 0x671B
MAGIC_WITH_DEFAULTS = 0x671C
#: this table's types as AP_PARAM types and their struct formats (unsigned ones widened)
_AP_TYPES = {ParamType.INT8: (1, "<b"), ParamType.UINT8: (2, "<h"), ParamType.INT16: (2, "<h"),
             ParamType.UINT16: (3, "<i"), ParamType.INT32: (3, "<i"), ParamType.REAL32: (4, "<f")}
_MAX_COUNT = 0xFFFF


def file_options(query: Mapping[str, str]) -> dict:
    """``pack_params`` keywords from a file name's query (``withdefaults``, ``start``,
    ``count``; others are ignored, as ArduPilot ignores them); ``ValueError`` naming a bad
    value."""
    out: dict = {}
    for key, conv in (("withdefaults", "with_defaults"), ("start", "start"), ("count", "count")):
        if key not in query:
            continue
        text = query[key]
        if not text.isdigit() or int(text) >= _MAX_COUNT or (key == "withdefaults" and int(text) > 1):
            raise ValueError(f"{key}={text!r} is not valid")
        out[conv] = bool(int(text)) if key == "withdefaults" else int(text)
    return out


def pack_params(table: ParamTable, *, with_defaults: bool = False, start: int = 0, count: int = 0) -> bytes:
    """The packed file of ``table``'s values in force (module doc): parameters in index
    order from ``start``, at most ``count`` of them (0: all); ``ValueError`` when ``start``
    is past the last parameter."""
    specs = table.specs
    total = len(specs)
    if start >= total:
        raise ValueError(f"start={start} is past the {total} parameters")
    chosen = specs[start:start + count] if count else specs[start:]
    out = bytearray(struct.pack("<HHH", MAGIC_WITH_DEFAULTS if with_defaults else MAGIC, len(chosen), total))
    last = b""
    for spec in chosen:
        name = spec.name.encode("ascii")
        common = 0
        while common < min(len(name), len(last), 15) and name[common] == last[common]:
            common += 1
        if common == len(name):            # the same name again: at least one new byte
            common -= 1
        ap_type, fmt = _AP_TYPES[spec.type]
        value = struct.pack(fmt, table.get(spec.name))
        default = struct.pack(fmt, spec.default) if with_defaults else value
        extra = default if default != value else b""
        out += bytes((ap_type | (1 << 4 if extra else 0), common | (len(name) - common - 1) << 4))
        out += name[common:] + value + extra
        last = name
    return bytes(out)


__all__ = ["MAGIC", "MAGIC_WITH_DEFAULTS", "file_options", "pack_params"]
