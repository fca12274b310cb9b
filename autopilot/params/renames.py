"""Parameters that were renamed, and how a saved file's old name is read.

A parameter file (``--params FILE``, MAVProxy's ``param save``) written before a rename
still loads: each old name is mapped to its new parameters with the value that means the
same thing, and the load report says so (``LoadReport.renamed``; the next save writes the
new names). A value the old parameter could not take is refused with a reason.

=================  =============================================================
``FS_GCS_ACTION``  0 continue, 1 HOLD, 2 RTL (always on once a GCS was heard) ->
                   ``FS_GCS_ENABLE`` 1 and ``FS_ACTION`` 0 none, 2 hold, 1 rtl
                   (ArduPilot Rover's pair; the failsafe is now off by default)
=================  =============================================================
"""

from __future__ import annotations

from typing import Callable, Mapping

def _fs_gcs_action(value: float | int) -> tuple[tuple[str, int], ...]:
    actions = {0: 0, 1: 2, 2: 1}     # continue -> none, hold -> hold, rtl -> rtl (FS_ACTION's numbers)
    if value not in actions:
        raise ValueError(f"FS_GCS_ACTION {value:g} was not 0, 1 or 2")
    return (("FS_GCS_ENABLE", 1), ("FS_ACTION", actions[int(value)]))


#: old name -> value -> the new (name, value) pairs, or raises ValueError with the reason
RENAMED: Mapping[str, Callable[[float | int], tuple[tuple[str, int], ...]]] = {"FS_GCS_ACTION": _fs_gcs_action}


def renamed(name: str, value: float | int) -> tuple[tuple[tuple[str, int], ...], str]:
    """The new ``(name, value)`` pairs for an old ``name``, and the text that says so; a value
    the old parameter could not take raises ``ValueError`` with the reason."""
    pairs = RENAMED[name](value)
    return pairs, f"{name} {value:g} read as " + ", ".join(f"{n} {v}" for n, v in pairs)
