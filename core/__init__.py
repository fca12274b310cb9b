"""The shared core: what both processes (and the tools) use, importing neither.

The vessel description and its file (hull, thrusters, limits), thruster geometry and
curves, the control interface types, angles, configuration fields, the scenario file with
one view per process, and tracking metrics. It depends only on ``drivers`` (wires) and
third-party libraries; ``autopilot`` and ``sitl`` depend on it, never on each other.
"""

from core.native import install_guard as _install_guard

# the compiled cores run only when built from the sources beside them (core/native.py)
_install_guard()
