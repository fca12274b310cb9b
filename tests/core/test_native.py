"""core.native: the list of compiled cores, its marker, and the guard that runs the
compiled cores only when they are the build of the sources beside them."""

from __future__ import annotations

import importlib.machinery
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from core.native import COMPILED_MODULES, MANIFEST, compiled_status, python_class, source_digest
from tools.bench import compiled_cores

ROOT = Path(__file__).resolve().parents[2]


def test_python_class_returns_the_class_itself():
    class A:
        pass

    assert python_class(A) is A


def test_every_listed_module_is_a_source_file_of_the_tree():
    for name in COMPILED_MODULES:
        assert (ROOT / (name.replace(".", "/") + ".py")).is_file(), name
    assert len(set(COMPILED_MODULES)) == len(COMPILED_MODULES)


def _import(tree: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """``import core.interface`` (a listed module) in a fresh interpreter on ``tree``."""
    code = ("import core.interface, core.native as n; s = n.compiled_status(); "
            "print(core.interface.__file__.endswith('.py'), s['in_use'], s['stale'], s['reason'])")
    full = {k: v for k, v in os.environ.items() if k != "USV_PURE_PYTHON"} | {"PYTHONPATH": str(tree)} | (env or {})
    return subprocess.run([sys.executable, "-c", code], cwd=tree, env=full, capture_output=True, text=True, timeout=120)


def test_a_stale_or_partial_build_runs_the_pure_python_modules(tmp_path):
    """Fake extensions (not loadable) stand for a build: while the sources are the ones the
    manifest records they are imported (and fail here, which shows the guard let them
    through); after an edit, without the manifest or with USV_PURE_PYTHON=1 every listed
    module loads from its .py, with one warning saying why (none for USV_PURE_PYTHON)."""
    tree = tmp_path / "tree"
    for package in ("autopilot", "sitl", "core", "tools", "drivers"):
        shutil.copytree(ROOT / package, tree / package,
                        ignore=shutil.ignore_patterns("__pycache__", "*.so", MANIFEST))
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    sources = {}
    for name in COMPILED_MODULES:
        base = tree / name.replace(".", "/")
        base.with_name(base.name + suffix).write_bytes(b"not an extension")
        sources[name] = source_digest(str(base.with_name(base.name + ".py")))
    manifest = tree / "core" / MANIFEST
    manifest.write_text(json.dumps({"sources": sources}))

    built = _import(tree)
    assert built.returncode != 0 and "ImportError" in built.stderr    # the (fake) extension was loaded

    pure = _import(tree, {"USV_PURE_PYTHON": "1"})
    assert pure.returncode == 0 and pure.stdout.split()[:2] == ["True", "False"] and "RuntimeWarning" not in pure.stderr

    edited = tree / "autopilot" / "control" / "rbf.py"
    edited.write_text(edited.read_text() + "\n# an edit after the build\n")
    stale = _import(tree)
    assert stale.returncode == 0, stale.stderr
    assert stale.stdout.startswith("True False ['autopilot.control.rbf'] 1 source(s) changed since the build")
    assert stale.stderr.count("the compiled cores are not used") == 1 and "pip install -e ." in stale.stderr

    manifest.unlink()                      # a build that did not finish, or from before the manifest
    unrecorded = _import(tree)
    assert unrecorded.returncode == 0 and unrecorded.stdout.split()[:2] == ["True", "False"]


def test_bench_reports_which_cores_are_compiled():
    status = compiled_cores()
    assert status["of"] == len(COMPILED_MODULES)
    assert status["in_use"] == (status["compiled"] == status["of"])
    assert status["stale"] == compiled_status()["stale"] == []
