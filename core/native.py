"""The compiled cores: which modules an opted-in build compiles (mypyc), from their own
``.py`` source, and the one marker those modules need.

``USV_COMPILE=1 pip install .`` (or ``-e .``) compiles ``COMPILED_MODULES`` to C
extensions beside their sources; without it (the default), or without a C compiler, the
same modules run as plain Python. The numbers are the same bit for bit either way (plain
IEEE double arithmetic, no contraction into fused multiply-adds: ``setup.py``); a test
compares the two. An extension is imported in place of its ``.py``: after editing a listed
module, rebuild or remove the ``.so`` (``usv bench`` and ``usv`` itself name stale ones).
Why, and the figures: docs/performance.md.

This file is read by ``setup.py`` before anything is installed: standard library only.
"""

from __future__ import annotations

from typing import TypeVar

#: the hot path of the paper scenario's closed loop (controller laws, plant, reference,
#: disturbance, in-process runner), in dotted form
COMPILED_MODULES = (
    "autopilot.control.adaptive",
    "autopilot.control.asmc",
    "autopilot.control.auxiliary",
    "autopilot.control.rbf",
    "autopilot.control.shunting",
    "autopilot.control.surge_law",
    "autopilot.control.virtual_law",
    "autopilot.control.yaw_law",
    "autopilot.guidance.trajectory",
    "core.interface",
    "sitl.dynamics",
    "sitl.environment.paper_disturbance",
    "sitl.integrator",
    "sitl.rk4_6",
    "tools.inprocess",
)

T = TypeVar("T")


def python_class(cls: T) -> T:
    """Keep ``cls`` an ordinary Python class when its module is compiled (mypyc makes a
    class with a decorator it does not know a plain class): for the parameter and state
    dataclasses (slots, frozen, validated, subclassed by uncompiled code), whose methods
    are still compiled. Returns ``cls`` unchanged."""
    return cls
