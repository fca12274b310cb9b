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

#: the hot path of a campaign's case (``tools/inprocess.py``, the one pipeline), in dotted form:
#: the paper scenario's controller laws, hull, reference and disturbance; the simulator's
#: stages (navigation source and sensors, actuator and ESCs, battery, feedback, truth log,
#: the wind); the autopilot's (navigation intake, estimator and trust, failsafes, modes,
#: control, allocation and command, ground-station stage, recorder); the in-process link
COMPILED_MODULES = (
    "autopilot.allocation",
    "autopilot.can_intake",
    "autopilot.command",
    "autopilot.control.adaptive",
    "autopilot.control.asmc",
    "autopilot.control.auxiliary",
    "autopilot.control.rbf",
    "autopilot.control.shunting",
    "autopilot.control.stage",
    "autopilot.control.surge_law",
    "autopilot.control.virtual_law",
    "autopilot.control.yaw_law",
    "autopilot.failsafe_stage",
    "autopilot.gcs_stage",
    "autopilot.guidance.trajectory",
    "autopilot.mode_stage",
    "autopilot.navigation.estimator",
    "autopilot.navigation.intake",
    "autopilot.navigation.state_input",
    "autopilot.navigation.trust",
    "autopilot.recorder",
    "autopilot.reversal_guard",
    "autopilot.step",
    "core.geodesy",
    "core.interface",
    "core.metrics",
    "core.scheduler",
    "core.thrusters",
    "sitl.actuators",
    "sitl.battery",
    "sitl.command_intake",
    "sitl.dynamics",
    "sitl.environment.paper_disturbance",
    "sitl.environment.wind",
    "sitl.feedback",
    "sitl.integrator",
    "sitl.nav_source",
    "sitl.rk4_6",
    "sitl.sensors",
    "sitl.step",
    "sitl.thrusters",
    "sitl.truth_log",
    "tools.inprocess",
    "tools.loopback",
)

T = TypeVar("T")

try:  # mypyc reads it (mypy_extensions comes with mypy, the compiled build's requirement)
    from mypy_extensions import mypyc_attr
except ImportError:  # a plain install: nothing is compiled, the marker does nothing
    def mypyc_attr(*_args: object, **_kwargs: object):  # type: ignore[no-redef]
        return lambda cls: cls

#: a compiled class that uncompiled code (a test's reference copy) may subclass
subclassable = mypyc_attr(allow_interpreted_subclasses=True)


def python_class(cls: T) -> T:
    """Keep ``cls`` an ordinary Python class when its module is compiled (mypyc makes a
    class with a decorator it does not know a plain class): for the parameter and state
    dataclasses (slots, frozen, validated, subclassed by uncompiled code), whose methods
    are still compiled. Returns ``cls`` unchanged."""
    return cls
