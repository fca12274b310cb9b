"""The compiled cores (mypyc; built by default where there is a compiler) give the
pure-Python modules' numbers bit for bit: both trees run the same probe in a fresh
interpreter and print the same text; after an edit to a compiled core's source the tree
runs its pure-Python modules (the guard of core/native.py), with the same numbers.

The probe covers the paper loop (both asmc variants, every logged array hashed), the laws
at their edges (NaN, saturation, the dead zone, absurd inputs), exceptions included, and
the fields of the dataclasses those modules keep as plain classes.
Built in a temporary copy of the tree (never beside the sources): ~1-3 min, so ``slow``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from core.native import COMPILED_MODULES

ROOT = Path(__file__).resolve().parents[2]

PROBE = r"""
import hashlib, importlib, importlib.machinery, math
from core.native import COMPILED_MODULES

suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
print("compiled", sum(importlib.import_module(m).__file__.endswith(suffixes) for m in COMPILED_MODULES))

import dataclasses
from autopilot.control.asmc import AsmcParams, AsmcState
from autopilot.control.rbf import GaussianGrid
from autopilot.guidance.trajectory import Circle, StraightLine
from core.interface import ForceBox, NominalModel
from sitl.environment.paper_disturbance import PaperDisturbance
from tools.inprocess import RunLog
for cls in (AsmcParams, AsmcState, GaussianGrid, Circle, StraightLine, ForceBox, NominalModel, PaperDisturbance,
            RunLog):  # the plain classes of compiled modules: the same fields, slots, class attributes
    print(cls.__name__, [f.name for f in dataclasses.fields(cls)], getattr(cls, "__slots__", None),
          getattr(cls, "OWNER", None))

from tools.compose import load_composed
from tools.inprocess import run_inprocess
both = load_composed("paper_circle")
for ctrl in ("asmc", "asmc_corrected"):
    log = run_inprocess(both, ctrl, t_final_s=30.0)
    h = hashlib.sha256()
    for a in (log.t_s, log.state, log.ref, log.disturbance, *log.signals.values()):
        h.update(a.tobytes())
    print(ctrl, h.hexdigest(), repr(log.summary(10.0)))

def show(label, fn, *args):
    try:
        print(label, repr(fn(*args)))
    except Exception as exc:
        print(label, "raises", type(exc).__name__)

from autopilot.control import adaptive, auxiliary, shunting, surge_law, virtual_law, yaw_law
from autopilot.control.rbf import GaussianGrid
from core.interface import ForceBox, Measurement, NominalModel, Reference
nan, inf = math.nan, math.inf
for a in (-3.0, 0.0, 2.5, nan, 1e300):
    show("shunting_rate", shunting.shunting_rate, 0.5, a, 1.0, 10.0, 10.0)
    show("shunting_step", shunting.shunting_step, 0.5, a, 1.0, 10.0, 10.0, 0.02)
    show("project", adaptive.project, a * 1e6, 1e6)
    show("bound_rate", adaptive.disturbance_bound_rate, 0.1, a, 1.0, 2.8, 0.06, 0.1)
    show("guard", yaw_law.guard_coefficient, a * 0.1, 0.5)
    show("sq_norm", GaussianGrid().sq_norm, a, 0.3, -0.1)
    for rule in ("leak", "paper"):
        show("aux_in", auxiliary.auxiliary_step, 0.01, 0.2, a, 4.0, 0.1, 0.02, rule)
        show("aux_out", auxiliary.auxiliary_step, -2.0, 0.2, a, 4.0, 0.1, 0.02, rule)
    show("command", ForceBox().command, a * 300.0, -a * 1e13)
    show("f_r", NominalModel().f_r, a, 0.2, 0.1)
show("shunting_zero", shunting.shunting_step, 0.5, 0.0, 0.0, 10.0, 10.0, 0.02)
show("surface_int", surge_law.surge_surface, 1, 2, 0.1)
show("virtual", virtual_law.virtual_law, 1.0, 2.0, 0.3, 3.0, 0.2, 0.0, 0.0, 9.0, 0.0, 0.0, -0.27, 4.5, 2.0)

ctrl = both.autopilot.make_controller("asmc")
ref = Reference(1.0, 300.0, -9.0, 0.0, 0.0, -0.27)
for m in (Measurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), Measurement(5.0, 290.0, 1.0, 8.0, 0.5, 0.1, 0.02),
          Measurement(nan, 0.0, 0.0, 0.0, 0.0, 0.0), Measurement(0.0, 0.0, 0.0, 1e200, 0.0, 0.0, inf)):
    show("step", ctrl.step, m, ref)
    print("state", repr(ctrl.state))

from sitl.dynamics import Hull
hull = Hull(both.sitl.view.vessel, both.sitl.make_environment())
show("hull_step", hull.step, 0.0, [1.0, 2.0, 0.3, 3.0, 0.2, 0.05], 100.0, -20.0, 0.02, 3)
show("hull_derivative", hull.derivative, 1.0, (1.0, 2.0, 0.3, 3.0, 0.2, 0.05), 100, 0)
show("hull_nan", hull.step, 0.0, [1.0, 2.0, nan, 3.0, 0.2, 0.05], 100.0, -20.0, 0.02)
from core.vessel import load_vessel
for vname in ("otter", "cybership2"):   # the cross-flow drag and the cross quadratic damping
    h = Hull(load_vessel(vname))
    for v, r in ((0.3, 0.0), (-0.2, 0.3), (0.0, 0.0), (1e-9, -1e-9), (0.5, -0.9), (0.0, 0.4)):
        show(vname + "_derivative", h.derivative, 0.0, (0.0, 0.0, 0.1, 1.5, v, r), 100.0, 10.0)
    show(vname + "_crossflow", h.crossflow, -0.2, 0.3)
    show(vname + "_step", h.step, 0.0, [0.0, 0.0, 0.1, 1.5, -0.1, 0.2], 100.0, 10.0, 0.02, 2)
"""


def _probe(tree: Path, pure: bool = False, stderr: list | None = None) -> str:
    """The probe's output in a fresh interpreter on ``tree``; ``pure``: the pure-Python
    modules even where the tree has the compiled ones (``USV_PURE_PYTHON=1``)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("USV_PURE_PYTHON", None)
    if pure:
        env["USV_PURE_PYTHON"] = "1"
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=tree, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    if stderr is not None:
        stderr.append(out.stderr)
    return out.stdout


@pytest.mark.slow
def test_compiled_cores_give_the_pure_python_numbers(tmp_path):
    pytest.importorskip("mypyc.build", reason="mypyc builds the compiled cores: pip install -e '.[compile]'")
    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler: the build installs the pure-Python modules")
    tree = tmp_path / "tree"
    for package in ("autopilot", "sitl", "core", "tools", "drivers", "build_support"):
        shutil.copytree(ROOT / package, tree / package,
                        ignore=shutil.ignore_patterns("__pycache__", "*.so", "native_sources.json"))
    build = ("import sys; sys.path.insert(0, 'build_support'); from native_build import BuildCores, "
             "compiled_extensions; from setuptools import setup; setup(name='usv_cores_test', "
             "ext_modules=compiled_extensions(), cmdclass={'build_ext': BuildCores}, "
             "script_args=['build_ext', '--inplace', '-q'])")
    out = subprocess.run([sys.executable, "-c", build], cwd=tree, capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]

    compiled, pure = _probe(tree), _probe(ROOT, pure=True)
    assert compiled.splitlines()[0] == f"compiled {len(COMPILED_MODULES)}"  # every core built, none fell back
    assert pure.splitlines()[0] == "compiled 0"
    assert compiled.splitlines()[1:] == pure.splitlines()[1:]

    # an edited core (as in an editable install) is never shadowed by its stale extension:
    # every core runs from its .py, with one warning, until the next build
    source = tree / "autopilot" / "control" / "surge_law.py"
    source.write_text(source.read_text() + "\n# edited after the build\n")
    err: list = []
    edited = _probe(tree, stderr=err)
    assert edited.splitlines()[0] == "compiled 0" and edited.splitlines()[1:] == pure.splitlines()[1:]
    assert "the compiled cores are not used: 1 source(s) changed since the build (autopilot.control.surge_law)" \
        in err[0] and err[0].count("compiled cores are not used") == 1
