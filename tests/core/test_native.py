"""core.native: the list of compiled cores and its marker; no stale extension in the tree."""

from __future__ import annotations

import importlib.machinery
from pathlib import Path

from core.native import COMPILED_MODULES, python_class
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


def test_no_compiled_core_in_the_tree_is_older_than_its_source():
    """An extension is imported instead of its .py: after an edit, the edit would not run
    (rebuild with USV_COMPILE=1 pip install -e ., or delete the .so: docs/performance.md)."""
    for name in COMPILED_MODULES:
        source = ROOT / (name.replace(".", "/") + ".py")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            ext = source.with_suffix(suffix)
            if ext.exists():
                assert ext.stat().st_mtime + 1.0 >= source.stat().st_mtime, f"{ext} is older than {source.name}"


def test_bench_reports_which_cores_are_compiled():
    status = compiled_cores()
    assert status["of"] == len(COMPILED_MODULES)
    assert status["in_use"] == (status["compiled"] == status["of"])
    assert status["stale"] == []
