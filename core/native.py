"""The compiled cores: which modules the build compiles (mypyc), from their own ``.py``
source; the one marker those modules need; and the guard that runs them only when they
are the build of the sources beside them.

``pip install .`` (or ``-e .``) compiles ``COMPILED_MODULES`` to C extensions beside their
sources where the machine has a C compiler and the Python headers (``USV_COMPILE=0``: never;
``USV_COMPILE=1``: insist); elsewhere the same modules run as plain Python. The numbers are
the same bit for bit either way (plain IEEE double arithmetic, no contraction into fused
multiply-adds: ``build_support/native_build.py``); a test compares the two. The build
records the sha256 of each source it compiled (``core/native_sources.json``); at import
(:func:`install_guard`, from the packages' ``__init__``) a listed module whose ``.py`` is not
that source -- an edit in an editable install, a ``git pull`` -- makes every listed module
load from its ``.py``, with one warning, until the next build. Why, and the figures:
docs/performance.md.

This file is read by the build before anything is installed: standard library only.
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
    "core.stage_times",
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

# a compiled class that uncompiled code (a test's reference copy) may subclass:
# ``@mypyc_attr(allow_interpreted_subclasses=True)`` written at the class (mypyc reads the
# decorator call itself; an alias of it is not recognised and leaves the class final)


def python_class(cls: T) -> T:
    """Keep ``cls`` an ordinary Python class when its module is compiled (mypyc makes a
    class with a decorator it does not know a plain class): for the parameter and state
    dataclasses (slots, frozen, validated, subclassed by uncompiled code), whose methods
    are still compiled. Returns ``cls`` unchanged."""
    return cls


# -- which build runs: the compiled cores when they match their sources ------------------------

#: where a build records the sources it compiled (sha256 per module), beside this file
MANIFEST = "native_sources.json"
#: ``USV_PURE_PYTHON=1`` in the environment: run the pure-Python modules even when the
#: compiled cores are built (what the comparison test and a suspicious user do)
PURE_ENV = "USV_PURE_PYTHON"


def source_digest(path: str) -> str:
    """sha256 of a source file's bytes (what a build records and the import checks)."""
    import hashlib

    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _paths(root: str, module: str) -> tuple[str, str | None]:
    """A listed module's ``.py`` under ``root`` and its built extension beside it (or None)."""
    import importlib.machinery
    import os

    base = os.path.join(root, *module.split("."))
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        if os.path.exists(base + suffix):
            return base + ".py", base + suffix
    return base + ".py", None


_STATUS: dict | None = None


def compiled_status() -> dict:
    """Whether the compiled cores run in this process, and why not: ``built`` (extensions
    found), ``of``, ``in_use``, ``stale`` (modules whose ``.py`` is not the source their
    extension was built from), ``missing`` (listed modules without an extension), ``reason``.
    Decided once per process (by :func:`install_guard`)."""
    global _STATUS
    if _STATUS is not None:
        return _STATUS
    import json
    import os

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = {m: _paths(root, m) for m in COMPILED_MODULES}
    built = [m for m, (_, ext) in paths.items() if ext is not None]
    missing = [m for m, (_, ext) in paths.items() if ext is None]
    status: dict = {"built": len(built), "of": len(COMPILED_MODULES), "in_use": False, "stale": [],
                    "missing": missing if built else [], "reason": None}
    if not built:
        status["reason"] = "not built (pure-Python install)"
    else:
        try:
            with open(os.path.join(root, "core", MANIFEST)) as f:
                recorded = json.load(f)["sources"]
        except (OSError, ValueError, KeyError, TypeError):
            recorded = {}
        status["stale"] = [m for m in built if recorded.get(m) != source_digest(paths[m][0])]
        if os.environ.get(PURE_ENV) == "1":
            status["reason"] = f"{PURE_ENV}=1"
        elif status["stale"]:
            status["reason"] = (f"{len(status['stale'])} source(s) changed since the build "
                                f"({', '.join(status['stale'][:3])}{', ...' if len(status['stale']) > 3 else ''})")
        elif missing:
            status["reason"] = f"{len(missing)} extension(s) missing ({', '.join(missing[:3])})"
        else:
            status["in_use"] = True
    status["paths"] = {m: src for m, (src, _) in paths.items()}
    _STATUS = status
    return status


class _PureFinder:
    """A ``sys.meta_path`` finder that loads every listed module from its ``.py``: the
    compiled cores are one group (their calls between modules are C calls), so a stale or
    partial build runs none of them."""

    def __init__(self, sources: dict) -> None:
        self.sources = sources

    def find_spec(self, fullname: str, path=None, target=None):  # noqa: ARG002 - the finder protocol
        source = self.sources.get(fullname)
        if source is None:
            return None
        import importlib.util

        return importlib.util.spec_from_file_location(fullname, source)


def install_guard() -> dict:
    """Run the compiled cores only when they are the build of the sources beside them; else
    the pure-Python modules, with one warning that says why (an edited core in an editable
    install runs as edited, never as its stale extension). Idempotent; returns
    :func:`compiled_status`. Called by the packages' ``__init__`` before any core loads."""
    import sys

    status = compiled_status()
    if status["built"] and not status["in_use"] \
            and not any(isinstance(f, _PureFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _PureFinder(status["paths"]))
        if status["reason"] != f"{PURE_ENV}=1":
            import warnings

            warnings.warn(f"usv: the compiled cores are not used: {status['reason']}; running the pure-Python "
                          f"modules (same numbers, about half the speed). Rebuild: pip install -e . "
                          f"(docs/performance.md)", RuntimeWarning, stacklevel=2)
    return status
